"""The symmetry plane of a rest pose, and pairing left and right bones by where they are.

Everything here is in the root's own frame (the rest pose with the root's rotation left out,
the root at the origin), where the skeleton's directions are written. Each bone has a *start*
(its parent's end) and a *reach*: its end, or for a zero-length bone the mean reach of its
children (Vicon ``_dum`` bones, BVH hips), so that every bone has a direction to compare.

* :func:`plane_normal`: the normal from the pairs' rest positions (left minus right, averaged).
  Where the file's rest directions of several pairs mirror *exactly* across one plane (files
  authored symmetric, real subjects' lengths and a few bones not), that plane is used: it is
  the one the file's axes are symmetric about, so their mirror is exact.
* :func:`mismatch`: how far a pair is from mirroring each other, relative to the bones' size.
* :func:`pair_by_geometry`: two bones pair when their parents are paired (or the same bone,
  and then they must lie on opposite sides), their offsets mirror within a tolerance and each
  is the other's best match; parents first, so whole limbs pair.
* :func:`search_plane`: with no pairs to start from, the plane that pairs the most bones,
  among those between sibling subtrees of the same size and the three axes.

numpy only; no recursion over the tree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

#: a geometric pair's offsets may differ by this fraction of the larger one (real subjects)
GEOMETRY_TOLERANCE = 0.35
#: a pair found by name is refused when its offsets differ by more than this fraction
NAME_TOLERANCE = 0.5
#: two siblings pair only if their offsets differ by at least this fraction (not both on the plane)
APART = 0.2
#: directions that agree to this many decimals are one exact plane
_EXACT_DECIMALS = 9
_MAX_CANDIDATES = 12


def reflection(normal: np.ndarray) -> np.ndarray:
    """``I - 2 n n^T`` ``(3, 3)`` for a unit normal ``(3,)``."""
    n = np.asarray(normal, dtype=float)
    return np.eye(3) - 2.0 * np.outer(n, n)


@dataclass(frozen=True, eq=False)
class Rest:
    """The rest geometry pairing works on, per bone, in the root's frame: ``parents``,
    ``starts`` and ``reach`` ``(n_bones, 3)`` (see the module docstring), ``offsets`` (reach
    minus start) and their ``norms``, ``centre`` the mean reach of its subtree (which side it is
    on), ``size`` its subtree's bone count, ``dofless`` (bool) and ``kids`` (index arrays)."""

    parents: np.ndarray
    starts: np.ndarray
    reach: np.ndarray
    offsets: np.ndarray
    norms: np.ndarray
    centre: np.ndarray
    size: np.ndarray
    dofless: np.ndarray
    kids: list


def rest_geometry(parents: np.ndarray, directions: np.ndarray, lengths: np.ndarray, dofless: np.ndarray) -> Rest:
    """The :class:`Rest` of a skeleton's rest pose (bones parents first)."""
    n = len(parents)
    offsets = lengths[:, None] * directions
    starts = np.zeros((n, 3))
    ends = np.zeros((n, 3))
    for b in range(1, n):  # parents come first
        starts[b] = ends[parents[b]]
        ends[b] = starts[b] + offsets[b]
    reach = ends.copy()
    below = np.zeros((n, 3))  # sum of the children's reach
    count = np.zeros(n)
    for b in range(n - 1, 0, -1):  # children come after parents: gather upwards
        if lengths[b] <= 0 and count[b]:
            reach[b] = below[b] / count[b]
        below[parents[b]] += reach[b]
        count[parents[b]] += 1
    total = reach.copy()
    size = np.ones(n, dtype=np.int64)
    for b in range(n - 1, 0, -1):
        total[parents[b]] += total[b]
        size[parents[b]] += size[b]
    kids: list[list[int]] = [[] for _ in range(n)]
    for b in range(1, n):
        kids[int(parents[b])].append(b)
    off = reach - starts
    return Rest(np.asarray(parents, dtype=np.int64), starts, reach, off, np.linalg.norm(off, axis=1),
                total / size[:, None], size, np.asarray(dofless, dtype=bool),
                [np.asarray(k, dtype=np.int64) for k in kids])


def plane_normal(pairs, rest: Rest) -> np.ndarray | None:
    """Unit normal ``(3,)`` pointing from the right bones to the left ones, or None when the
    pairs do not say (all on the plane). ``pairs (k, 2)``: (left, right) bone indices."""
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if len(pairs) == 0:
        return None
    left, right = pairs[:, 0], pairs[:, 1]
    reach, starts = rest.reach, rest.starts
    total = np.sum(reach[left] - reach[right], axis=0)
    size = float(np.linalg.norm(total))
    scale = float(np.max(np.linalg.norm(reach, axis=1))) or 1.0
    if size <= 1e-12 * scale:
        return None
    n0 = total / size
    # each pair's direction difference: along the normal when the two directions mirror exactly
    o_l, o_r = reach[left] - starts[left], reach[right] - starts[right]
    nl, nr = np.linalg.norm(o_l, axis=1), np.linalg.norm(o_r, axis=1)
    ok = (nl > 1e-12 * scale) & (nr > 1e-12 * scale)
    w = o_l[ok] / nl[ok, None] - o_r[ok] / nr[ok, None]
    wn = np.linalg.norm(w, axis=1)
    w = w[wn > 1e-6] / wn[wn > 1e-6, None]
    w = w[w @ n0 > np.cos(np.radians(10.0))]
    if len(w) >= 2:
        _, inverse, counts = np.unique(np.round(w, _EXACT_DECIMALS), axis=0, return_inverse=True, return_counts=True)
        best = int(np.argmax(counts))
        if counts[best] >= 2:
            exact = np.mean(w[np.ravel(inverse) == best], axis=0)
            return exact / np.linalg.norm(exact)
    return n0


def mismatch(b: int, c, m: np.ndarray, rest: Rest, *, with_starts=False):
    """How far bone ``b`` and bones ``c`` (an index or ``(k,)``) are from mirroring each other
    through ``m`` ``(3, 3)``: the difference of b's offset and c's mirrored offset (and, where
    ``with_starts``, of their starts) over the larger offset; 0 for two zero offsets."""
    c = np.asarray(c, dtype=np.int64)
    size = np.maximum(rest.norms[b], rest.norms[c])
    diff = np.linalg.norm(rest.offsets[b] - rest.offsets[c] @ m.T, axis=-1)
    diff = diff + np.where(with_starts, np.linalg.norm(rest.starts[b] - rest.starts[c] @ m.T, axis=-1), 0.0)
    tiny = size <= 1e-12
    out = np.where(tiny, np.where(diff <= 1e-12, 0.0, np.inf), diff / np.where(tiny, 1.0, size))
    return float(out) if out.ndim == 0 else out


def _interchangeable(rest: Rest, m: np.ndarray, partner: np.ndarray, x: int) -> np.ndarray:
    """``x`` and, when it is an unpaired bone without dofs, its unpaired dof-less siblings that
    sit where its mirror would (Vicon's ``Spine1_dum1..3``, all at the chest)."""
    if x == 0 or partner[x] != x or not rest.dofless[x]:
        return np.array([x])
    sib = rest.kids[int(rest.parents[x])]
    sib = sib[(sib != x) & (partner[sib] == sib) & rest.dofless[sib]]
    return np.concatenate([[x], sib[mismatch(x, sib, m, rest) <= APART]]).astype(np.int64)


def _lengths(v: np.ndarray) -> np.ndarray:
    return np.sqrt(np.einsum("ij,ij->i", v, v))


def pair_by_geometry(rest: Rest, m: np.ndarray, partner: np.ndarray, *,
                     tolerance: float = GEOMETRY_TOLERANCE) -> np.ndarray:
    """``partner`` ``(n_bones,)`` with the unpaired bones that mirror another one through ``m``
    paired to it (see the module docstring); the given pairs stay. A bone prefers a partner
    with a subtree of its own size."""
    partner = np.array(partner, dtype=np.int64)
    parents = rest.parents
    alone = np.concatenate([[True], [len(rest.kids[int(p)]) == 1 for p in parents[1:]]])  # an only child
    mirrored = rest.offsets @ m.T
    mirrored_starts = rest.starts @ m.T

    def best(b: int) -> int:
        q = int(partner[parents[b]])
        pool = _interchangeable(rest, m, partner, q)
        c = rest.kids[q] if len(pool) == 1 else np.concatenate([rest.kids[y] for y in pool])
        c = c[(c != b) & (partner[c] == c)]
        if len(c) == 0:
            return -1
        size = np.maximum(rest.norms[b], rest.norms[c])
        diff = _lengths(rest.offsets[b] - mirrored[c])
        cousin = parents[c] != q
        if cousin.any():
            diff = diff + np.where(cousin, _lengths(rest.starts[b] - mirrored_starts[c]), 0.0)
        tiny = size <= 1e-12
        err = np.where(tiny, np.where(diff <= 1e-12, 0.0, np.inf), diff / np.where(tiny, 1.0, size))
        ok = err <= tolerance
        sibling = parents[c] == parents[b]
        if sibling.any():  # siblings: not two bones on the plane
            ok &= ~sibling | (_lengths(rest.offsets[b] - rest.offsets[c]) > APART * size)
        if not ok.any():
            return -1
        c, err = c[ok], err[ok]
        return int(c[np.lexsort((err, rest.size[c] != rest.size[b]))[0]])

    for b in range(1, len(parents)):
        if partner[b] != b:
            continue
        p = int(parents[b])
        if alone[b] and partner[p] == p and (not rest.dofless[p] or alone[p]):
            continue  # nothing to pair with
        c = best(b)
        if c >= 0 and best(c) == b:
            partner[b], partner[c] = c, b
    return pair_parents(rest, m, partner)


def pair_parents(rest: Rest, m: np.ndarray, partner: np.ndarray) -> np.ndarray:
    """Pair the unpaired parents of a pair when they are interchangeable (dof-less siblings
    where each other's mirror would be), so the tree mirrors onto itself; up to the top."""
    partner = np.array(partner, dtype=np.int64)
    parents = rest.parents
    changed = True
    while changed:
        changed = False
        for b in range(1, len(parents)):
            c = int(partner[b])
            x, y = int(parents[b]), int(parents[c])
            if c > b and partner[x] != y and partner[x] == x and partner[y] == y and x != y \
                    and y in _interchangeable(rest, m, partner, x):
                partner[x], partner[y] = y, x
                changed = True
    return partner


def validate_pairs(rest: Rest, m: np.ndarray, partner: np.ndarray, *, tolerance: float = NAME_TOLERANCE) -> np.ndarray:
    """``partner`` without the pairs that are not mirror-placed through ``m`` (names that only
    look paired: ``lowerback`` and ``rowerback``). A pair whose parents are not each other's
    mirror must also start at mirrored places. Parents are judged first."""
    partner = np.array(partner, dtype=np.int64)
    parents = rest.parents
    order = sorted((max(b, int(p)), b, int(p)) for b, p in enumerate(partner) if p > b)
    for _, b, p in order:
        consistent = partner[parents[b]] == parents[p]
        if mismatch(b, p, m, rest, with_starts=not consistent) > tolerance:
            partner[b], partner[p] = b, p
    return partner


def named_plane(rest: Rest, partner: np.ndarray, side) -> tuple[np.ndarray | None, np.ndarray]:
    """``(normal, partner)`` for pairs found by name: the plane under which the most of them are
    mirror-placed (tried: the plane of them all and that of each of the widest pairs, so a
    name that only looks paired cannot tilt it), the pairs that are not refused, and the
    plane of those. ``side`` per bone: ``"left"`` marks the left one of each pair."""
    def left_right(p):
        return [(b, int(q)) for b, q in enumerate(p) if q != b and side[b] == "left"]

    pairs = np.asarray(left_right(partner), dtype=np.int64).reshape(-1, 2)
    width = np.linalg.norm(rest.reach[pairs[:, 0]] - rest.reach[pairs[:, 1]], axis=1)
    tries = [plane_normal(pairs, rest)] + [plane_normal(pairs[k:k + 1], rest)
                                           for k in np.argsort(-width)[:_MAX_CANDIDATES]]
    best, kept = None, np.arange(len(partner))
    for normal in tries:
        if normal is not None:
            valid = validate_pairs(rest, reflection(normal), partner)
            if count_pairs(valid) > count_pairs(kept):
                best, kept = normal, valid
    if best is None:
        return None, kept
    refined = plane_normal(left_right(kept), rest)
    if refined is not None and count_pairs(validate_pairs(rest, reflection(refined), kept)) == count_pairs(kept):
        best = refined
    return best, kept


def candidate_normals(rest: Rest) -> list[np.ndarray]:
    """Plane normals worth trying: between sibling subtrees of the same size, nearest the root
    first, then the three axes."""
    reach = rest.reach
    scale = float(np.max(np.linalg.norm(reach, axis=1))) or 1.0
    found: list[np.ndarray] = []
    for kids in rest.kids:
        for i, a in enumerate(kids[:_MAX_CANDIDATES]):
            for c in kids[i + 1:_MAX_CANDIDATES]:
                v = rest.centre[a] - rest.centre[c]
                if rest.size[a] == rest.size[c] and np.linalg.norm(v) > 1e-9 * scale:
                    found.append(v / np.linalg.norm(v))
        if len(found) >= _MAX_CANDIDATES:
            break
    unique: list[np.ndarray] = []
    for v in found[:_MAX_CANDIDATES] + list(np.eye(3)):
        if all(abs(float(v @ u)) < 1.0 - 1e-9 for u in unique):
            unique.append(v)
    return unique


def count_pairs(partner: np.ndarray) -> int:
    return int(np.sum(partner != np.arange(len(partner)))) // 2


def search_plane(rest: Rest) -> tuple[np.ndarray, np.ndarray]:
    """``(normal (3,), partner (n_bones,))``: the candidate plane that pairs the most bones by
    geometry alone, refined by :func:`plane_normal` over the pairs it found. No pairs: the
    partner is the identity."""
    identity = np.arange(len(rest.parents))
    best_normal, best_partner = np.array([1.0, 0.0, 0.0]), identity
    for normal in candidate_normals(rest):
        partner = pair_by_geometry(rest, reflection(normal), identity)
        if count_pairs(partner) > count_pairs(best_partner):
            best_normal, best_partner = normal, partner
    if count_pairs(best_partner) == 0:
        return best_normal, best_partner
    refined = plane_normal(oriented_pairs(best_partner, rest, best_normal), rest)
    if refined is not None:
        partner = pair_by_geometry(rest, reflection(refined), identity)
        if count_pairs(partner) >= count_pairs(best_partner):
            return refined, partner
    return best_normal, best_partner


def oriented_pairs(partner: np.ndarray, rest: Rest, normal: np.ndarray) -> np.ndarray:
    """``(k, 2)`` pairs as (the bone whose subtree lies on the normal's side, the other one)."""
    out = []
    side = rest.centre @ normal
    for b, p in enumerate(partner):
        if p > b:
            out.append((b, int(p)) if side[b] >= side[p] else (int(p), b))
    return np.asarray(out, dtype=np.int64).reshape(-1, 2)

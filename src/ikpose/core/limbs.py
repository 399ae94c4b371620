"""Limbs of any skeleton, found from its tree: the chain an IK handle on a hand or a foot moves.

The rule (one place, used by the Blender rig export, the report's DCC comparison and the GUI's
limb handles): a **junction** is the root or a bone with three or more children (the hips,
the chest). A limb's chain runs from its effector up to, but not including, the nearest
junction above it (:func:`limb_chain`). The **limbs** are the branches that hang from a
junction and hold no junction themselves. On a branch's main path the *bend* bone (shin,
forearm) is the first hinge after a ball joint (a bone with one or two rotation dofs after one
with three), else the lower of the path's two longest bones; the effector (foot, hand) is the
next bone with dofs after it. Names (CMU ``lhand``/``rfoot``, ``LeftFoot``...) only break
ties. The side comes from the names (:func:`ikpose.core.mirror_names.name_side`), else from
x (the character's left is +x). Whether a branch is a leg, an arm or something else (the head)
comes from names where they say so, else from the direction the branch points relative to the
spine in the rest pose (down: leg, sideways: arm).

numpy only; no recursion over the tree.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ikpose.core.memo import per_skeleton
from ikpose.core.mirror_names import name_set, name_side
from ikpose.core.skeleton import Skeleton

#: name hints, lower case; only a tie-breaker when the tree alone is ambiguous
_EFFECTOR_HINTS = ("hand", "foot")
_NOT_EFFECTOR = ("finger", "thumb", "toe", "index", "end", "site")
_LEG_HINTS = ("foot", "leg", "femur", "thigh", "tibia", "shin", "knee", "ankle", "hip")
_ARM_HINTS = ("hand", "arm", "humerus", "radius", "clavicle", "shoulder", "elbow", "wrist", "collar")
_OTHER_HINTS = ("head", "neck", "tail", "spine")


@dataclass(frozen=True)
class Limb:
    """One limb: ``kind`` ``"leg"``, ``"arm"`` or ``"other"``; ``side`` ``"left"``, ``"right"``
    or ``""``; ``effector`` (the hand or foot bone); ``chain`` its bones from the effector up
    (:func:`limb_chain`); ``mid`` the bone whose rotation bends the limb (shin, forearm: its
    start is the knee or elbow; the effector itself when nothing hangs below it), or -1;
    ``junction`` the bone the limb hangs from."""

    kind: str
    side: str
    effector: int
    chain: tuple[int, ...]
    mid: int
    junction: int

    @property
    def name(self) -> str:
        return f"{self.side} {self.kind}".strip()


def junctions(skel: Skeleton) -> np.ndarray:
    """``(n_bones,)`` bool: the root and every bone with three or more children."""
    counts = np.bincount(np.asarray(skel.parents[1:], dtype=np.int64), minlength=skel.n_bones)
    out = counts >= 3
    out[0] = True
    return out


@per_skeleton
def _junctions(skel: Skeleton) -> np.ndarray:
    """:func:`junctions`, computed once per skeleton (read-only)."""
    out = junctions(skel)
    out.setflags(write=False)
    return out


def limb_chain(skel: Skeleton, bone: int | str) -> np.ndarray:
    """Bone indices from ``bone`` up to, not including, its nearest ancestor that is a
    junction (the root, or a bone with three or more children); ``bone`` first. Empty for
    the root. Dof-less bones in between are included (count those with dofs for
    ``IKSettings.chain_length``: :func:`chain_length`)."""
    b = skel.index(bone) if isinstance(bone, str) else int(bone)
    if b == 0:
        return np.zeros(0, dtype=np.int64)
    junc = _junctions(skel)
    out = [b]
    p = int(skel.parents[b])
    while p >= 0 and not junc[p]:
        out.append(p)
        p = int(skel.parents[p])
    return np.asarray(out, dtype=np.int64)


#: the chain specs a goal or a handle can name besides a bone count
CHAIN_SPECS = ("limb", "root")


def check_chain_spec(chain, what: str = "chain"):
    """``chain`` if it is ``"limb"``, ``"root"``, None (the default) or a positive integer
    (bones with dofs); else ValueError naming ``what``."""
    if chain is None or (isinstance(chain, str) and chain in CHAIN_SPECS):
        return chain
    if isinstance(chain, (int, np.integer)) and not isinstance(chain, bool) and chain >= 1:
        return int(chain)
    raise ValueError(f"{what} must be 'limb', 'root' or a bone count >= 1, not {chain!r}")


def chain_bones(skel: Skeleton, bone: int | str, chain) -> np.ndarray:
    """The bones a goal on ``bone`` moves, ``bone`` first: ``"limb"`` its :func:`limb_chain`
    (the root: itself), ``"root"`` or None every bone up to the root, an integer that many
    bones with dofs counted from ``bone`` (dof-less bones between them included)."""
    b = skel.index(bone) if isinstance(bone, str) else int(bone)
    if chain == "limb":
        out = limb_chain(skel, b)
        return out if len(out) else np.asarray([b], dtype=np.int64)
    path = np.asarray(skel.chain(b), dtype=np.int64)
    if chain is None or chain == "root":
        return path
    start = skel.layout.start
    has = start[path + 1] > start[path]
    keep = np.concatenate([[True], np.cumsum(has)[:-1] < int(chain)])
    return path[keep]


def chain_length(skel: Skeleton, chain) -> int:
    """How many bones of ``chain`` have dofs (what ``IKSettings.chain_length`` counts)."""
    start = skel.layout.start
    return int(sum(1 for b in chain if start[int(b) + 1] > start[int(b)]))


def limb_segments(skel: Skeleton, limb: Limb) -> tuple[int, int] | None:
    """``(upper, lower)`` bones of a limb's two segments: ``lower`` is the bend bone
    (:attr:`Limb.mid`: shin, forearm; its start is the knee or elbow, its end the ankle or
    wrist), ``upper`` the nearest bone above it with rotation dofs and a length of at least a
    tenth of ``lower``'s (thigh, upper arm; its start is the hip or shoulder). None when the
    limb has no such pair (a head, a one-segment branch)."""
    mid = limb.mid
    if mid < 0 or mid == limb.effector and skel.lengths[mid] <= 0:
        return None
    chain = list(limb.chain)
    if mid not in chain:
        return None
    for b in chain[chain.index(mid) + 1:]:
        if _rotation_count(skel, b) > 0 and skel.lengths[b] >= 0.1 * skel.lengths[mid]:
            return int(b), int(mid)
    return None


def limb_of(skel: Skeleton, bone: int | str) -> Limb | None:
    """The limb whose chain holds ``bone`` at or below its bend bone (a hand, a wrist, a
    finger, the forearm itself), or None (a bone of the trunk, the upper arm)."""
    b = skel.index(bone) if isinstance(bone, str) else int(bone)
    path = set(int(x) for x in skel.chain(b))
    for limb in _limbs(skel):
        if limb.mid >= 0 and limb.mid in path and limb.junction in path and limb.junction != b:
            return limb
    return None


def _subtree_flags(skel: Skeleton, flags: np.ndarray) -> np.ndarray:
    """For each bone: whether it or any bone below it has the flag (children come after parents)."""
    out = np.array(flags, dtype=bool)
    for b in range(skel.n_bones - 1, 0, -1):
        if out[b]:
            out[int(skel.parents[b])] = True
    return out


def _reach(skel: Skeleton, children: list[list[int]]) -> np.ndarray:
    """``(n_bones,)``: each bone's length plus the longest way from its end down to a leaf."""
    reach = np.array(skel.lengths, dtype=float)
    for b in range(skel.n_bones - 1, 0, -1):  # children come after parents: accumulate upwards
        kids = children[b]
        if kids:
            reach[b] = skel.lengths[b] + max(reach[c] for c in kids)
    return reach


def _main_path(top: int, children: list[list[int]], reach: np.ndarray) -> list[int]:
    """From ``top`` down, always into the child with the longest way to a leaf (``reach``)."""
    path = [top]
    while children[path[-1]]:
        path.append(max(children[path[-1]], key=lambda c: reach[c]))
    return path


def _rotation_count(skel: Skeleton, b: int) -> int:
    return sum(1 for t in skel.dof_tokens[b] if t.startswith("r"))


def _effector_and_mid(skel: Skeleton, path: list[int]) -> tuple[int, int]:
    """The effector on a branch's main path and the bend bone above it (-1 if none).

    The bend bone (shin, forearm) is the first hinge (a bone with one or two rotation dofs)
    right after a ball joint (three) on the path; without one, the lower of the path's two
    longest bones. The effector is the next bone with dofs after it (the foot, the wrist). A
    bone named like a hand or a foot wins a tie; then the bend bone is the nearest bone above
    it at least half as long as the longest bone above it."""
    n = len(path)
    lengths = [float(skel.lengths[b]) for b in path]
    rots = [_rotation_count(skel, b) for b in path]
    moving = [i for i in range(n) if rots[i] > 0]
    mid_i = -1
    for a, b in zip(moving, moving[1:], strict=False):
        if rots[a] == 3 and 0 < rots[b] < 3:
            mid_i = b
            break
    if mid_i < 0:
        two = sorted(sorted(range(n), key=lambda i: (lengths[i], i))[-2:])
        mid_i = two[-1] if len(two) == 2 else -1
    after = [i for i in moving if i > mid_i] if mid_i >= 0 else []
    eff_i = after[0] if after else (min(mid_i + 1, n - 1) if mid_i >= 0 else n - 1)
    low = [skel.names[b].lower() for b in path]
    hinted = [i for i, name in enumerate(low)
              if any(h in name for h in _EFFECTOR_HINTS) and not any(x in name for x in _NOT_EFFECTOR)]
    if hinted and hinted[0] != eff_i:
        eff_i = hinted[0]
        above = lengths[:eff_i]
        mid_i = -1
        if above and max(above) > 0:
            mid_i = max(i for i in range(eff_i) if lengths[i] >= 0.5 * max(above))
    if mid_i > eff_i:
        mid_i = -1
    return path[eff_i], (path[mid_i] if mid_i >= 0 else -1)


def _kind_from_names(names: list[str]) -> str:
    low = " ".join(n.lower() for n in names)
    score = {k: sum(low.count(h) for h in hints)
             for k, hints in (("leg", _LEG_HINTS), ("arm", _ARM_HINTS), ("other", _OTHER_HINTS))}
    best = max(score, key=lambda k: score[k])
    return best if score[best] > 0 and list(score.values()).count(score[best]) == 1 else ""


def limbs(skel: Skeleton) -> list[Limb]:
    """Every limb hanging from a junction (see the module docstring), legs first, then arms,
    then the rest; left before right (computed once per skeleton: do not modify)."""
    return list(_limbs(skel))


@per_skeleton
def _limbs(skel: Skeleton) -> tuple[Limb, ...]:
    from ikpose.core.fk import forward_kinematics

    junc = junctions(skel)
    below = _subtree_flags(skel, junc)
    children: list[list[int]] = [[] for _ in range(skel.n_bones)]
    for b in range(1, skel.n_bones):
        children[int(skel.parents[b])].append(b)
    reach = _reach(skel, children)  # once: a junction may have thousands of branches
    present = name_set(skel.names)
    fk = forward_kinematics(skel, skel.rest_pose())
    starts, ends = np.asarray(fk.starts), np.asarray(fk.ends)
    upper = [b for b in range(1, skel.n_bones) if junc[b]]
    up = np.array([0.0, 1.0, 0.0])
    if upper:  # the spine: from the root to the highest junction above it
        top = max(upper, key=lambda b: len(skel.chain(b)))
        v = starts[top] - starts[0]
        if np.linalg.norm(v) > 1e-9:
            up = v / np.linalg.norm(v)
    found = []
    for j in np.flatnonzero(junc):
        for c in children[int(j)]:
            if below[c]:
                continue  # the trunk goes on through c
            path = _main_path(c, children, reach)
            if not any(skel.lengths[b] > 0 for b in path):
                continue
            eff, mid = _effector_and_mid(skel, path)
            chain = tuple(int(b) for b in limb_chain(skel, eff))
            if chain_length(skel, chain) == 0:
                continue
            kind = _kind_from_names([skel.names[b] for b in path])
            if not kind:
                v = ends[path[-1]] - starts[c]
                d = float(v @ up) / max(float(np.linalg.norm(v)), 1e-12)
                kind = "leg" if d < -0.5 else "other" if d > 0.5 else "arm"
            side = name_side(skel.names[eff], present) or name_side(skel.names[c], present)
            if not side and kind != "other":  # CMU convention: the character's left is +x
                dx = float(ends[eff, 0] - starts[0, 0])
                side = "left" if dx > 0 else "right" if dx < 0 else ""
            found.append(Limb(kind, side, int(eff), chain, int(mid), int(j)))
    order = {"leg": 0, "arm": 1, "other": 2}
    sides = {"left": 0, "right": 1, "": 2}
    found.sort(key=lambda m: (order[m.kind], sides[m.side], m.effector))
    return tuple(found)

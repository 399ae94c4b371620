"""The learned prior's use in posing: whether a skeleton can have it (CMU's bone names and
dofs), and a data-driven start for a whole-body solve: a regression over the training frames
and the small body network shipped with the model.

The model's table of real CMU frames is posed on the user's skeleton once (FK with the root
at the origin, unturned: so the features are in that skeleton's own size). A whole-body solve
starts from :func:`knn_start`, in the start pose's root frame. With the five points the body
network gives a first guess of every dof and the spine; otherwise the whole body is the
distance-weighted mean of the ``k`` frames whose goal bones on the trunk's side (hands, head)
lie nearest their targets, the spine blended with a ridge fit of every goal. Then each limb
with a goal (a leg from the root, an arm or the neck from the chest) is the weighted mean of
the ``k`` frames whose limb's goal bones (its end, and an elbow or a knee with a goal too) lie
nearest their targets in the frame of the bone the limb hangs from, in the pose so far (with
the network: 30% its guess). Per limb the table covers far more poses than whole frames do (a
held-out subject's arm and leg rarely come together as in any one training frame).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import junctions, limb_chain
from ikpose.core.memo import per_skeleton
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.solvers.prior_model import PriorModel, default_prior_model

#: neighbours averaged per step of :func:`knn_start` (measured in docs/prior.md: 4 to 64)
KNN = 16


def prior_note(skel: Skeleton, model: PriorModel | None = None) -> str | None:
    """None when the learned prior applies to ``skel``, else one line saying why it is off."""
    m = model or default_prior_model()
    return _per_model(skel, m, "note", lambda: m.why_not(skel))


@per_skeleton
def _memo(skel: Skeleton) -> dict:
    return {}


def _per_model(skel: Skeleton, model: PriorModel, what: str, make):
    """``make()``, computed once per skeleton, ``model`` and ``what``."""
    memo = _memo(skel)
    hit = memo.get((id(model), what))
    if hit is None or hit[0] is not model:
        hit = memo[(id(model), what)] = (model, make())
    return hit[1]


@dataclass(frozen=True, eq=False)
class _Table:
    """The model's frames on one skeleton: ``dofs (N, n_dofs)`` (clipped into its limits; root
    dofs 0), ``ends (n_bones, N, 3)`` (root at the origin, unturned) and per limb end bone
    ``limbs[b] = (top, parent, dof columns (c,), feature (N, 3), bones (n_bones,) bool)``:
    ``b``'s end relative to ``top``'s start in the frame of ``parent`` (the junction ``top``
    hangs from), and the bones the limb's dofs move (``top`` and below)."""

    dofs: np.ndarray
    ends: np.ndarray
    limbs: dict
    trunk: np.ndarray  # (t,) the trunk's dof columns (the bones above the junctions: the spine)
    body: np.ndarray  # (b,) every non-root dof column
    cache: dict = field(default_factory=dict)  # features and fits per goal bones (_features, _trunk_fit)


def _subtree(skel: Skeleton, top: int) -> np.ndarray:
    """``(n_bones,)`` bool: ``top`` and every bone below it."""
    inside = np.zeros(skel.n_bones, dtype=bool)
    inside[top] = True
    for b in range(top + 1, skel.n_bones):  # parents come before children
        inside[b] = skel.parents[b] >= 0 and inside[skel.parents[b]]
    return inside


def _table(skel: Skeleton) -> _Table | None:
    """The default model's table on ``skel`` (None: the prior does not apply or has no table)."""
    m = default_prior_model()
    if len(m.rep_dofs) == 0 or prior_note(skel, m) is not None:
        return None
    return _per_model(skel, m, "table", lambda: _make_table(skel, m))


def _make_table(skel: Skeleton, m: PriorModel) -> _Table:
    N = len(m.rep_dofs)
    dofs = np.zeros((N, skel.n_dofs))
    for k, name in enumerate(m.rep_names):
        d = skel.dof_index(name)
        if d is not None:
            dofs[:, d] = m.rep_dofs[:, k]
    dofs = np.clip(dofs, skel.limits[:, 0], skel.limits[:, 1])
    fk = forward_kinematics(skel, Pose(np.zeros((N, 3)), dofs))
    limbs = {}
    for b in range(1, skel.n_bones):
        chain = limb_chain(skel, b)
        if len(chain) < 2:
            continue
        top = int(chain[-1])
        parent = int(skel.parents[top])
        below = _subtree(skel, top)
        cols = np.flatnonzero(below[skel.layout.bone]).astype(np.int64)
        feat = np.einsum("nji,nj->ni", fk.R_world[:, parent], fk.ends[:, b] - fk.starts[:, top])
        limbs[b] = (top, parent, cols, np.ascontiguousarray(feat), below)
    junc = junctions(skel)
    above = np.zeros(skel.n_bones, dtype=bool)  # a junction or a bone with one below it
    for b in range(skel.n_bones - 1, 0, -1):  # children come after parents
        above[b] |= bool(junc[b])
        if skel.parents[b] > 0:
            above[skel.parents[b]] |= above[b]
    trunk = np.flatnonzero(above[skel.layout.bone]).astype(np.int64)
    body = np.flatnonzero(skel.layout.bone != 0).astype(np.int64)
    return _Table(dofs, np.ascontiguousarray(fk.ends.transpose(1, 0, 2)), limbs, trunk, body)


#: the ridge of the linear fits, per unit of their features' mean variance
RIDGE = 1e-3
#: without the body network: the share of the linear fit in the start's spine (the rest: the kNN
#: mean); with it: its share in the limbs (the spine is its own); measured in docs/prior.md
TRUNK_LINEAR = 0.5
NET_SHARE = 0.3


#: the world's up direction (ASF's +y), the body network's last input (in the root's frame)
UP = np.array([0.0, 1.0, 0.0])


def _net_indices(skel: Skeleton, m: PriorModel, tab: _Table) -> tuple | None:
    """``(input bone indices, output dof indices (b,), which outputs are the spine's (b,) bool)``
    of the model's body network on ``skel`` (None: no network, or a bone or dof it needs is missing)."""
    if not m.net_bones or any(b not in skel.names for b in m.net_bones):
        return None
    dofs = [skel.dof_index(n) for n in m.net_dofs]
    if any(d is None for d in dofs):
        return None
    idx = np.asarray(dofs, dtype=np.int64)
    return tuple(skel.names.index(b) for b in m.net_bones), idx, np.isin(idx, tab.trunk)


def _linear_fit(skel: Skeleton, tab: _Table, key: tuple, X: np.ndarray, cols: np.ndarray) -> tuple:
    """``(mean (f,), W (f, c), offset (c,))``: the dofs ``cols`` as a linear function of the
    table's features ``X (N, f)`` (lengths), ``offset + (x - mean) @ W``: a ridge regression over
    the table's frames, kept under ``key``."""
    hit = tab.cache.get(key)
    if hit is None:
        Xs = X / skel.height
        Y = tab.dofs[:, cols]
        mean, ym = Xs.mean(0), Y.mean(0)
        Xc = Xs - mean
        G = Xc.T @ Xc
        W = np.linalg.solve(G + RIDGE * np.trace(G) / len(G) * np.eye(len(G)), Xc.T @ (Y - ym))
        hit = tab.cache[key] = (mean * skel.height, W / skel.height, ym)
    return hit


def _features(tab: _Table, kind: str, bones: tuple) -> np.ndarray:
    """``(N, 3 x bones)`` the table's features: ``"body"`` the bones' ends in the root's frame,
    ``"limb"`` each bone's limb feature (``_Table.limbs``); kept."""
    hit = tab.cache.get((kind, bones))
    if hit is None:
        parts = [tab.ends[b] if kind == "body" else tab.limbs[b][3] for b in bones]
        hit = tab.cache[(kind, bones)] = np.ascontiguousarray(np.concatenate(parts, axis=1))
    return hit


def _regress(skel: Skeleton, tab: _Table, kind: str, bones: tuple, query: np.ndarray, cols: np.ndarray,
             k: int, linear: float) -> np.ndarray:
    """``(c,)`` the dofs ``cols`` at the features ``query (3 x bones,)``: the kNN mean blended with
    the linear fit (its share ``linear``)."""
    feat = _features(tab, kind, bones)
    out = np.zeros(len(cols))
    if linear < 1.0:
        out += (1.0 - linear) * _knn_mean()(feat, query, tab.dofs, cols, k, 1e-3 * skel.height ** 2)
    if linear > 0.0:
        mean, W, offset = _linear_fit(skel, tab, ("fit", kind, bones, cols.tobytes()), feat, cols)
        out += linear * (offset + (query - mean) @ W)
    return out


def knn_start(skel: Skeleton, pose: Pose, targets: dict, k: int = KNN) -> Pose | None:
    """The start of a whole-body solve for ``targets`` ``{bone index: point (3,)}`` (world):
    ``pose``'s root (position and rotation) with every other dof regressed from the model's
    frames (module doc), if its goal bones end nearer the targets (summed squared distances)
    than ``pose``'s; else None. The root's own target is ignored; any goal bones work (three,
    five, six points)."""
    targets = {int(b): np.asarray(p, float) for b, p in targets.items() if int(b) != 0}
    tab = _table(skel) if targets else None
    if tab is None:
        return None
    m = default_prior_model()
    fk = forward_kinematics(skel, pose)
    R0, p0 = fk.R_world[0], fk.starts[0]
    local = {b: R0.T @ (p - p0) for b, p in targets.items()}  # the targets in the root's frame
    out = pose.copy()
    every = tuple(sorted(targets))
    net = _per_model(skel, m, "net", lambda: _net_indices(skel, m, tab))
    guess = None
    if net is not None and all(b in targets for b in net[0]):
        # the body network's guess from the five points and which way is up (in the root's frame):
        # the spine from it (and the rest, until the limbs below replace it)
        guess = m.body(np.concatenate([local[b] for b in net[0]] + [skel.height * (R0.T @ UP)]) / skel.height)
        out.dofs[net[1]] = guess
    else:
        # the whole body from the goals on the trunk's side (a leg's goal says nothing of the trunk),
        # the spine blended with a linear fit from every goal (a leg's goal says how high the hips sit)
        side = tuple(b for b in every if b not in tab.limbs or tab.limbs[b][1] != 0) or every
        out.dofs[tab.body] = _regress(skel, tab, "body", side, np.concatenate([local[b] for b in side]), tab.body,
                                      k, 0.0)
        out.dofs[tab.trunk] = (1.0 - TRUNK_LINEAR) * out.dofs[tab.trunk] + TRUNK_LINEAR * _regress(
            skel, tab, "body", every, np.concatenate([local[b] for b in every]), tab.trunk, 0, 1.0)
    # then each limb with a goal (or goals: a hand and its elbow), in the frame it hangs from
    # (parents first; posed again only when a limb hangs from one set before it: never on CMU's)
    limbs: dict[int, list[int]] = {}
    for b in sorted(targets):
        if b in tab.limbs:
            limbs.setdefault(tab.limbs[b][0], []).append(b)
    f, moved = forward_kinematics(skel, out), np.zeros(skel.n_bones, dtype=bool)
    for top, ends in sorted(limbs.items(), key=lambda item: int(skel.parents[item[0]])):
        _, parent, cols, _, below = tab.limbs[ends[0]]
        if moved[parent]:
            f, moved[:] = forward_kinematics(skel, out), False
        moved |= below
        query = np.concatenate([f.R_world[parent].T @ (targets[b] - f.starts[top]) for b in ends])
        out.dofs[cols] = _regress(skel, tab, "limb", tuple(ends), query, cols, k, 0.0)
    if guess is not None and net is not None:  # and a share of the limbs
        rest = net[1][~net[2]]
        out.dofs[rest] = (1.0 - NET_SHARE) * out.dofs[rest] + NET_SHARE * guess[~net[2]]
    out.dofs[:] = np.clip(out.dofs, skel.limits[:, 0], skel.limits[:, 1])
    bones = np.asarray(every, dtype=np.int64)
    goal = np.stack([targets[b] for b in bones])
    if np.sum((forward_kinematics(skel, out).ends[bones] - goal) ** 2) >= np.sum((fk.ends[bones] - goal) ** 2):
        return None
    return out


def _knn_mean():
    """The compiled kNN pass, loaded on first use (a solve without the prior imports no numba)."""
    from ikpose.core import numba_cache

    numba_cache.install()  # before the kernel's cache loads: a broken cache means compiling, not a traceback
    from ikpose.solvers.kernels.knn import knn_mean

    return knn_mean

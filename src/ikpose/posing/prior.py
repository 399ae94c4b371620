"""The learned prior's use in posing: whether a skeleton can have it (CMU's bone names and
dofs), and a data-driven start for a whole-body solve: a k-nearest-neighbour regression over
the training frames shipped with the model.

The model's table of real CMU frames is posed on the user's skeleton once (FK with the root
at the origin, unturned: so the features are in that skeleton's own size). A whole-body solve
starts from :func:`knn_start`: first the whole body, as the distance-weighted mean of the
``k`` frames whose goal bones on the trunk's side (hands, head) lie nearest their targets in
the root's frame; then each limb with a goal (a leg from the root, an arm or the neck from
the chest), as the weighted mean of the ``k`` frames whose limb's goal bones (its end, and an
elbow or a knee with a goal too) lie nearest their targets in the frame of the bone the limb
hangs from, in the pose so far. Per limb the table covers far more poses than whole frames
do (a held-out subject's arm and leg rarely come together as in any one training frame).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import limb_chain
from ikpose.core.memo import per_skeleton
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.solvers.prior_model import PriorModel, default_prior_model

#: neighbours averaged per step of :func:`knn_start` (measured in docs/prior.md: 4 to 64)
KNN = 16


def prior_note(skel: Skeleton, model: PriorModel | None = None) -> str | None:
    """None when the learned prior applies to ``skel``, else one line saying why it is off."""
    return (model or default_prior_model()).why_not(skel)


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


def _subtree(skel: Skeleton, top: int) -> np.ndarray:
    """``(n_bones,)`` bool: ``top`` and every bone below it."""
    inside = np.zeros(skel.n_bones, dtype=bool)
    inside[top] = True
    for b in range(top + 1, skel.n_bones):  # parents come before children
        inside[b] = skel.parents[b] >= 0 and inside[skel.parents[b]]
    return inside


@per_skeleton
def _table(skel: Skeleton) -> _Table:
    m = default_prior_model()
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
    return _Table(dofs, np.ascontiguousarray(fk.ends.transpose(1, 0, 2)), limbs)


def _weighted_mean(cost: np.ndarray, values: np.ndarray, cols, k: int, floor: float) -> np.ndarray:
    """``(c,)`` the mean of ``values[:, cols] (N, c)`` over the ``k`` rows of lowest ``cost
    (N,)``, weighted by ``1 / (cost + floor)``."""
    k = min(k, len(cost))
    idx = np.argpartition(cost, k - 1)[:k]
    w = 1.0 / (cost[idx] + floor)
    return (w @ values[idx][:, cols]) / w.sum()


def knn_start(skel: Skeleton, pose: Pose, targets: dict, k: int = KNN) -> Pose | None:
    """The start of a whole-body solve for ``targets`` ``{bone index: point (3,)}`` (world):
    ``pose``'s root (position and rotation) with every other dof regressed from the model's
    frames (module doc), if its goal bones end nearer the targets (summed squared distances)
    than ``pose``'s; else None. The root's own target is ignored; any goal bones work (three,
    five, six points)."""
    targets = {int(b): np.asarray(p, float) for b, p in targets.items() if int(b) != 0}
    if not targets or prior_note(skel) is not None or len(default_prior_model().rep_dofs) == 0:
        return None
    tab = _table(skel)
    floor = 1e-3 * skel.height ** 2
    fk = forward_kinematics(skel, pose)
    R0, p0 = fk.R_world[0], fk.starts[0]
    # the whole body from the goals on the trunk's side (a leg's goal says nothing of the trunk)
    trunk = [b for b in sorted(targets) if b not in tab.limbs or tab.limbs[b][1] != 0] or sorted(targets)
    cost = np.zeros(len(tab.dofs))
    for b in trunk:
        d = tab.ends[b] - R0.T @ (targets[b] - p0)
        cost += np.einsum("ij,ij->i", d, d)
    body = skel.layout.bone != 0
    out = pose.copy()
    out.dofs[body] = _weighted_mean(cost, tab.dofs, body, k, floor)
    # then each limb with a goal (or goals: a hand and its elbow), in the frame it hangs from
    # (parents first; posed again only when a limb hangs from one set before it: never on CMU's)
    limbs: dict[int, list[int]] = {}
    for b in targets:
        if b in tab.limbs:
            limbs.setdefault(tab.limbs[b][0], []).append(b)
    f, moved = forward_kinematics(skel, out), np.zeros(skel.n_bones, dtype=bool)
    for top, ends in sorted(limbs.items(), key=lambda item: int(skel.parents[item[0]])):
        _, parent, cols, _, below = tab.limbs[ends[0]]
        if moved[parent]:
            f, moved[:] = forward_kinematics(skel, out), False
        moved |= below
        cost = np.zeros(len(tab.dofs))
        for b in ends:
            d = tab.limbs[b][3] - f.R_world[parent].T @ (targets[b] - f.starts[top])
            cost += np.einsum("ij,ij->i", d, d)
        out.dofs[cols] = _weighted_mean(cost, tab.dofs, cols, k, floor)
    out.dofs[:] = np.clip(out.dofs, skel.limits[:, 0], skel.limits[:, 1])
    bones = np.asarray(sorted(targets), dtype=np.int64)
    goal = np.stack([targets[b] for b in bones])
    if np.sum((forward_kinematics(skel, out).ends[bones] - goal) ** 2) >= np.sum((fk.ends[bones] - goal) ** 2):
        return None
    return out

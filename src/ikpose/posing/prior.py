"""The learned prior's use in posing: whether a skeleton can have it (CMU's bone names and
dofs), and the nearest representative real pose as the start of a whole-body solve.

The representative poses (real CMU frames shipped with the model) are posed on the user's
skeleton once (FK, root at the origin, unturned); a whole-body solve starts from the one
whose handle bones lie nearest the handles' targets (in the start pose's root frame), when it
is nearer than the start pose itself.
"""

from __future__ import annotations

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.memo import per_skeleton
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.solvers.prior_model import PriorModel, default_prior_model


def prior_note(skel: Skeleton, model: PriorModel | None = None) -> str | None:
    """None when the learned prior applies to ``skel``, else one line saying why it is off."""
    return (model or default_prior_model()).why_not(skel)


@per_skeleton
def _representatives(skel: Skeleton):
    """``(dofs (N, n_dofs), ends (n_bones, N, 3))``: the model's representative poses on
    ``skel`` (clipped into its limits; root unturned at the origin) and their bone ends (bone
    by bone: the nearest search reads a few bones of every pose)."""
    m = default_prior_model()
    N = len(m.rep_dofs)
    dofs = np.zeros((N, skel.n_dofs))
    for k, name in enumerate(m.rep_names):
        d = skel.dof_index(name)
        if d is not None:
            dofs[:, d] = m.rep_dofs[:, k]
    dofs = np.clip(dofs, skel.limits[:, 0], skel.limits[:, 1])
    fk = forward_kinematics(skel, Pose(np.zeros((N, 3)), dofs))
    return dofs, np.ascontiguousarray(fk.ends.transpose(1, 0, 2))


def nearest_start(skel: Skeleton, pose: Pose, targets: dict) -> Pose | None:
    """The representative pose whose bones' ends are nearest ``targets`` ``{bone index: point
    (3,)}`` (world), put at ``pose``'s root (position and rotation), if it is nearer (summed
    squared distances) than ``pose`` itself; else None. The root's own target is ignored."""
    targets = {int(b): np.asarray(p, float) for b, p in targets.items() if int(b) != 0}
    if not targets or prior_note(skel) is not None or len(default_prior_model().rep_dofs) == 0:
        return None
    dofs, ends = _representatives(skel)
    fk = forward_kinematics(skel, pose)
    R0, p0 = fk.R_world[0], fk.starts[0]
    bones = np.asarray(sorted(targets), dtype=np.int64)
    local = np.stack([R0.T @ (targets[b] - p0) for b in bones])  # (g, 3) in the root's frame
    # the representative poses' ends are in a root frame with its rotation dofs 0: the same
    # frame up to the root's axis offset, which FK of a zero-rotation root leaves as identity
    cost = np.zeros(len(dofs))
    for b, p in zip(bones, local, strict=True):
        d = ends[b] - p
        cost += np.einsum("ij,ij->i", d, d)
    k = int(np.argmin(cost))
    now = float(np.sum((fk.ends[bones] - np.stack([targets[b] for b in bones])) ** 2))
    if cost[k] >= now:
        return None
    out = pose.copy()
    root = skel.dof_slice(0)
    keep = np.zeros(skel.n_dofs, dtype=bool)
    keep[root] = True
    out.dofs[~keep] = dofs[k, ~keep]
    return out

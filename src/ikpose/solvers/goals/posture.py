"""Posture: a soft pull of every moving dof toward a reference pose."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ikpose.core.skeleton import Pose
from ikpose.errors import IKInputError
from ikpose.solvers.goals.base import GoalTerm

#: a radian of posture difference weighs like this fraction of the skeleton height
POSTURE_SCALE = 0.05


@dataclass(frozen=True, eq=False)
class Posture(GoalTerm):
    """Pull every moving dof toward ``reference`` (a Pose; None: the pose the solve starts
    from), each with its ``stiffness`` (a number for all, a ``{bone: value}`` dict, or an
    ``(n_dofs,)`` array; 0 leaves a dof free). The residual of dof ``i`` is
    ``sqrt(weight * stiffness_i) * scale * (q_i - ref_i)`` (``scale``: a length per radian,
    default 0.05 x the skeleton height), and the root translation's (when it moves)
    ``sqrt(weight * translation)`` times its offset. It is what stops drift and keeps the
    spine from doing an arm's work. One per problem; a soft term."""

    reference: Pose | None = None
    stiffness: object = 1.0
    weight: float = 1.0
    translation: float = 0.0
    scale: float | None = None

    kind = -1
    hard = False
    pinned = False
    bone = None

    def bones(self) -> tuple:
        return ()

    def stiffness_per_dof(self, skel) -> np.ndarray:
        """``(n_dofs,)`` non-negative stiffnesses."""
        s = self.stiffness
        if isinstance(s, dict):
            out = np.zeros(skel.n_dofs)
            for bone, v in s.items():
                out[skel.dof_slice(bone)] = float(v)
        else:
            out = np.broadcast_to(np.asarray(s, dtype=float), (skel.n_dofs,)).astype(float)
        if not np.all(np.isfinite(out)) or np.any(out < 0):
            raise IKInputError("posture: stiffness must be finite and >= 0")
        return out

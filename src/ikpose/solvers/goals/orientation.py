"""Orientation: bring a bone's world frame to a rotation (a planted foot stays flat)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ikpose.errors import IKInputError
from ikpose.solvers.goals.base import PIN_WEIGHT, GoalTerm
from ikpose.solvers.kernels.layout import N_TF, ORIENTATION, TF_L_ORIENT

#: a radian of orientation error weighs like this fraction of the skeleton height in position
ORIENTATION_SCALE = 0.1


def as_rotation(value, what: str) -> np.ndarray:
    """A proper rotation matrix ``(3, 3)`` (re-orthonormalised), or IKInputError."""
    try:
        r = np.asarray(value, dtype=float).reshape(3, 3)
    except (TypeError, ValueError):
        raise IKInputError(f"{what} must be a 3x3 rotation matrix, not {value!r}") from None
    if not np.all(np.isfinite(r)):
        raise IKInputError(f"{what} is not finite")
    u, s, vt = np.linalg.svd(r)
    if np.linalg.det(u @ vt) < 0 or np.max(np.abs(s - 1.0)) > 1e-3:
        raise IKInputError(f"{what} is not a rotation matrix (singular values {np.round(s, 4).tolist()})")
    return u @ vt


@dataclass(frozen=True, eq=False)
class Orientation(GoalTerm):
    """Bring the world frame ``A`` of ``bone`` (:attr:`FKResult.R_world`) to ``rotation
    (3, 3)``. The residual is the rotation vector of ``A R^T`` (log map, world frame) times
    ``scale`` (a length per radian; default 0.1 x the skeleton height), so it weighs like a
    position error. The error is the angle between the two frames."""

    bone: str | int
    rotation: tuple
    weight: float = 1.0
    pinned: bool = False
    scale: float | None = None
    chain: int | str | None = None

    kind = ORIENTATION
    angular = True

    def pack(self, skel, bones, height):
        r = as_rotation(self.rotation, f"orientation of {skel.names[bones[0]]}")
        tf = [0.0] * N_TF
        tf[0:9] = r.reshape(-1).tolist()
        tf[TF_L_ORIENT] = float(self.scale) if self.scale is not None else ORIENTATION_SCALE * height
        return [ORIENTATION, bones[0], -1, -1], tf

    def rotated(self, rotation) -> Orientation:
        return replace(self, rotation=tuple(map(tuple, as_rotation(rotation, "orientation"))))


def hold_orientation(skel, pose, bone: str | int, *, weight: float = PIN_WEIGHT) -> Orientation:
    """A pinned orientation goal: ``bone``'s world frame as it is in ``pose``."""
    from ikpose.core.fk import forward_kinematics

    b = skel.index(bone) if isinstance(bone, str) else int(bone)
    r = np.asarray(forward_kinematics(skel, pose).R_world[b])
    return Orientation(bone, tuple(map(tuple, r)), weight, True)

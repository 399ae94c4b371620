"""Aim: a bone axis points at a point (the head looks at the camera)."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ikpose.errors import IKInputError
from ikpose.solvers.goals.base import GoalTerm, as_point
from ikpose.solvers.goals.orientation import ORIENTATION_SCALE
from ikpose.solvers.kernels.layout import AIM, N_TF, TF_AXIS, TF_L_AIM


@dataclass(frozen=True, eq=False)
class Aim(GoalTerm):
    """Turn ``bone`` so that its ``axis`` (rest frame, the frame of the ASF ``direction``;
    default the bone's direction) points from the bone's start at ``point``. The residual is
    ``scale (A axis - unit(point - start))``; the error the angle between them."""

    bone: str | int
    point: tuple[float, float, float]
    axis: tuple | None = None
    weight: float = 1.0
    pinned: bool = False
    scale: float | None = None
    chain: int | str | None = None

    kind = AIM
    angular = True

    def target_point(self):
        return self.point

    def with_target_point(self, point) -> Aim:
        return replace(self, point=as_point(point, "aim point"))

    def pack(self, skel, bones, height):
        b = bones[0]
        axis = skel.directions[b] if self.axis is None else np.asarray(self.axis, dtype=float).reshape(3)
        n = float(np.linalg.norm(axis))
        if not (np.isfinite(n) and n > 1e-12):
            raise IKInputError(f"aim of {skel.names[b]}: the axis must be a non-zero vector "
                               + ("(the bone has no direction; give an axis)" if self.axis is None else ""))
        tf = [0.0] * N_TF
        tf[0:3] = as_point(self.point, f"aim point of {skel.names[b]}")
        tf[TF_AXIS:TF_AXIS + 3] = (axis / n).tolist()
        tf[TF_L_AIM] = float(self.scale) if self.scale is not None else ORIENTATION_SCALE * height
        return [AIM, b, -1, -1], tf

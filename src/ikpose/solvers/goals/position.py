"""Position: bring a bone's end (the root: its position) to a point."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ikpose.solvers.goals.base import PIN_WEIGHT, GoalTerm, as_point
from ikpose.solvers.kernels.layout import N_TF, POSITION


@dataclass(frozen=True)
class Position(GoalTerm):
    """Bring the effector point of ``bone`` (its end; the root's: the root position) to
    ``target (3,)`` (raw units, world frame), with least-squares ``weight``. ``pinned`` marks
    a goal that holds a bone where it is (see :func:`pin`). ``chain`` the bones it moves
    (``"limb"``, ``"root"`` or a count of bones with dofs; None: ``IKSettings.chain_length``)."""

    bone: str | int
    target: tuple[float, float, float]
    weight: float = 1.0
    pinned: bool = False
    chain: int | str | None = None

    kind = POSITION

    def moved(self, target) -> Position:
        """The same goal with a new ``target (3,)``."""
        return replace(self, target=as_point(target, "target"))

    def target_point(self):
        return self.target

    def with_target_point(self, point) -> Position:
        return self.moved(point)

    def pack(self, skel, bones, height):
        tf = [0.0] * N_TF
        tf[0:3] = as_point(self.target, f"target of {skel.names[bones[0]]}")
        return [POSITION, bones[0], -1, -1], tf


#: the position goal under its short, public name (``ikpose.Goal(bone, target)``)
Goal = Position


def pin(skel, pose, bone: str | int, *, weight: float = PIN_WEIGHT) -> Position:
    """A goal that holds ``bone``'s effector point where it is in ``pose`` (weight
    :data:`PIN_WEIGHT` unless given)."""
    from ikpose.core.fk import forward_kinematics

    b = skel.index(bone) if isinstance(bone, str) else int(bone)
    p = np.asarray(forward_kinematics(skel, pose).ends[b])
    return Position(bone, (float(p[0]), float(p[1]), float(p[2])), weight, True)

"""Pole: the plane of a limb contains a pole point, the middle joint on the pole's side
(Maya's rotate-plane pole vector, Blender's pole target)."""

from __future__ import annotations

from dataclasses import dataclass, replace

from ikpose.errors import IKInputError
from ikpose.solvers.goals.base import GoalTerm, as_point
from ikpose.solvers.kernels.layout import N_TF, POLE, TF_EPS_POLE, TF_L_POLE


@dataclass(frozen=True, eq=False)
class Pole(GoalTerm):
    """The limb from the start of ``top`` (its first joint) to the end of ``bone`` (the
    effector) bends toward ``point``: the middle joint, the end of the bone halfway down the
    chain (for a two-bone limb: the end of ``top``), lies on the pole's side of the line from
    the first joint to the effector, in the plane through that line and the pole. ``top``
    defaults to ``bone``'s parent (a two-segment limb: femur and tibia, humerus and radius).

    The residual compares the unit directions, perpendicular to that line, of the middle
    joint and of the pole (times ``scale``, default the limb's length), so it pulls the
    limb's plane round without asking it to bend more or less; the pole's part fades out as
    the limb straightens (a straight limb has no plane, and a pole never bends it: the
    preferred angle decides how it starts to fold). A soft term: it does not gate
    convergence. The error is the angle between the limb's plane and the pole's.
    """

    bone: str | int
    point: tuple[float, float, float]
    top: str | int | None = None
    weight: float = 1.0
    pinned: bool = False
    scale: float | None = None

    kind = POLE
    hard = False
    angular = True

    def bones(self) -> tuple:
        return (self.bone,) if self.top is None else (self.bone, self.top)

    def target_point(self):
        return self.point

    def with_target_point(self, point) -> Pole:
        return replace(self, point=as_point(point, "pole point"))

    def moving_bones(self, skel, bones, default_chain) -> list[int]:
        return self.limb_bones(skel, bones)

    def limb_bones(self, skel, bones) -> list[int]:
        """Bones from the effector bone up to ``top``, effector first."""
        b = bones[0]
        top = int(skel.parents[b]) if len(bones) < 2 else bones[1]
        path = [int(x) for x in skel.chain(b)]
        if top < 0 or top not in path or top == b:
            raise IKInputError(f"pole of {skel.names[b]}: {skel.names[top] if top >= 0 else 'the root'} "
                               "is not a bone above it (a pole needs a limb of two or more bones)")
        return path[: path.index(top) + 1]

    def pack(self, skel, bones, height):
        chain = self.limb_bones(skel, bones)  # effector ... top
        top = chain[-1]
        middle = chain[len(chain) // 2] if len(chain) > 2 else top
        length = float(sum(skel.lengths[c] for c in chain))
        tf = [0.0] * N_TF
        tf[0:3] = as_point(self.point, f"pole point of {skel.names[bones[0]]}")
        tf[TF_L_POLE] = float(self.scale) if self.scale is not None else max(length, 1e-6 * height)
        tf[TF_EPS_POLE] = 1e-3 * max(length, 1e-6 * height)
        return [POLE, top, middle, bones[0]], tf

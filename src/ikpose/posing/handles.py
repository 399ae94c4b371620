"""Handles and tasks: what an animator sets up to pose a character.

A :class:`Handle` is one bone's controls: a position target (or a pin holding it where it
is), optionally an orientation, a pole point with a twist for a leg or an arm, its chain and
its weight. A :class:`Task` is a set of handles plus how the root may move, the default chain,
per-bone stiffness and preferred angles: everything :func:`ikpose.posing.build.build_task`
turns into goal terms, and what a task file (:mod:`ikpose.posing.taskfile`) holds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from ikpose.core.limbs import check_chain_spec
from ikpose.errors import IKInputError
from ikpose.solvers.goals import PIN_WEIGHT
from ikpose.solvers.goals.base import as_point
from ikpose.solvers.goals.orientation import as_rotation


class RootMotion(str, Enum):
    """How the root (the hips) may move when the handles pull."""

    NONE = "none"
    TRANSLATE = "translate"
    ROTATE = "rotate"
    BOTH = "both"

    @property
    def translation(self) -> bool:
        return self in (RootMotion.TRANSLATE, RootMotion.BOTH)

    @property
    def rotation(self) -> bool:
        return self in (RootMotion.ROTATE, RootMotion.BOTH)

    @classmethod
    def of(cls, translation: bool, rotation: bool) -> RootMotion:
        return {(False, False): cls.NONE, (True, False): cls.TRANSLATE, (False, True): cls.ROTATE,
                (True, True): cls.BOTH}[(bool(translation), bool(rotation))]


#: the largest weight of a handle, of the posture pull and of a bone's stiffness: the solver
#: squares weights, so 1e308 would overflow (the defaults are 1 and 100)
MAX_WEIGHT = 1e6
#: the largest twist of a limb's plane, degrees, either way
MAX_TWIST_DEG = 3600.0
#: the largest preferred angle, radians, either way (two turns)
MAX_PREFERRED_RAD = 4 * math.pi


def _number(v) -> bool:
    """A finite real number (not a bool; an integer too large for a float is not one)."""
    if isinstance(v, bool) or not isinstance(v, (int, float, np.integer, np.floating)):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def _shown(v) -> str:
    """``v`` for a message, cut short (a 5000-digit literal stays readable)."""
    text = repr(v)
    return text if len(text) <= 40 else text[:40] + "..."


@dataclass(frozen=True)
class Handle:
    """The controls on one bone.

    ``target (3,)`` where the bone's end goes (raw units, world; None: an orientation-only
    handle); ``pinned`` a hold rather than a drag target (weight :data:`PIN_WEIGHT` unless
    ``weight`` says otherwise); ``orientation (3, 3)`` the world frame the bone keeps or
    turns to (None: free); ``pole (3,)`` the point the limb's knee or elbow points at (legs
    and arms; None: no pole) and ``twist`` (degrees) a turn of the limb's plane about the
    line from its top to the target; ``chain`` the bones it moves (``"limb"``, ``"root"``, a
    count of bones with dofs; None: the task's); ``aim (3,)`` a point the bone's direction
    points at (the head looks at it)."""

    bone: str
    target: tuple | None = None
    pinned: bool = False
    weight: float | None = None
    orientation: tuple | None = None
    pole: tuple | None = None
    twist: float = 0.0
    chain: int | str | None = None
    aim: tuple | None = None

    def __post_init__(self):
        if not isinstance(self.bone, str) or not self.bone:
            raise IKInputError(f"handle: bone must be a bone name, not {self.bone!r}")
        what = f"handle {self.bone}"
        if self.target is not None:
            object.__setattr__(self, "target", as_point(self.target, f"{what}: target"))
        if self.orientation is not None:
            r = as_rotation(self.orientation, f"{what}: orientation")
            object.__setattr__(self, "orientation", tuple(tuple(float(x) for x in row) for row in r))
        if self.aim is not None:
            object.__setattr__(self, "aim", as_point(self.aim, f"{what}: aim"))
        if self.target is None and self.orientation is None and self.aim is None:
            raise IKInputError(f"{what}: needs a target, an orientation or an aim point")
        if self.pole is not None:
            object.__setattr__(self, "pole", as_point(self.pole, f"{what}: pole"))
        if self.weight is not None and not (_number(self.weight) and 0 < self.weight <= MAX_WEIGHT):
            raise IKInputError(f"{what}: weight must be a number in (0, {MAX_WEIGHT:g}], not {_shown(self.weight)}")
        if not (_number(self.twist) and abs(self.twist) <= MAX_TWIST_DEG):
            raise IKInputError(f"{what}: twist must be a number of degrees within +-{MAX_TWIST_DEG:g}, "
                               f"not {_shown(self.twist)}")
        try:
            check_chain_spec(self.chain, f"{what}: chain")
        except ValueError as exc:
            raise IKInputError(str(exc)) from None

    @property
    def effective_weight(self) -> float:
        return float(self.weight) if self.weight is not None else (PIN_WEIGHT if self.pinned else 1.0)

    def moved(self, target) -> Handle:
        return replace(self, target=None if target is None else tuple(np.asarray(target, float).tolist()))

    def turned(self, rotation) -> Handle:
        return replace(self, orientation=None if rotation is None else np.asarray(rotation, float).tolist())


@dataclass(frozen=True)
class Task:
    """A posing set-up: ``handles`` (one per bone), ``root`` how the root may move,
    ``chain`` the default chain of every handle, ``stiffness`` ``{bone: value}`` over the
    defaults (:func:`ikpose.posing.stiffness.default_stiffness`), ``preferred`` ``{dof name:
    radians}`` over the default preferred pose, ``posture`` the weight of the pull toward
    the start pose (0: off), ``prior`` the weight of the learned pose prior (0: off; with
    ``chain="root"`` it is the whole-body mode: every body dof responds)."""

    handles: tuple = ()
    root: RootMotion = RootMotion.NONE
    chain: int | str = "limb"
    stiffness: dict = field(default_factory=dict)
    preferred: dict = field(default_factory=dict)
    posture: float = 1.0
    prior: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "handles", tuple(self.handles))
        object.__setattr__(self, "root", RootMotion(self.root))
        try:
            check_chain_spec(self.chain, "task chain")
        except ValueError as exc:
            raise IKInputError(str(exc)) from None
        seen = set()
        for h in self.handles:
            if not isinstance(h, Handle):
                raise IKInputError(f"task: expected handles, not {type(h).__name__}")
            if h.bone in seen:
                raise IKInputError(f"task: two handles on {h.bone}; one handle per bone")
            seen.add(h.bone)
        if not (_number(self.posture) and 0 <= self.posture <= MAX_WEIGHT):
            raise IKInputError(f"task: posture weight must be in [0, {MAX_WEIGHT:g}], not {_shown(self.posture)}")
        for bone, v in dict(self.stiffness).items():
            if not (_number(v) and 0 <= v <= MAX_WEIGHT):
                raise IKInputError(f"task: stiffness of {str(bone)[:80]} must be in [0, {MAX_WEIGHT:g}], "
                                   f"not {_shown(v)}")
        for dof, v in dict(self.preferred).items():
            if not (_number(v) and abs(v) <= MAX_PREFERRED_RAD):
                raise IKInputError(f"task: preferred angle of {str(dof)[:80]} must be finite and within "
                                   f"+-{math.degrees(MAX_PREFERRED_RAD):g} degrees, not {_shown(v)} radians")
        if not (_number(self.prior) and 0 <= self.prior <= MAX_WEIGHT):
            raise IKInputError(f"task: prior weight must be in [0, {MAX_WEIGHT:g}], not {_shown(self.prior)}")

    def handle(self, bone: str) -> Handle | None:
        return next((h for h in self.handles if h.bone == bone), None)

    def with_handle(self, handle: Handle) -> Task:
        """This task with ``handle`` added, or replacing the one on its bone."""
        rest = [h for h in self.handles if h.bone != handle.bone]
        return replace(self, handles=tuple(rest) + (handle,))

    def without(self, bone: str) -> Task:
        return replace(self, handles=tuple(h for h in self.handles if h.bone != bone))

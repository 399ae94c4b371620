"""The animation model: :class:`Animation`, :class:`Key`, :class:`Constraint` (no GL, no files).

An animation is a skeleton, a frame rate, a frame range ``first..last`` (inclusive), an
optional **base** motion (the clip being edited: its frame numbers are the animation's),
keys and constraints. Every object is frozen and checked when made: a bad one raises
:class:`~ikpose.errors.AnimationError` naming the field (``keys[2].frame``). Key values
outside the ASF limits are **clamped, with a warning** (:attr:`Animation.warnings`), to
the limits widened to the base's own value at that frame (mocap often sits a little outside
its skeleton's limits, and an edit must not pull it in).

A key's values are the state ``q = [dofs, root translation]`` ``(n_dofs + 3,)`` (radians, raw
units), the layout of :func:`ikpose.core.fk.pose_state`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import AnimationError


class Interpolation(str, Enum):
    """How the interval that starts at a key moves to the next key."""

    STEP = "step"  # hold the key's values (blocking)
    LINEAR = "linear"
    SMOOTH = "smooth"  # monotone cubic Hermite, auto-clamped tangents (ikpose.anim.curves)


class ConstraintKind(str, Enum):
    PLANT = "plant"  # the bone's end stays where it is on the range's first frame (foot lock)
    GOAL = "goal"  # the bone's end at a world point over the range


@dataclass(frozen=True, eq=False)
class Key:
    """A key at ``frame``: ``state (n_dofs + 3,)`` the pose ([dofs, root translation]);
    ``bones`` the bones it keys (None: the whole pose; ``"root"``'s name keys the root's
    rotation and translation); ``interpolation`` of the interval starting here; ``blend``
    frames over which a layered edit fades in before the first key and out after the last."""

    frame: int
    state: np.ndarray
    bones: frozenset | None = None
    interpolation: Interpolation = Interpolation.SMOOTH
    blend: int = 0

    def __post_init__(self):
        object.__setattr__(self, "state", np.array(self.state, dtype=float).reshape(-1))
        object.__setattr__(self, "interpolation", _interp(self.interpolation, "interpolation"))
        if self.bones is not None:
            object.__setattr__(self, "bones", frozenset(str(b) for b in self.bones))

    @classmethod
    def of_pose(cls, frame: int, pose: Pose, **kwargs) -> Key:
        return cls(int(frame), np.concatenate([np.asarray(pose.dofs, float), np.asarray(pose.root_translation, float)]),
                   **kwargs)

    @property
    def pose(self) -> Pose:
        return Pose(self.state[-3:].copy(), self.state[:-3].copy())


def _interp(value, what: str) -> Interpolation:
    try:
        return Interpolation(value)
    except ValueError:
        raise AnimationError(f"{what}: {value!r} is not one of step, linear, smooth") from None


@dataclass(frozen=True)
class Constraint:
    """``kind`` (plant or goal) on ``bone`` over ``frames (first, last)`` (inclusive), fading
    in over ``blend`` frames before and out over ``blend`` frames after; ``target (3,)`` the
    goal's world point (raw units); a plant's is optional: without one its bone stays where
    it is on the range's first frame, with one it is held there (a foot locked at the mean
    of its contact)."""

    kind: ConstraintKind
    bone: str
    frames: tuple
    blend: int = 0
    target: tuple | None = None

    def __post_init__(self):
        try:
            object.__setattr__(self, "kind", ConstraintKind(self.kind))
        except ValueError:
            raise AnimationError(f"kind: {self.kind!r} is not plant or goal") from None
        fr = tuple(self.frames) if isinstance(self.frames, (tuple, list)) else ()
        if len(fr) != 2 or not all(_is_int(f) for f in fr) or fr[0] > fr[1]:
            raise AnimationError(f"frames: {self.frames!r} is not [first, last] with first <= last")
        object.__setattr__(self, "frames", (int(fr[0]), int(fr[1])))
        if not _is_int(self.blend) or self.blend < 0:
            raise AnimationError(f"blend: {self.blend!r} is not a whole number of frames >= 0")
        object.__setattr__(self, "blend", int(self.blend))
        if self.kind is ConstraintKind.GOAL:
            t = self.target
            if t is None or len(t) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in t):
                raise AnimationError(f"target: a goal needs a finite point [x, y, z], not {t!r}")
            object.__setattr__(self, "target", tuple(float(v) for v in t))
        elif self.target is not None:  # a plant at a given point (a clean-up's lock at a contact's mean)
            t = self.target
            if len(t) != 3 or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in t):
                raise AnimationError(f"target: a plant's target is a finite point [x, y, z], not {t!r}")
            object.__setattr__(self, "target", tuple(float(v) for v in t))

    @property
    def reach(self) -> tuple[int, int]:
        """The frames it touches, fades included."""
        return self.frames[0] - self.blend, self.frames[1] + self.blend


def _is_int(v) -> bool:
    return isinstance(v, (int, np.integer)) and not isinstance(v, bool)


@dataclass(frozen=True, eq=False)
class Animation:
    """``skeleton``, ``fps``, frames ``first..last``, an optional ``base`` motion (its frame
    numbers are the animation's), ``keys`` (sorted by frame on creation), ``constraints``;
    ``skeleton_path`` / ``base_path`` where they came from (for saving); ``warnings`` what was
    clamped."""

    skeleton: Skeleton
    fps: float
    first: int
    last: int
    base: object | None = None  # an ikpose.formats.amc.Motion
    keys: tuple = ()
    constraints: tuple = ()
    skeleton_path: str | None = None
    base_path: str | None = None
    warnings: tuple = field(default=(), compare=False)

    def __post_init__(self):
        if not (isinstance(self.fps, (int, float)) and math.isfinite(self.fps) and 0 < self.fps <= 10000):
            raise AnimationError(f"fps: {self.fps!r} is not a frame rate in (0, 10000]")
        if not (_is_int(self.first) and _is_int(self.last)) or self.first > self.last:
            raise AnimationError(f"frames: [{self.first!r}, {self.last!r}] is not [first, last] with first <= last")
        object.__setattr__(self, "first", int(self.first))
        object.__setattr__(self, "last", int(self.last))
        if self.base is not None:
            nums = np.asarray(self.base.frame_numbers)
            if len(nums) == 0:
                raise AnimationError("base: the base motion has no frames")
            if self.first < nums[0] or self.last > nums[-1]:
                raise AnimationError(f"frames: [{self.first}, {self.last}] runs outside the base's frames "
                                     f"{int(nums[0])}..{int(nums[-1])}")
        keys, warns = _checked_keys(self, tuple(self.keys))
        object.__setattr__(self, "keys", keys)
        object.__setattr__(self, "constraints", _checked_constraints(self, tuple(self.constraints)))
        object.__setattr__(self, "warnings", tuple(self.warnings) + warns)

    # -- reading ---------------------------------------------------------------------------
    @property
    def n_frames(self) -> int:
        return self.last - self.first + 1

    @property
    def frames(self) -> np.ndarray:
        """``(F,)`` the frame numbers."""
        return np.arange(self.first, self.last + 1)

    def key_at(self, frame: int) -> Key | None:
        return next((k for k in self.keys if k.frame == frame), None)

    def base_state(self, frame: int) -> np.ndarray | None:
        """The base's state ``(n_dofs + 3,)`` at ``frame`` (None without a base)."""
        if self.base is None:
            return None
        k = int(frame) - int(self.base.frame_numbers[0])
        p = self.base.poses
        return np.concatenate([np.asarray(p.dofs[k], float), np.asarray(p.root_translation[k], float)])

    # -- editing (each returns a new, checked Animation) ------------------------------------
    def with_key(self, key: Key) -> Animation:
        """This animation with ``key`` added, or replacing the key on its frame."""
        return replace(self, keys=tuple(k for k in self.keys if k.frame != key.frame) + (key,), warnings=())

    def without_key(self, frame: int) -> Animation:
        return replace(self, keys=tuple(k for k in self.keys if k.frame != frame), warnings=())

    def with_constraint(self, c: Constraint) -> Animation:
        return replace(self, constraints=tuple(self.constraints) + (c,), warnings=())

    def without_constraint(self, index: int) -> Animation:
        return replace(self, constraints=tuple(c for i, c in enumerate(self.constraints) if i != index), warnings=())


def bone_mask(skel: Skeleton, bones) -> np.ndarray:
    """``(n_dofs + 3,)`` bool: the state entries of ``bones`` (names; None: all). The root's
    name covers its rotation dofs and the root translation."""
    m = np.zeros(skel.n_dofs + 3, dtype=bool)
    if bones is None:
        m[:] = True
        return m
    for name in bones:
        b = skel.index(name)
        sl = skel.dof_slice(b)
        m[sl] = True
        if b == 0:
            m[-3:] = True
    return m


def _checked_keys(anim: Animation, keys: tuple) -> tuple[tuple, tuple]:
    skel = anim.skeleton
    nq = skel.n_dofs + 3
    keys = tuple(sorted(keys, key=lambda k: int(getattr(k, "frame", 0)) if _is_int(getattr(k, "frame", 0)) else 0))
    seen: set[int] = set()
    out, warns = [], []
    for i, k in enumerate(keys):
        at = f"keys[{i}]"
        if not isinstance(k, Key):
            raise AnimationError(f"{at}: expected a Key, not {type(k).__name__}")
        if not _is_int(k.frame) or not anim.first <= k.frame <= anim.last:
            raise AnimationError(f"{at}.frame: {k.frame!r} is outside the range {anim.first}..{anim.last}")
        if k.frame in seen:
            raise AnimationError(f"{at}.frame: two keys on frame {k.frame}")
        seen.add(int(k.frame))
        if not _is_int(k.blend) or k.blend < 0:
            raise AnimationError(f"{at}.blend: {k.blend!r} is not a whole number of frames >= 0")
        if k.blend > anim.n_frames:
            raise AnimationError(f"{at}.blend: {k.blend} frames is longer than the animation ({anim.n_frames})")
        if k.state.shape != (nq,):
            raise AnimationError(f"{at}.pose: {k.state.shape[0]} values; the skeleton has {nq} (dofs + root)")
        if not np.all(np.isfinite(k.state)):
            raise AnimationError(f"{at}.pose: values must be finite")
        if k.bones is not None:
            for name in sorted(k.bones):
                if name not in skel.names:
                    raise AnimationError(f"{at}.pose.bones: unknown bone {name!r}")
            if not k.bones:
                raise AnimationError(f"{at}.pose: a key needs at least one bone")
        state, w = _clamped(anim, k, at)
        warns += w
        out.append(k if state is k.state else replace(k, state=state))
    return tuple(out), tuple(warns)


def _clamped(anim: Animation, key: Key, at: str) -> tuple[np.ndarray, list]:
    """The key's state within the limits (widened to the base's value at its frame)."""
    skel = anim.skeleton
    lo, hi = skel.limits[:, 0].copy(), skel.limits[:, 1].copy()
    b = anim.base_state(key.frame)
    if b is not None:
        lo, hi = np.minimum(lo, b[:-3]), np.maximum(hi, b[:-3])
    keyed = bone_mask(skel, key.bones)[:-3]
    v = key.state[:-3]
    bad = keyed & ((v < lo - 1e-9) | (v > hi + 1e-9))
    if not bad.any():
        return key.state, []
    names = skel.dof_names()
    warns = []
    for d in np.flatnonzero(bad):
        warns.append(f"{at}.pose: {names[d]} = {math.degrees(v[d]):.6g} deg is outside its limits "
                     f"[{math.degrees(lo[d]):.6g}, {math.degrees(hi[d]):.6g}]: clamped")
    state = key.state.copy()
    state[:-3] = np.where(keyed, np.clip(v, lo, hi), v)
    return state, warns


def _checked_constraints(anim: Animation, cons: tuple) -> tuple:
    skel = anim.skeleton
    for i, c in enumerate(cons):
        at = f"constraints[{i}]"
        if not isinstance(c, Constraint):
            raise AnimationError(f"{at}: expected a Constraint, not {type(c).__name__}")
        if c.bone not in skel.names:
            raise AnimationError(f"{at}.bone: unknown bone {c.bone!r}")
        if skel.index(c.bone) == 0:
            raise AnimationError(f"{at}.bone: the root cannot be planted or given a goal (it has no limb)")
        a, b = c.frames
        if a < anim.first or b > anim.last:
            raise AnimationError(f"{at}.frames: [{a}, {b}] is outside the range {anim.first}..{anim.last}")
        if c.blend > anim.n_frames:
            raise AnimationError(f"{at}.blend: {c.blend} frames is longer than the animation ({anim.n_frames})")
        for j, o in enumerate(cons[:i]):
            if o.bone == c.bone and o.reach[0] <= c.reach[1] and c.reach[0] <= o.reach[1]:
                raise AnimationError(f"{at}.frames: overlaps constraints[{j}] on {c.bone} "
                                     f"(frames {o.frames[0]}..{o.frames[1]}, blends included)")
    return cons

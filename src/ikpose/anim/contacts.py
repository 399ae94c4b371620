"""Foot contacts of a clip: which frames each foot point (ankle, toes) stands on the ground.

The feet are found from the tree (:func:`ikpose.core.limbs.limbs`: every leg's bend bone and
effector), so any ASF/AMC or BVH with legs works, whatever its bone names. Each leg gives two
points: the **ankle** (the end of the shin, the bend bone) and the **toes** (the end of the
foot, the effector), when the foot has a length.

A point is down on a frame when its height above its own standing height (its height in the
rest pose above the lowest foot point there) over the ground is under ``height_on`` and its
horizontal speed under ``speed_on``; it stays down until the height passes ``height_off`` or
the speed ``speed_off`` (hysteresis); runs shorter than ``min_duration`` are dropped. Heights
are fractions of the skeleton's height (:attr:`Skeleton.height`), speeds skeleton heights per
second, so one set of thresholds serves CMU's inches and another system's metres. The ground
is given, or the clip's own: a robust low percentile of the points' standing-corrected heights.

numpy only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import limbs
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import IkposeError


@dataclass(frozen=True)
class FootPoint:
    """One point of a foot: ``name`` (``"left ankle"``, ``"right toes"``), ``leg`` (the
    limb's name, ``"left leg"``), ``bone`` (the point is this bone's end), ``effector`` (the
    leg's foot bone), ``rest_height`` its height above the lowest foot point in the rest pose
    (raw units)."""

    name: str
    leg: str
    bone: int
    effector: int
    rest_height: float


@dataclass(frozen=True)
class ContactSettings:
    """Thresholds of :func:`detect_contacts` (heights: fractions of the skeleton's height;
    speeds: skeleton heights per second; durations: seconds). ``ground`` the ground's height
    in raw units (None: from the clip, the ``percentile`` of the feet's heights)."""

    height_on: float = 0.05
    height_off: float = 0.065
    speed_on: float = 0.15
    speed_off: float = 0.3
    rise: float = 0.008
    min_duration: float = 0.06
    ground: float | None = None
    percentile: float = 2.0

    def __post_init__(self):
        for name in ("height_on", "height_off", "speed_on", "speed_off", "rise", "min_duration", "percentile"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise IkposeError(f"contact settings: {name} must be a number >= 0, not {v!r}")
        if self.height_off < self.height_on or self.speed_off < self.speed_on:
            raise IkposeError("contact settings: the off thresholds must not be below the on thresholds")
        if self.ground is not None and not math.isfinite(self.ground):
            raise IkposeError(f"contact settings: ground must be a finite height, not {self.ground!r}")


@dataclass(frozen=True, eq=False)
class Contacts:
    """Contacts of a clip: ``points`` (P foot points), ``down (F, P)`` bool, ``intervals``
    (per point, ``(first, last)`` frame indices, inclusive, 0-based), ``ground`` (raw units),
    ``heights (F, P)`` above the ground less each point's standing height, ``speeds (F, P)``
    horizontal (raw units per second), ``fps``."""

    points: tuple
    down: np.ndarray
    intervals: tuple
    ground: float
    heights: np.ndarray
    speeds: np.ndarray
    fps: float

    @property
    def count(self) -> int:
        """How many contacts (intervals) over every point."""
        return sum(len(iv) for iv in self.intervals)


def foot_points(skel: Skeleton) -> tuple[FootPoint, ...]:
    """The ankle and toes of every leg of ``skel`` (empty: no legs)."""
    legs = [m for m in limbs(skel) if m.kind == "leg"]
    fk = forward_kinematics(skel, skel.rest_pose())
    ends = np.asarray(fk.ends)
    found = []
    for leg in legs:
        tiny = 1e-6 * skel.height
        if leg.mid >= 0 and leg.mid != leg.effector and skel.lengths[leg.mid] > tiny:
            found.append((f"{leg.side} ankle".strip(), leg, leg.mid))
        if skel.lengths[leg.effector] > tiny:
            found.append((f"{leg.side} toes".strip(), leg, leg.effector))
    if not found:
        return ()
    low = min(float(ends[b, 1]) for _, _, b in found)
    return tuple(FootPoint(name, leg.name, int(b), int(leg.effector), float(ends[b, 1]) - low)
                 for name, leg, b in found)


def point_positions(skel: Skeleton, poses: Pose, points) -> np.ndarray:
    """``(F, P, 3)`` world positions of the foot ``points`` over the frames of ``poses``."""
    fk = forward_kinematics(skel, poses)
    ends = np.asarray(fk.ends)
    if ends.ndim == 2:
        ends = ends[None]
    return ends[:, [p.bone for p in points]]


def clip_ground(points, positions: np.ndarray, percentile: float = 2.0) -> float:
    """The ground of a clip: the ``percentile`` of the points' heights less their standing
    heights, over every frame (robust to a few frames of noise below the floor)."""
    rest = np.array([p.rest_height for p in points])
    return float(np.percentile(positions[:, :, 1] - rest, percentile))


def horizontal_speed(positions: np.ndarray, fps: float) -> np.ndarray:
    """``(F, P)`` horizontal (x, z) speed of each point, central differences (one-sided at
    the ends), raw units per second."""
    xz = positions[:, :, [0, 2]]
    if len(xz) < 2:
        return np.zeros(xz.shape[:2])
    v = np.gradient(xz, axis=0) * fps
    return np.linalg.norm(v, axis=-1)


def runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """``(first, last)`` of every run of True in ``mask (F,)`` (inclusive)."""
    m = np.concatenate([[False], np.asarray(mask, bool), [False]])
    d = np.flatnonzero(np.diff(m.astype(np.int8)))
    return [(int(a), int(b) - 1) for a, b in zip(d[::2], d[1::2], strict=True)]


def hysteresis(on: np.ndarray, stay: np.ndarray, heights: np.ndarray, rise: float) -> np.ndarray:
    """``(F,)`` bool: True from a frame where ``on`` holds while ``stay`` keeps holding and
    the height stays within ``rise`` of its lowest since the contact began (a heel lifting
    at toe-off leaves the ground, wherever the floor is). A point that left by rising comes
    down again only when it is back within ``rise`` of that lowest or has left the ``stay``
    band in between."""
    out = np.zeros(len(on), dtype=bool)
    state, low, rose = False, 0.0, False
    for t in range(len(on)):
        h = float(heights[t])
        if state:
            low = min(low, h)
            state = bool(stay[t]) and h <= low + rise
            rose = not state and bool(stay[t])
        else:
            if rose and not stay[t]:
                rose = False
            if on[t] and (not rose or h <= low + rise):
                state, low, rose = True, h, False
        out[t] = state
    return out


def close_gaps(mask: np.ndarray, gap: int) -> np.ndarray:
    """``mask (F,)`` with every run of False of at most ``gap`` frames between two Trues
    filled (a one-frame dropout does not split a contact)."""
    out = np.asarray(mask, bool).copy()
    r = runs(~out)
    for a, b in r:
        if a > 0 and b < len(out) - 1 and b - a + 1 <= gap:
            out[a:b + 1] = True
    return out


def detect_contacts(skel: Skeleton, poses: Pose, fps: float, settings: ContactSettings | None = None,
                    *, positions: np.ndarray | None = None) -> Contacts:
    """The contacts of the clip ``poses`` (``(F, n_dofs)`` batched) at ``fps`` frames per
    second (see the module docstring); ``positions (F, P, 3)`` the foot points' positions
    if already computed (:func:`point_positions`)."""
    s = settings or ContactSettings()
    if not (math.isfinite(fps) and fps > 0):
        raise IkposeError(f"contacts: fps must be a positive number, not {fps!r}")
    points = foot_points(skel)
    F = len(np.atleast_2d(poses.dofs))
    if not points or F == 0:
        return Contacts(points, np.zeros((F, len(points)), bool), tuple(() for _ in points),
                        float(s.ground or 0.0), np.zeros((F, len(points))), np.zeros((F, len(points))), float(fps))
    pos = point_positions(skel, poses, points) if positions is None else positions
    ground = clip_ground(points, pos, s.percentile) if s.ground is None else float(s.ground)
    rest = np.array([p.rest_height for p in points])
    heights = pos[:, :, 1] - ground - rest
    speeds = horizontal_speed(pos, fps)
    size = skel.height
    on = (heights < s.height_on * size) & (speeds < s.speed_on * size)
    stay = (heights < s.height_off * size) & (speeds < s.speed_off * size)
    min_frames = max(1, int(round(s.min_duration * fps)))
    down = np.zeros((F, len(points)), dtype=bool)
    intervals = []
    for k in range(len(points)):
        held = close_gaps(hysteresis(on[:, k], stay[:, k], heights[:, k], s.rise * size), max(1, min_frames // 3))
        keep = [(a, b) for a, b in runs(held) if b - a + 1 >= min_frames]
        for a, b in keep:
            down[a:b + 1, k] = True
        intervals.append(tuple(keep))
    return Contacts(points, down, tuple(intervals), ground, heights, speeds, float(fps))

"""Foot-skate clean-up of one clip: contacts, locks, the solve, and what it changed.

:func:`clean_clip` detects the contacts (:mod:`ikpose.anim.contacts`), locks each at its mean
position and solves the legs per frame (:mod:`ikpose.anim.footlock`), then measures the
result (:mod:`ikpose.anim.sliding`): sliding before and after on the contacts found in the
clip, the largest change of the joints outside the legs and the median change above the hips,
new limit violations, and bones whose largest frame-to-frame move grew past the clip's own.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from ikpose.anim.contacts import Contacts, ContactSettings, detect_contacts, foot_points, point_positions
from ikpose.anim.footlock import Lock, SolveStats, lock_solve, lock_targets, locks_from_contacts, rigid_locks
from ikpose.anim.reach import HipsMove
from ikpose.anim.sliding import angle_changes, largest_steps, limit_violations, sliding_mm
from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import limbs
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import IkposeError

#: the solves that can stand behind :func:`clean_clip`
SOLVERS = ("locks", "bake")

#: a bone's largest frame-to-frame move after the clean-up may pass the clip's own largest
#: (over every bone) by this factor before it counts as a jump (1%: the hips' smooth move
#: adds a hair to the fastest frame)
JUMP_SLACK = 1.01


@dataclass(frozen=True)
class CleanSettings:
    """``contacts`` the detection's thresholds; ``blend`` the fade in and out of each lock
    (seconds); ``max_hips`` the largest move of the hips where a leg cannot reach (a
    fraction of the skeleton's height); ``max_iterations`` of each frame's solve; ``solver``
    ``"locks"`` (the foot-lock solve, :mod:`ikpose.anim.footlock`) or ``"bake"`` (the same
    locks as plants of an animation, baked by :func:`ikpose.anim.bake`; the hips stay)."""

    contacts: ContactSettings = field(default_factory=ContactSettings)
    blend: float = 0.1
    max_hips: float = 0.02
    max_iterations: int = 30
    solver: str = "locks"

    def __post_init__(self):
        if self.solver not in SOLVERS:
            raise IkposeError(f"clean-up settings: solver must be one of {', '.join(SOLVERS)}, not {self.solver!r}")
        for name in ("blend", "max_hips"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise IkposeError(f"clean-up settings: {name} must be a number >= 0, not {v!r}")

    def blend_frames(self, fps: float) -> int:
        return max(2, int(round(self.blend * fps))) if self.blend > 0 else 0


@dataclass(frozen=True, eq=False)
class CleanResult:
    """A cleaned clip: ``poses`` (batched, ``(F, n_dofs)``), the ``contacts`` found in the
    input, the ``locks``, the ``hips`` move, the solve's ``stats``, the measures (sliding in
    mm per frame, angles in degrees) and ``times`` per stage (ms)."""

    poses: Pose
    contacts: Contacts
    locks: tuple
    hips: HipsMove
    stats: SolveStats
    sliding_before: float
    sliding_after: float
    largest_other_change: float
    median_above_hips: float
    largest_leg_change: float
    limit_violations: int
    jumps: tuple
    times: dict

    @property
    def reduction(self) -> float:
        """Sliding removed, as a fraction of the input's (1.0 when there was none)."""
        return 1.0 - self.sliding_after / self.sliding_before if self.sliding_before > 0 else 1.0

    def summary(self) -> dict:
        """The numbers of the one-line report and of ``--json``."""
        c = self.contacts
        return {"frames": int(len(c.down)), "contacts": c.count,
                "contacts_per_point": {p.name: len(iv) for p, iv in zip(c.points, c.intervals, strict=True)},
                "sliding_before_mm": round(self.sliding_before, 4), "sliding_after_mm": round(self.sliding_after, 4),
                "reduction": round(self.reduction, 4),
                "largest_other_change_deg": round(self.largest_other_change, 4),
                "median_above_hips_deg": round(self.median_above_hips, 4),
                "largest_leg_change_deg": round(self.largest_leg_change, 4),
                "limit_violations": self.limit_violations, "jumps": list(self.jumps),
                "hips_moved_frames": self.hips.frames, "hips_largest_move": round(self.hips.largest, 6),
                "solved_frames": self.stats.frames, "unmet_frames": self.stats.unmet,
                "solve_ms": round(self.stats.time_ms, 3), "ground": round(c.ground, 6)}


def leg_bones(skel: Skeleton) -> set[int]:
    """Every bone of a leg's chain and below it (the feet, the toes)."""
    chains = set()
    for m in limbs(skel):
        if m.kind == "leg":
            chains.update(int(b) for b in m.chain)
    out = set(chains)
    for b in range(1, skel.n_bones):  # children come after parents
        if int(skel.parents[b]) in out:
            out.add(b)
    return out


def above_hips(skel: Skeleton) -> list[int]:
    """The bones that are neither the root nor in (or below) a leg."""
    legs = leg_bones(skel)
    return [b for b in range(1, skel.n_bones) if b not in legs]


def detect(skel: Skeleton, poses: Pose, fps: float, settings: CleanSettings | None = None) -> Contacts:
    """The contacts alone (``ikpose clean --dry-run``)."""
    s = settings or CleanSettings()
    return detect_contacts(skel, poses, fps, s.contacts)


def clean_clip(skel: Skeleton, poses: Pose, fps: float, settings: CleanSettings | None = None, *,
               measures: bool = True) -> CleanResult:
    """Remove the foot skate of the clip ``poses`` (batched, F frames) at ``fps``.
    ``measures=False``: only the sliding before and after (the folder runner's summary); the
    other measures are NaN (violations -1, jumps empty)."""
    s = settings or CleanSettings()
    times = {}
    t0 = time.perf_counter()
    points = foot_points(skel)
    before = point_positions(skel, poses, points) if points else np.zeros((len(poses.dofs), 0, 3))
    contacts = detect_contacts(skel, poses, fps, s.contacts, positions=before)
    times["detect_ms"] = (time.perf_counter() - t0) * 1e3
    t0 = time.perf_counter()
    blend = s.blend_frames(fps)
    locks = tuple(rigid_locks(points, before, locks_from_contacts(contacts, before, blend)))
    catch_up = s.contacts.speed_on * skel.height / fps  # a correction changes no faster than a still foot moves
    targets, moved = lock_targets(points, before, list(locks), catch_up)
    times["plan_ms"] = (time.perf_counter() - t0) * 1e3
    t0 = time.perf_counter()
    if s.solver == "bake":
        out, hips, stats = bake_locks(skel, poses, fps, points, locks)
    else:
        out, hips, stats = lock_solve(skel, poses, points, targets, moved, max_hips=s.max_hips, smooth=blend,
                                      max_iterations=s.max_iterations)
    times["solve_ms"] = (time.perf_counter() - t0) * 1e3
    t0 = time.perf_counter()
    found = measure(skel, poses, out, contacts, points, before) if measures else sliding_only(
        skel, out, contacts, points, before)
    times["measure_ms"] = (time.perf_counter() - t0) * 1e3
    return CleanResult(out, contacts, locks, hips, stats, **found, times=times)


def sliding_only(skel: Skeleton, after_poses: Pose, contacts: Contacts, points, before: np.ndarray) -> dict:
    """The sliding before and after; the other measures left unmeasured (NaN, -1, ())."""
    rest = np.array([p.rest_height for p in points])
    mpu = skel.metres_per_unit
    after = point_positions(skel, after_poses, points) if points else before
    nan = float("nan")
    return {"sliding_before": sliding_mm(before, contacts.heights, contacts.down, mpu),
            "sliding_after": sliding_mm(after, after[:, :, 1] - contacts.ground - rest, contacts.down, mpu)
            if points else 0.0,
            "largest_other_change": nan, "median_above_hips": nan, "largest_leg_change": nan,
            "limit_violations": -1, "jumps": ()}


def bake_locks(skel: Skeleton, poses: Pose, fps: float, points, locks) -> tuple:
    """The locks as plants of an animation over the clip, baked by the animation layer:
    ``(poses, HipsMove (none), SolveStats)``."""
    from ikpose.anim import Animation, bake
    from ikpose.formats.amc import Motion

    F = len(np.atleast_2d(poses.dofs))
    nums = np.arange(1, F + 1)
    base = Motion("clip", nums, poses, True)
    anim = Animation(skel, float(fps), 1, F, base=base, constraints=plants_of(skel, locks, points, nums))
    baked = bake(anim)
    none = HipsMove(np.zeros((F, 3)), 0, 0.0)
    return baked.poses, none, SolveStats(int(baked.stats.frames_solved), float(baked.stats.solve_ms), 0.0, 0)


def measure(skel: Skeleton, before_poses: Pose, after_poses: Pose, contacts: Contacts, points,
            before: np.ndarray) -> dict:
    """Sliding before and after (on the input's contacts), changes, violations, jumps."""
    rest = np.array([p.rest_height for p in points])
    fk_b = forward_kinematics(skel, before_poses)
    fk_a = forward_kinematics(skel, after_poses)
    after = np.asarray(fk_a.ends)[:, [p.bone for p in points]] if points else before
    mpu = skel.metres_per_unit
    slide_b = sliding_mm(before, contacts.heights, contacts.down, mpu)
    slide_a = sliding_mm(after, after[:, :, 1] - contacts.ground - rest, contacts.down, mpu) if points else 0.0
    ang = angle_changes(skel, before_poses, after_poses, world=(fk_b.R_world, fk_a.R_world))
    others = above_hips(skel)
    legs = sorted(leg_bones(skel))
    steps_b = largest_steps(np.asarray(fk_b.starts), np.asarray(fk_b.ends))
    steps_a = largest_steps(np.asarray(fk_a.starts), np.asarray(fk_a.ends))
    grew = np.flatnonzero(steps_a > JUMP_SLACK * steps_b.max(initial=0.0) + 1e-9 * skel.height)
    return {"sliding_before": slide_b, "sliding_after": slide_a,
            "largest_other_change": float(ang[:, others].max(initial=0.0)) if others else 0.0,
            "median_above_hips": float(np.median(ang[:, others])) if others else 0.0,
            "largest_leg_change": float(ang[:, legs].max(initial=0.0)) if legs else 0.0,
            "limit_violations": limit_violations(skel, before_poses, after_poses),
            "jumps": tuple(skel.names[int(b)] for b in grew)}


def fk_positions(skel: Skeleton, poses: Pose) -> tuple[np.ndarray, np.ndarray]:
    """``(starts, ends)`` ``(F, n_bones, 3)`` of a clip (for figures and checks)."""
    fk = forward_kinematics(skel, poses)
    return np.asarray(fk.starts), np.asarray(fk.ends)


__all__ = ["CleanResult", "CleanSettings", "Lock", "clean_animation", "clean_clip", "detect", "measure", "plants"]


def plants(skel: Skeleton, result: CleanResult, frame_numbers) -> tuple:
    """The locks of ``result`` as the animation layer's plant constraints: on each foot
    point's bone, over its contact (the clip's frame numbers), at its lock's point, with the
    lock's blend shortened where two contacts of one point are closer than two blends (the
    animation refuses overlapping plants on one bone)."""
    return plants_of(skel, result.locks, result.contacts.points, frame_numbers)


def plants_of(skel: Skeleton, all_locks, points, frame_numbers) -> tuple:
    """:func:`plants` of ``all_locks`` on the foot ``points``."""
    from ikpose.anim.model import Constraint

    nums = np.asarray(frame_numbers, dtype=np.int64)
    out = []
    by_point: dict = {}
    for lk in sorted(all_locks, key=lambda lk: (lk.point, lk.first)):
        by_point.setdefault(lk.point, []).append(lk)
    for k, locks in sorted(by_point.items()):
        bone = skel.names[points[k].bone]
        for i, lk in enumerate(locks):
            room = [lk.blend]
            if i > 0:
                room.append((lk.first - locks[i - 1].last - 1) // 2)
            if i + 1 < len(locks):
                room.append((locks[i + 1].first - lk.last - 1) // 2)
            out.append(Constraint("plant", bone, (int(nums[lk.first]), int(nums[lk.last])), max(0, min(room)),
                                  lk.target))
    return tuple(out)


def clean_animation(skel: Skeleton, motion, fps: float, result: CleanResult, *, skeleton_path: str | None = None,
                    base_path: str | None = None):
    """The clean-up as an :class:`~ikpose.anim.model.Animation` over the input clip (its
    base) with a plant per contact: what ``ikpose clean --out OUT.json`` saves, for the GUI
    to show on the timeline and a user to move, delete and bake."""
    from ikpose.anim.model import Animation

    nums = np.asarray(motion.frame_numbers)
    return Animation(skel, float(fps), int(nums[0]), int(nums[-1]), base=motion,
                     constraints=plants(skel, result, nums), skeleton_path=skeleton_path, base_path=base_path)

"""The posing-task suite: four tasks an animator does first, run on any skeleton from its rest
pose, and the measures of how natural the result is.

Tasks (each from the rest pose, sized by the skeleton; skipped where the skeleton lacks the
limbs it needs):

- ``hand-up``: a hand above the head;
- ``foot-forward``: a foot forward (and a little up), the other foot pinned;
- ``touch-head``: a hand on the top of the head;
- ``crouch``: the hips down a quarter of the leg length (hip to ankle), both feet pinned and
  flat, the root translating only.

Measures (:class:`Measures`): reached; the smallest knee/elbow flexion among the limbs that
moved (degrees into the bending side: negative is backward; at a hyperextension bound it
counts as that bound's angle, backward); the trunk's total rotation and the head's movement;
the root's turn; the pinned feet's slip and tilt; and the drag loop (target moved out in
steps and back, each step solved from the last): the largest dof difference between the pose before and after.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import junctions, limb_segments, limbs
from ikpose.core.rotations import rotation_angle
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.posing import Handle, RootMotion, Task, bends, drag_solve, place_poles, solve_task
from ikpose.posing.preferred import bend_angle, knee_side, preferred_side

TASKS = ("hand-up", "foot-forward", "touch-head", "crouch")


@dataclass(frozen=True)
class Measures:
    """One task's result on one skeleton with one method (angles in degrees, lengths in
    units of the skeleton height)."""

    task: str
    method: str
    aids: bool
    reached: bool
    error: float
    min_flex: float
    trunk_turn: float
    head_move: float
    root_turn: float
    pin_slip: float
    pin_tilt: float
    loop_drift: float
    iterations: int

    def natural(self) -> list[str]:
        """What is wrong with the pose, as an animator would say it (empty: nothing)."""
        bad = []
        if not self.reached:
            bad.append("target not reached")
        if self.min_flex < -0.5:
            bad.append(f"a knee or elbow bends backward ({self.min_flex:.1f} deg)")
        if self.task != "crouch" and self.trunk_turn > 1.0:
            bad.append(f"the spine turned {self.trunk_turn:.1f} deg")
        if self.task != "crouch" and self.head_move > 0.01:
            bad.append(f"the head moved {100 * self.head_move:.1f}% of the height")
        if self.root_turn > 0.5:
            bad.append(f"the root turned {self.root_turn:.1f} deg")
        if self.pin_slip > 1e-3 or self.pin_tilt > 1.0:
            bad.append(f"a pinned foot slipped {100 * self.pin_slip:.2f}% / tilted {self.pin_tilt:.1f} deg")
        if self.loop_drift > 1.0:
            bad.append(f"a drag loop left a dof {self.loop_drift:.1f} deg off")
        return bad


def _pick(found, kind: str, side: str = "left"):
    same = [m for m in found if m.kind == kind and m.side == side]
    any_ = [m for m in found if m.kind == kind]
    return (same or any_ or [None])[0]


def _other(found, limb):
    return next((m for m in found if m.kind == limb.kind and m is not limb), None)


def task_for(skel: Skeleton, name: str, pose: Pose | None = None) -> tuple[Task, str] | None:
    """``(task, the moving handle's bone)`` of a named task on ``skel`` from ``pose``
    (default: rest), or None when the skeleton has no limbs for it."""
    pose = skel.rest_pose() if pose is None else pose
    fk = forward_kinematics(skel, pose)
    found = limbs(skel)
    height = skel.height
    up = np.array([0.0, 1.0, 0.0])
    head = _pick(found, "other", "")
    arm, leg = _pick(found, "arm"), _pick(found, "leg")

    def at(bone):
        return tuple(float(x) for x in fk.ends[bone])

    if name in ("hand-up", "touch-head"):
        if arm is None or head is None:
            return None
        top = fk.ends[head.effector]
        if name == "hand-up":
            target = top + up * 0.12 * height + (fk.starts[arm.chain[-1]] - top) * np.array([0.4, 0.0, 0.4])
        else:
            target = top + up * 0.02 * height
        return Task((Handle(skel.names[arm.effector], tuple(target)),)), skel.names[arm.effector]
    if leg is None:
        return None
    other = _other(found, leg)
    seg = limb_segments(skel, leg)  # the leg's length: hip to ankle (thigh and shin)
    leg_len = float(skel.lengths[list(seg)].sum()) if seg else float(np.sum(skel.lengths[list(leg.chain)]))
    from ikpose.posing.preferred import character_frame

    frame = character_frame(skel)
    fwd = frame[1] if frame else np.array([0.0, 0.0, 1.0])
    def planted(m):
        """A pin on a foot, flat (its orientation held) where the leg has a foot below the shin."""
        flat = fk.R_world[m.effector] if m.effector != m.mid else None
        return Handle(skel.names[m.effector], at(m.effector), pinned=True, orientation=flat)

    if name == "foot-forward":
        target = fk.ends[leg.effector] + fwd * 0.3 * leg_len + up * 0.15 * leg_len
        hs = [Handle(skel.names[leg.effector], tuple(target))]
        if other is not None:
            hs.append(planted(other))
        return Task(tuple(hs)), skel.names[leg.effector]
    if name == "crouch":
        if other is None:
            return None
        root = fk.starts[0] - up * 0.25 * leg_len
        hs = [Handle(skel.names[0], tuple(root)), planted(leg), planted(other)]
        return Task(tuple(hs), root=RootMotion.TRANSLATE), skel.names[0]
    raise ValueError(f"unknown task {name!r}; choose from {', '.join(TASKS)}")


def _trunk_dofs(skel: Skeleton) -> list[int]:
    junc = junctions(skel)
    bones = set()
    for b in np.flatnonzero(junc):
        bones.update(int(x) for x in skel.chain(int(b)) if x != 0)
    out = []
    for b in sorted(bones):
        sl = skel.dof_slice(b)
        out.extend(d for d in range(sl.start, sl.stop) if skel.layout.kind[d] <= 2)
    return out


def min_flex(skel: Skeleton, before: Pose, after: Pose) -> float:
    """The smallest flexion (degrees) among the knees and elbows that moved: positive on the
    side their preferred bend takes, negative backward; inf if none moved."""
    out = math.inf
    fk = forward_kinematics(skel, after)
    for bd in bends(skel):
        dofs = list(bd.dofs) + [d for b in (bd.upper,) for d in range(skel.dof_slice(b).start, skel.dof_slice(b).stop)]
        if np.allclose(before.dofs[dofs], after.dofs[dofs], atol=1e-9):
            continue
        angle = math.degrees(bend_angle(fk, bd))
        if bd.one_sided:
            pref = np.asarray(bd.preferred)
            sign = np.sign(pref[np.abs(pref) > 0])
            vals = after.dofs[list(bd.dofs)][np.abs(pref) > 0]
            lo_hi = skel.limits[list(bd.dofs)][np.abs(pref) > 0]
            bound = np.where(sign > 0, lo_hi[:, 0], lo_hi[:, 1])
            flex = float(np.min(np.degrees(sign * vals)))
            if np.any(np.abs(vals - bound) < 1e-6):
                flex = min(flex, -abs(math.degrees(float(np.min(np.abs(bound))))))
            out = min(out, flex)
        else:
            side, want = knee_side(fk, bd), preferred_side(skel, after, bd)
            out = min(out, angle if side is not None and want is not None and side @ want > 0 else -angle)
    return out


def measure(
    skel: Skeleton, name: str, method: str = "dls", *, aids: bool = True, loop_steps: int = 12
) -> Measures | None:
    """Run task ``name`` on ``skel`` with ``method`` and measure it (None: not applicable)."""
    made = task_for(skel, name)
    if made is None:
        return None
    task, mover = made
    rest = skel.rest_pose()
    if aids:
        task = place_poles(skel, rest, task)
    res, built = solve_task(skel, rest, task, method, aids=aids)
    drift = loop_drift(skel, task, mover, method, res.pose, aids=aids, steps=loop_steps)
    return measure_pose(skel, name, task, res.pose, method=method, aids=aids, reached=bool(res.converged),
                        error=float(res.error), iterations=int(res.iterations), loop=drift)


def measure_pose(skel: Skeleton, name: str, task: Task, pose: Pose, *, method: str, aids: bool, reached: bool,
                 error: float, iterations: int, loop: float, start: Pose | None = None) -> Measures:
    """The measures of ``pose``, the result of task ``name`` (``task``) from ``start`` (default
    the rest pose), however it was solved (by the CLI or by the GUI); ``loop`` the drag loop's
    drift."""
    rest = skel.rest_pose() if start is None else start
    fk0, fk1 = forward_kinematics(skel, rest), forward_kinematics(skel, pose)
    height = skel.height
    trunk = _trunk_dofs(skel)
    head = next((m.effector for m in limbs(skel) if m.kind == "other"), None)
    slip, tilt = 0.0, 0.0
    for h in task.handles:
        if h.pinned:
            b = skel.index(h.bone)
            slip = max(slip, float(np.linalg.norm(fk1.ends[b] - fk0.ends[b])) / height)
            if h.orientation is not None:  # a planted foot (a leg without a foot has no flat to keep)
                tilt = max(tilt, math.degrees(rotation_angle(fk1.R_world[b] @ fk0.R_world[b].T)))
    root_turn = math.degrees(rotation_angle(fk1.R_world[0] @ fk0.R_world[0].T))
    return Measures(
        name, method, aids, reached, error,
        min_flex(skel, rest, pose),
        float(np.degrees(np.sum(np.abs(pose.dofs[trunk] - rest.dofs[trunk])))) if trunk else 0.0,
        float(np.linalg.norm(fk1.ends[head] - fk0.ends[head])) / height if head is not None else 0.0,
        root_turn, slip, tilt, loop, iterations)


def _limb_length(skel: Skeleton, bone: str) -> float:
    """Length of the limb a handle on ``bone`` moves (the legs' for the root)."""
    b = skel.index(bone)
    found = [m for m in limbs(skel) if b in m.chain] or [m for m in limbs(skel) if m.kind == "leg"] or list(limbs(skel))
    return float(np.sum(skel.lengths[list(found[0].chain)])) if found else 0.1 * skel.height


def loop_drift(skel: Skeleton, task: Task, mover: str, method: str, start: Pose, *, aids: bool = True,
               steps: int = 12) -> float:
    """A drag loop from the solved pose ``start``: ``mover``'s target goes round a circle
    (radius a quarter of the moving limb's length, in the vertical plane facing the
    character) back to where
    it began, each step a drag frame as the GUI solves it (:func:`ikpose.posing.drag_solve`:
    from ``start``, the pose when the drag began). Returns the largest rotation-dof
    difference (degrees) between the pose at the end and ``start``."""
    t0 = np.asarray(task.handle(mover).target, dtype=float)
    radius = 0.25 * _limb_length(skel, mover)
    a, b = np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])
    pose = start
    for k in range(1, steps + 1):
        th = 2.0 * math.pi * k / steps
        p = t0 + radius * ((math.cos(th) - 1.0) * a + math.sin(th) * b)
        t = task.with_handle(task.handle(mover).moved(p))
        res, _ = drag_solve(skel, start, pose, t, method, aids=aids)
        pose = res.pose
    rot = skel.layout.kind <= 2
    return float(np.degrees(np.max(np.abs(pose.dofs[rot] - start.dofs[rot])))) if rot.any() else 0.0

"""Hips placed over planted feet: a crouch the pins can hold (pure, no GL).

Dragging the hips (the root's handle) places them exactly; the legs are then solved to the
pinned feet. Past what the knees and ankles allow (a deep crouch straight down) that solve
can only meet the pins by breaking them: the feet slide and the toes lift. Here the hips give
way instead, as a body does: they go back (behind the feet, the way a crouch sits) with the
trunk leaning forward over the feet to balance, and, if that is not enough, stop short of
the cursor, so the pins hold; the status says so.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.rotations import rotation_angle
from ikpose.posing.preferred import character_frame

#: a pinned handle is held when its bone's end is within this fraction of the height...
HELD = 3e-4
#: ...and its orientation within this angle (radians)
HELD_ANGLE = np.radians(1.0)
#: how far back the hips may go, in leg lengths, tried in this many steps
BACK, BACK_STEPS = 0.5, 5
#: halvings of the way from the drag's start toward the cursor when going back is not enough
SHORTEN_STEPS = 6


def pins_held(skel, pose, handles) -> bool:
    """Whether every pinned handle with a target is met by ``pose``."""
    fk = forward_kinematics(skel, pose)
    for h in handles:
        if not h.pinned or h.target is None:
            continue
        b = skel.index(h.bone)
        if np.linalg.norm(fk.ends[b] - np.asarray(h.target, float)) > HELD * skel.height:
            return False
        turn = np.asarray(h.orientation, float) if h.orientation is not None else None
        if turn is not None and rotation_angle(fk.R_world[b] @ turn.T) > HELD_ANGLE:
            return False
    return True


def leaned(skel, pose, back: np.ndarray, distance: float):
    """``pose`` with the root (and all above it) pitched forward so the trunk leans over feet
    the hips went ``distance`` behind (``back``: the unit backward direction): the lean whose
    chest comes back over the feet, ``asin(distance / half the trunk)``, at most 45 degrees."""
    from ikpose.core.mirror_fit import fit_angles
    from ikpose.core.rotations import axis_angle_matrix

    dofs = [int(d) for d in skel.layout.rot_slot_dof[0] if d >= 0]
    trunk = 0.5 * skel.height * 0.35
    if not dofs or distance <= 0:
        return pose
    angle = float(np.arcsin(min(1.0, distance / trunk)))
    angle = min(angle, np.radians(45.0))
    left = np.cross(back, np.array([0.0, 1.0, 0.0]))  # pitching about it takes the chest forward
    if np.linalg.norm(left) < 1e-9:
        return pose
    fk = forward_kinematics(skel, pose)
    want = axis_angle_matrix(left / np.linalg.norm(left), angle) @ fk.R_world[0]
    c = skel.C[0]
    lim = skel.limits[dofs]
    t, _ = fit_angles(c.T @ want @ c, [int(skel.layout.kind[d]) for d in dofs], pose.dofs[dofs], lim[:, 0], lim[:, 1])
    out = pose.copy()
    out.dofs[dofs] = np.clip(t, lim[:, 0], lim[:, 1])
    return out


def _leg(skel) -> float:
    from ikpose.core.limbs import limb_segments, limbs

    legs = [limb_segments(skel, m) for m in limbs(skel) if m.kind == "leg"]
    legs = [s for s in legs if s is not None]
    return float(skel.lengths[legs[0][0]] + skel.lengths[legs[0][1]]) if legs else 0.25 * skel.height


def hold_planted(skel, task, solve, start, result):
    """``(result, note)``: ``result`` (of ``solve(task, start)``, a task whose hips handle places
    the root) if it holds every pin; else the solve of the nearest hips placement that does:
    the hips moved back (the character's backward, up to :data:`BACK` leg lengths) with the
    trunk leaning over the feet (:func:`leaned`), then, if needed, short of the target toward
    their place in ``start``. ``note`` says what gave way ("" when nothing did)."""
    res, built = result
    hips = next((h for h in task.handles if h.target is not None and skel.index(h.bone) == 0), None)
    if hips is None or not any(h.pinned and h.target is not None for h in task.handles):
        return result, ""
    if pins_held(skel, res.pose, task.handles):
        return result, ""
    frame = character_frame(skel)
    back = -(forward_kinematics(skel, start).R_world[0] @ frame[1]) if frame is not None else np.zeros(3)
    back[1] = 0.0
    n = float(np.linalg.norm(back))
    back = back / n if n > 1e-9 else back
    leg = _leg(skel)
    want = np.asarray(hips.target, float)

    def attempt(point, distance):
        moved = replace(task, handles=tuple(replace(h, target=tuple(float(v) for v in point)) if h is hips else h
                                            for h in task.handles))
        out = solve(moved, leaned(skel, start, back, distance))
        return out if pins_held(skel, out[0].pose, task.handles) else None

    for k in range(1, BACK_STEPS + 1):
        got = attempt(want + back * (BACK * leg * k / BACK_STEPS), BACK * leg * k / BACK_STEPS)
        if got is not None:
            return got, f"the hips went back {BACK * k / BACK_STEPS:.1f} leg lengths so the pinned feet hold"
    home = np.asarray(start.root_translation, float) + back * BACK * leg
    lo, hi, best = 0.0, 1.0, None
    for _ in range(SHORTEN_STEPS):
        mid = 0.5 * (lo + hi)
        got = attempt(home + mid * (want + back * BACK * leg - home), BACK * leg)
        if got is not None:
            lo, best = mid, got
        else:
            hi = mid
    if best is None:
        return result, "the pinned feet cannot hold with the hips here: unpin one (P) to go further"
    return best, "the hips stop short of the cursor: the pinned feet hold (the knees and ankles are at their limits)"

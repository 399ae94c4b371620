"""Preferred angles: the way each knee and elbow prefers to bend (Maya's preferred angle).

A straight limb is a singular pose: no method sees a first-order reason to bend the knee one
way rather than the other, and a joint whose range allows a little hyperextension (CMU knees
and elbows: -10..170 degrees) is as likely to fold backward as forward. The preferred pose
says which way. By default (:func:`default_preferred_pose`), for every leg and arm
(:func:`ikpose.core.limbs.limbs` with two segments):

- a *bend* dof of the lower segment (a rotation across its bone) with a one-sided range
  prefers :data:`PREFERRED_BEND` into the long side of its range;
- a lower segment without one (no limits, as in BVH files) prefers a bend of the same angle
  that puts the knee forward and the elbow back, the character's forward being its left
  (from the limbs' sides) crossed with its up (the spine).

:func:`seed_bends` puts a straight (or backward-bent) limb that has to fold at its preferred
side before a solve, so the first step bends it the way it should.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ikpose.core.fk import dof_axes, forward_kinematics
from ikpose.core.limbs import Limb, limb_segments, limbs
from ikpose.core.memo import per_skeleton
from ikpose.core.skeleton import Pose, Skeleton

#: the default preferred bend of a knee or an elbow, radians (capped at half its long side)
PREFERRED_BEND = math.radians(20.0)
#: a range is one-sided when its short side is at most this fraction of its long side...
ONE_SIDED_RATIO = 0.25
#: ...and its long side at least this wide (radians)
MIN_BEND_RANGE = math.radians(45.0)
#: a limb bent less than this (radians) counts as straight
STRAIGHT = math.radians(2.0)


@dataclass(frozen=True)
class Bend:
    """How one limb bends: ``upper`` and ``lower`` bones (thigh and shin, upper arm and
    forearm), ``dofs`` the lower bone's rotation dofs and ``preferred`` their values in the
    preferred pose; ``one_sided`` whether those come from a one-sided range."""

    limb: Limb | None  # None: a bend measured on two bones alone
    upper: int
    lower: int
    dofs: tuple[int, ...]
    preferred: tuple[float, ...]
    one_sided: bool


def _rotation_dofs(skel: Skeleton, b: int) -> list[int]:
    sl = skel.dof_slice(b)
    return [d for d in range(sl.start, sl.stop) if skel.layout.kind[d] <= 2]


def character_frame(skel: Skeleton) -> tuple[np.ndarray, np.ndarray] | None:
    """``(up, forward)`` unit vectors of the rest pose, or None if nothing tells.

    Up runs along the spine. Forward is a weighted vote of what the rest pose shows: the
    feet's horizontal direction where they point within 45 degrees of level (weight 2x how
    level), knees bent in the rest pose (the knee's side, 1 each) and elbows (the elbow's
    side, backward, 0.5 each), and the character's left (from the limbs' sides) crossed with up
    (0.75: files are sometimes mirrored, so names alone do not decide)."""
    fk = forward_kinematics(skel, skel.rest_pose())
    found = limbs(skel)
    up = np.array([0.0, 1.0, 0.0])
    tops = [m.junction for m in found if m.kind == "arm"] or [m.junction for m in found if m.kind == "other"]
    if tops:
        v = fk.starts[tops[0]] - fk.starts[0]
        if np.linalg.norm(v) > 1e-9:
            up = v / np.linalg.norm(v)

    def flat(v):
        v = np.asarray(v, dtype=float) - (np.asarray(v, dtype=float) @ up) * up
        n = float(np.linalg.norm(v))
        return v / n if n > 1e-9 else None

    vote = np.zeros(3)
    left = np.zeros(3)
    for m in found:
        if m.kind in ("leg", "arm") and m.side in ("left", "right"):
            left += (1.0 if m.side == "left" else -1.0) * (fk.ends[m.chain[-1]] - fk.starts[0])
        if m.kind == "leg" and m.effector != m.mid:
            d = fk.ends[m.effector] - fk.starts[m.effector]
            n = float(np.linalg.norm(d))
            h = float(np.linalg.norm(d - (d @ up) * up)) / n if n > 1e-12 else 0.0
            fd = flat(d)
            if h > 0.7 and fd is not None:  # a foot pointing mostly down tells nothing
                vote += 2.0 * h * fd
        seg = limb_segments(skel, m) if m.kind in ("leg", "arm") else None
        if seg is not None:
            bd = Bend(m, seg[0], seg[1], (), (), False)
            side = knee_side(fk, bd)
            fs = flat(side) if side is not None else None
            if fs is not None and bend_angle(fk, bd) > math.radians(3.0):
                vote += (1.0 if m.kind == "leg" else -0.5) * fs
    left_flat = flat(left)
    across = flat(np.cross(left_flat, up)) if left_flat is not None else None
    if across is not None:
        vote += 0.75 * across
    fwd = flat(vote)
    return None if fwd is None else (up, fwd)


def _one_sided(skel: Skeleton, axes: np.ndarray, d: int) -> float | None:
    """The preferred value of dof ``d`` if it is a bend with a one-sided range, else None."""
    lo, hi = (float(x) for x in skel.limits[d])
    if not (math.isfinite(lo) and math.isfinite(hi) and lo <= 0.0 <= hi):
        return None
    short, long_ = min(-lo, hi), max(-lo, hi)
    if long_ < MIN_BEND_RANGE or short > ONE_SIDED_RATIO * long_:
        return None
    b = int(skel.layout.bone[d])
    direction = np.asarray(skel.directions[b], dtype=float)
    n = float(np.linalg.norm(direction)) * max(float(np.linalg.norm(axes[d])), 1e-12)
    if n > 1e-12 and abs(float(axes[d] @ direction)) / n >= 0.7:
        return None  # a twist about the bone, not a bend
    return (1.0 if hi >= -lo else -1.0) * min(PREFERRED_BEND, 0.5 * long_)


def bend_to(skel: Skeleton, pose: Pose, dofs, upper: int, lower: int, side: np.ndarray,
            angle: float) -> np.ndarray | None:
    """Values of ``dofs`` (the lower bone's rotation dofs) that bend the limb by ``angle``
    with the knee on ``side`` (unit, world): the lower bone turned to point ``angle`` away
    from the upper bone's direction, toward ``-side``; least squares over the dofs' world
    axes, three Gauss-Newton rounds. None if the dofs cannot turn it so (a hinge across)."""
    dofs = list(dofs)
    p = pose.copy()
    for _ in range(3):
        fk = forward_kinematics(skel, p)
        up = fk.starts[lower] - fk.starts[upper]
        low = fk.ends[lower] - fk.starts[lower]
        if np.linalg.norm(up) < 1e-12 or np.linalg.norm(low) < 1e-12:
            return None
        up, low = up / np.linalg.norm(up), low / np.linalg.norm(low)
        s = side - (side @ up) * up
        if np.linalg.norm(s) < 1e-9:
            return None
        s = s / np.linalg.norm(s)
        want = math.cos(angle) * up - math.sin(angle) * s
        axis = np.cross(low, want)
        sin_t, cos_t = float(np.linalg.norm(axis)), float(low @ want)
        if sin_t < 1e-12:
            if cos_t > 0:
                break
            axis, sin_t = s, 1.0  # opposite: turn about any axis across
        rotvec = axis / sin_t * math.atan2(sin_t, cos_t)
        axes, _ = dof_axes(skel, fk)
        a = axes[dofs].T  # (3, k)
        step, *_ = np.linalg.lstsq(a, rotvec, rcond=None)
        p.dofs[dofs] += step
    fk = forward_kinematics(skel, p)
    got = knee_side(fk, Bend(None, upper, lower, tuple(dofs), (), False))
    if (
        got is None
        or float(got @ side) <= 0.0
        or abs(bend_angle(fk, Bend(None, upper, lower, (), (), False)) - angle) > 0.5 * angle
    ):
        return None
    return p.dofs[dofs]


@per_skeleton
def bends(skel: Skeleton) -> tuple[Bend, ...]:
    """One :class:`Bend` per leg and arm with two segments and a preferred side."""
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    axes, _ = dof_axes(skel, fk)
    frame: tuple | bool | None = None
    out = []
    for m in limbs(skel):
        seg = limb_segments(skel, m) if m.kind in ("leg", "arm") else None
        if seg is None:
            continue
        upper, lower = seg
        dofs = _rotation_dofs(skel, lower)
        values = [_one_sided(skel, axes, d) for d in dofs]
        if any(v is not None for v in values):
            out.append(Bend(m, upper, lower, tuple(dofs), tuple(v or 0.0 for v in values), True))
            continue
        if frame is None:
            frame = character_frame(skel) or False
        if not frame:
            continue
        side = frame[1] if m.kind == "leg" else -frame[1]  # knees forward, elbows back
        vals = bend_to(skel, rest, dofs, upper, lower, side, PREFERRED_BEND)
        if vals is not None:
            lim = skel.limits[dofs]
            vals = np.clip(vals, lim[:, 0], lim[:, 1])
            out.append(Bend(m, upper, lower, tuple(dofs), tuple(float(v) for v in vals), False))
    return tuple(out)


def bend_for(skel: Skeleton, bone: int | str) -> Bend | None:
    """The :class:`Bend` of the limb that a handle on ``bone`` moves (``bone`` at or below
    the limb's lower segment), or None."""
    b = skel.index(bone) if isinstance(bone, str) else int(bone)
    path = set(int(x) for x in skel.chain(b))
    return next((bd for bd in bends(skel) if bd.lower in path), None)


def default_preferred_pose(skel: Skeleton) -> Pose:
    """The rest pose with every knee and elbow at its preferred bend."""
    pose = skel.rest_pose()
    for bd in bends(skel):
        pose.dofs[list(bd.dofs)] = bd.preferred
    return pose


def bend_angle(fk, bend: Bend) -> float:
    """The limb's bend (radians): the angle between the upper and lower segments."""
    a = fk.starts[bend.lower] - fk.starts[bend.upper]
    b = fk.ends[bend.lower] - fk.starts[bend.lower]
    na, nb = float(np.linalg.norm(a)), float(np.linalg.norm(b))
    if na < 1e-12 or nb < 1e-12:
        return 0.0
    return float(np.arccos(np.clip(a @ b / (na * nb), -1.0, 1.0)))


def knee_side(fk, bend: Bend) -> np.ndarray | None:
    """Unit direction of the middle joint from the line top -> lower end, or None if straight."""
    h, k, a = fk.starts[bend.upper], fk.starts[bend.lower], fk.ends[bend.lower]
    u = a - h
    if np.linalg.norm(u) < 1e-12:
        return None
    u = u / np.linalg.norm(u)
    off = (k - h) - ((k - h) @ u) * u
    n = float(np.linalg.norm(off))
    return off / n if n > 1e-9 * max(float(np.linalg.norm(a - h)), 1e-12) else None


def preferred_side(skel: Skeleton, pose: Pose, bend: Bend, preferred: Pose | None = None) -> np.ndarray | None:
    """Where the knee goes (unit, world) if the limb takes its preferred bend from ``pose``."""
    p = pose.copy()
    p.dofs[list(bend.dofs)] = (preferred.dofs[list(bend.dofs)] if preferred is not None else bend.preferred)
    return knee_side(forward_kinematics(skel, p), bend)


def seed_bends(skel: Skeleton, pose: Pose, limbs_to_fold, preferred: Pose | None = None,
               sides: dict | None = None) -> tuple[Pose, list[int]]:
    """``pose`` with each :class:`Bend` of ``limbs_to_fold`` that is straight (or bent to the
    wrong side) put at its preferred bend: one-sided dofs at their preferred values, others
    turned toward the knee's side (``sides[lower]``, a pole's direction, else the preferred
    side). Returns the new pose and the lower bones it changed."""
    out = pose.copy()
    changed = []
    for bd in limbs_to_fold:
        fk = forward_kinematics(skel, out)
        side = (sides or {}).get(bd.lower)
        if side is None:
            side = preferred_side(skel, out, bd, preferred)
        if side is None:
            continue
        current = knee_side(fk, bd)
        straight = bend_angle(fk, bd) < STRAIGHT or current is None
        if not straight and float(current @ side) > 0.3:
            continue  # already bent the right way (within about 70 degrees)
        dofs = list(bd.dofs)
        lim = skel.limits[dofs]
        if bd.one_sided:
            pref = preferred.dofs[dofs] if preferred is not None else np.asarray(bd.preferred)
            cur = out.dofs[dofs]
            # only the one-sided dofs that sit at or past straight move
            new = np.where((np.sign(pref) * cur < STRAIGHT) & (np.abs(pref) > 0), pref, cur)
        else:
            new = bend_to(skel, out, dofs, bd.upper, bd.lower, side, PREFERRED_BEND)
            if new is None:
                continue
        out.dofs[dofs] = np.clip(new, lim[:, 0], lim[:, 1])
        changed.append(bd.lower)
    return out, changed


def preferred_from_pose(skel: Skeleton, pose: Pose) -> dict[str, float]:
    """Maya's "Set preferred angle": ``{dof name: value}`` of every knee's and elbow's bend
    dofs as they are in ``pose`` (a straight one is left out: it says nothing), for
    ``Task.preferred``."""
    names = skel.dof_names()
    fk = forward_kinematics(skel, pose)
    out = {}
    for bd in bends(skel):
        if bend_angle(fk, bd) > STRAIGHT:
            out.update({names[d]: float(pose.dofs[d]) for d in bd.dofs})
    return out


def assume_preferred(skel: Skeleton, pose: Pose, preferred: Pose | None = None) -> Pose:
    """Maya's "Assume preferred angle": ``pose`` with every knee and elbow at its preferred
    bend (``preferred``: a preferred pose; None: the default), everything else as it was."""
    out = pose.copy()
    for bd in bends(skel):
        dofs = list(bd.dofs)
        out.dofs[dofs] = preferred.dofs[dofs] if preferred is not None else bd.preferred
    return out

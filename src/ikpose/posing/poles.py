"""Pole points of leg and arm handles: where they go by default, and the twist.

A limb's pole (Maya's pole vector, Blender's pole target) is a point the knee or elbow
points at: the plane through the limb's top joint, its middle joint and its end contains it
(the :class:`~ikpose.solvers.goals.Pole` term). :func:`auto_pole` places it a limb's length
out from the middle joint, on the side the limb bends now (a straight limb: the side its
preferred bend would take), so adding a pole changes nothing until it is dragged.
"""

from __future__ import annotations

import math

import numpy as np

from ikpose.core.fk import dof_axes, forward_kinematics
from ikpose.core.rotations import axis_angle_matrix
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.posing.preferred import (
    STRAIGHT,
    Bend,
    _rotation_dofs,
    bend_angle,
    bend_for,
    knee_side,
    preferred_side,
)

#: the limb's own bend sets its pole when it is within about 70 degrees of the preferred side
AGREE = 0.3


def pole_side(skel: Skeleton, pose: Pose, bend: Bend, preferred: Pose | None = None) -> np.ndarray | None:
    """Unit direction (world) the knee or elbow bends toward now, if it is bent by more than
    :data:`~ikpose.posing.preferred.STRAIGHT` roughly the way its preferred bend goes (a
    skeleton whose rest legs stand in an A with the knees a little out is not bent);
    otherwise the direction its preferred bend would take; None if neither says."""
    fk = forward_kinematics(skel, pose)
    side = knee_side(fk, bend) if bend_angle(fk, bend) > STRAIGHT else None
    want = preferred_side(skel, pose, bend, preferred)
    if side is not None and (want is None or float(side @ want) > AGREE):
        return side
    return want if want is not None else side


def auto_pole(skel: Skeleton, pose: Pose, bone: str | int, preferred: Pose | None = None) -> np.ndarray | None:
    """The default pole point ``(3,)`` of a handle on ``bone``: one limb length out from the
    middle joint, toward :func:`pole_side`; None if ``bone`` is not on a leg or an arm."""
    bend = bend_for(skel, bone)
    if bend is None:
        return None
    side = pole_side(skel, pose, bend, preferred)
    if side is None:
        return None
    fk = forward_kinematics(skel, pose)
    length = float(skel.lengths[bend.upper] + skel.lengths[bend.lower])
    return fk.starts[bend.lower] + side * length


def twisted_pole(skel: Skeleton, pose: Pose, bend: Bend, pole, twist_degrees: float, target=None) -> np.ndarray:
    """``pole (3,)`` turned by ``twist_degrees`` about the line from the limb's top joint to
    ``target`` (the handle's target; None: the limb's end now)."""
    p = np.asarray(pole, dtype=float)
    if not twist_degrees:
        return p
    fk = forward_kinematics(skel, pose)
    top = fk.starts[bend.upper]
    end = np.asarray(target, dtype=float) if target is not None else fk.ends[bend.lower]
    axis = end - top
    if np.linalg.norm(axis) < 1e-12:
        return p
    r = axis_angle_matrix(axis / np.linalg.norm(axis), math.radians(twist_degrees))
    return top + r @ (p - top)


#: a bent limb whose knee is further than this (radians) from its pole's side is swivelled
SWIVEL_MIN = math.radians(3.0)


def swivel_to(skel: Skeleton, pose: Pose, bend: Bend, pole) -> Pose | None:
    """``pose`` with the limb of ``bend`` turned about the line from its top joint to its
    end so that its knee or elbow points at ``pole (3,)`` (the upper bone's rotation dofs,
    least squares over their world axes, clamped to their limits): the end stays where it is
    while the knee swings round, as a pole drag does in Maya. None if the limb is straight,
    already points there, or its dofs cannot turn it any nearer."""
    dofs = _rotation_dofs(skel, bend.upper)
    if not dofs:
        return None
    p = pose.copy()
    fk = forward_kinematics(skel, p)
    if bend_angle(fk, bend) <= STRAIGHT:
        return None

    def offset():
        f = forward_kinematics(skel, p)
        top, end = f.starts[bend.upper], f.ends[bend.lower]
        u = end - top
        u = u / np.linalg.norm(u)
        side, want = knee_side(f, bend), np.asarray(pole, float) - top
        want = want - (want @ u) * u
        if side is None or np.linalg.norm(want) < 1e-9:
            return None
        want = want / np.linalg.norm(want)
        return f, u, math.atan2(float(np.cross(side, want) @ u), float(side @ want))

    first = offset()
    if first is None or abs(first[2]) < SWIVEL_MIN:
        return None
    lim = skel.limits[dofs]
    for _ in range(4):
        got = offset()
        if got is None:
            return None
        f, u, phi = got
        if abs(phi) < 1e-4:
            break
        axes, _ = dof_axes(skel, f)
        step, *_ = np.linalg.lstsq(axes[dofs].T, u * phi, rcond=None)
        p.dofs[dofs] = np.clip(p.dofs[dofs] + step, lim[:, 0], lim[:, 1])
    last = offset()
    if last is None or abs(last[2]) >= abs(first[2]) - 1e-3:
        return None
    return p

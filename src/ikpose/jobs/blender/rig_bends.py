"""Which way the exported rig's knees and elbows bend in Blender.

Blender's IK (the legacy solver) starts every evaluation from the pose's basis rotations and
has no preferred angle. From a straight limb (an ASF's rest pose) the first step of a move
that shortens the limb is singular, and a move forward and up asks the knee to *extend*: with
the ASF's range (CMU knees -10..170 degrees) the knee then folds backward to its bound, on
whichever side the pole puts the chain's plane. Two things make the rig bend like the
posing layer's limbs (:mod:`ikpose.posing.preferred`):

* **the natural side only**: the IK limit of the limb's bend axis (the lower bone's dof with
  the largest preferred value) is cut at 0 on the far side (knee -10..170 -> 0..170; a free
  BVH-style knee gets 0..180 on its bend side), and its other axes are locked for IK (a
  hinge, as animators rig knees: a ball-jointed knee would swing out of the pole's plane).
  IK locks and limits bind only the solver: the bone still turns anywhere by hand (FK), and
  the exported pose is untouched;
* **a pre-bend**: a limb straighter than :data:`PRE_BEND` (or bent the wrong way) starts IK
  from that small bend toward its preferred side (its pose *basis*; the IK target stays at
  the pose's effector end, where the solver straightens it again), so the first step knows
  which way to fold.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import DofKind, Pose, Skeleton
from ikpose.posing.preferred import PREFERRED_BEND, Bend, bend_angle, bend_for, knee_side, preferred_side

#: a limb bent less than this (radians) toward its preferred side starts Blender's IK from it
PRE_BEND = math.radians(5.0)


@dataclass(frozen=True)
class NaturalBend:
    """The bend of one handle's limb: ``bend`` (its :class:`~ikpose.posing.preferred.Bend`),
    ``dof``, the lower bone's dof that bends it (its largest preferred value), that dof's
    Blender ``axis`` (0, 1, 2) and the ``sign`` of that axis's angle toward the preferred side."""

    bend: Bend
    dof: int
    axis: int
    sign: float


def natural_bend(skel: Skeleton, effector: int, mid: int, axis_of, sign_of) -> NaturalBend | None:
    """The :class:`NaturalBend` of a handle on ``effector`` whose bend bone is ``mid``; the
    lower bone's ``axis_of`` / ``sign_of`` map ASF axes to Blender axes (``BoneFrame``). None
    if the limb has no preferred bend."""
    bend = bend_for(skel, effector) if mid >= 0 else None
    if bend is None or bend.lower != mid or not bend.dofs:
        return None
    k = int(np.argmax(np.abs(bend.preferred)))
    if bend.preferred[k] == 0.0:
        return None
    kind = DofKind(int(skel.layout.kind[bend.dofs[k]]))
    sign = float(np.sign(bend.preferred[k])) * sign_of[kind.axis]
    return NaturalBend(bend, int(bend.dofs[k]), axis_of[kind.axis], sign)


def natural_limit(nb: NaturalBend, limit: list[float] | None) -> list[float]:
    """The Blender IK limit ``[lo, hi]`` (radians) of the bend axis: ``limit`` (None: free)
    cut at 0 on the side away from the preferred bend."""
    lo, hi = limit if limit is not None else (-math.pi, math.pi)
    return [0.0, max(hi, 0.0)] if nb.sign > 0 else [min(lo, 0.0), 0.0]


def ik_start(skel: Skeleton, pose: Pose, bends: list[NaturalBend]) -> tuple[Pose, Pose]:
    """``(start, fit)``: ``pose`` with each limb of ``bends`` that is straighter than
    :data:`PRE_BEND`, or bent away from its preferred side, put at a :data:`PRE_BEND` bend
    toward it (the bend dof alone, the hinge Blender's IK turns), and at its preferred bend
    (``fit``: the pose whose plane the pole angle is fitted to, since a straight limb has
    none); other limbs as they are in both."""
    start, fit = pose.copy(), pose.copy()
    fk = forward_kinematics(skel, pose)
    for nb in bends:
        bd = nb.bend
        side, want = knee_side(fk, bd), preferred_side(skel, pose, bd)
        if bend_angle(fk, bd) >= PRE_BEND and side is not None and (want is None or float(side @ want) > 0):
            continue
        value = bd.preferred[bd.dofs.index(nb.dof)]
        start.dofs[nb.dof] = value * (PRE_BEND / PREFERRED_BEND)
        fit.dofs[nb.dof] = value
    return start, fit

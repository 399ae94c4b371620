"""Blender's posed bones back in ASF terms: dof values, and the rotation about axes the ASF
joint does not have (which Blender's IK is free to make when its limits are swing-twist).

A pose bone's armature-space rotation is ``A_b B_b`` (ikpose's world rotation times the
bone's rest frame, :mod:`.rig_spec`), so ``A_b = R_b B_b^T``, the local rotation is
``L_b = A_p^T A_b`` and the ASF dof rotation ``M_b = C_b^T L_b C_b``. Its dofs, in the bone's
dof order: three axes: the Euler angles (of the two equivalent solutions, plus whole turns,
the one nearest the joint's limits); two: Euler angles with the missing axis between them,
which is dropped; one: the angle about that axis that comes nearest ``M``. What the dofs cannot
reproduce is the *off-axis* rotation: the angle of ``R(dofs)^-1 M``.
"""

from __future__ import annotations

import math

import numpy as np

from ikpose.core.rotations import euler_to_matrix, matrix_to_euler
from ikpose.core.skeleton import DofKind, Skeleton


def rotation_angle(m: np.ndarray) -> np.ndarray:
    """Angle (radians) of rotation matrices ``(..., 3, 3)``."""
    tr = np.trace(m, axis1=-2, axis2=-1)
    return np.arccos(np.clip((tr - 1.0) / 2.0, -1.0, 1.0))


def _violation(values: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.maximum(0.0, np.maximum(lo - values, values - hi))


def _nearest_turn(v: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Each angle plus the whole turns that bring it nearest the interval [lo, hi]."""
    lo_f, hi_f = np.isfinite(lo), np.isfinite(hi)
    centre = np.where(lo_f & hi_f, (np.where(lo_f, lo, 0.0) + np.where(hi_f, hi, 0.0)) / 2,
                      np.where(lo_f, np.where(lo_f, lo, 0.0), np.where(hi_f, hi, 0.0)))
    return v + 2 * math.pi * np.round((centre - v) / (2 * math.pi))


def dofs_from_rotation(m: np.ndarray, axes: list[int], lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, float]:
    """Dof values (radians, in ``axes`` order: the order they are applied) of a dof rotation
    ``M (3, 3)``, and the off-axis angle left over (radians)."""
    k = len(axes)
    if k == 0:
        return np.zeros(0), float(rotation_angle(m))
    if k == 3:
        a = matrix_to_euler(m, tuple(axes))
        cands = [a, np.array([a[0] + math.pi, math.pi - a[1], a[2] + math.pi])]
        cands = [_nearest_turn(c, lo, hi) for c in cands]
        best = min(cands, key=lambda c: (float(_violation(c, lo, hi).sum()), float(np.abs(c).sum())))
        return best, float(rotation_angle(euler_to_matrix(best, tuple(axes)).T @ m))
    if k == 2:
        missing = 3 - axes[0] - axes[1]
        a = matrix_to_euler(m, (axes[0], missing, axes[1]))
        vals = _nearest_turn(np.array([a[0], a[2]]), lo, hi)
    else:
        # the angle about the axis nearest M: it maximises trace(R(t)^T M)
        i, j = (axes[0] + 1) % 3, (axes[0] + 2) % 3
        vals = _nearest_turn(np.array([math.atan2(m[j, i] - m[i, j], m[i, i] + m[j, j])]), lo, hi)
    return vals, float(rotation_angle(euler_to_matrix(vals, tuple(axes)).T @ m))


def asf_dofs_from_world(skel: Skeleton, world: np.ndarray, base_dofs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """ASF dofs ``(n_dofs,)`` and per-bone off-axis angles ``(n_bones,)`` (radians) from every
    bone's world rotation ``A (n_bones, 3, 3)``; dofs of bones other than rotations keep
    ``base_dofs``."""
    dofs = np.array(base_dofs, dtype=float)
    off = np.zeros(skel.n_bones)
    lay = skel.layout
    for b in range(skel.n_bones):
        p = int(skel.parents[b])
        parent = world[p] if p >= 0 else np.eye(3)
        local = parent.T @ world[b]
        m = skel.C[b].T @ local @ skel.C[b]
        sl = skel.dof_slice(b)
        rot = [d for d in range(sl.start, sl.stop) if DofKind(int(lay.kind[d])).is_rotation]
        axes = [DofKind(int(lay.kind[d])).axis for d in rot]
        vals, off[b] = dofs_from_rotation(m, axes, skel.limits[rot, 0], skel.limits[rot, 1])
        dofs[rot] = vals
    return dofs, off


def limit_violations(skel: Skeleton, dofs: np.ndarray, which: np.ndarray | None = None) -> np.ndarray:
    """How far (radians or units) each dof of ``which`` (default all) lies outside its limits."""
    idx = np.arange(skel.n_dofs) if which is None else np.asarray(which, dtype=np.int64)
    return _violation(np.asarray(dofs)[idx], skel.limits[idx, 0], skel.limits[idx, 1])


def world_from_blender(skel: Skeleton, bone_frames, matrices: dict) -> np.ndarray:
    """ikpose world rotations ``A (n_bones, 3, 3)`` from Blender's armature-space pose-bone
    matrices (``{name: 3x3 rows}``) and the bones' rest frames (:func:`.rig_spec.frames`)."""
    out = np.empty((skel.n_bones, 3, 3))
    for b, name in enumerate(skel.names):
        out[b] = np.asarray(matrices[name], dtype=float) @ bone_frames[b].B.T
    return out

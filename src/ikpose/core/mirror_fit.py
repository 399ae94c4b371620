"""A bone's rotation dofs from a rotation matrix: the exact Euler angles for three distinct
axes, the best fit for fewer; the branch and the turns chosen by the joint's limits and a
reference (numpy only, leading batch dimensions throughout).

Conventions are those of :mod:`ikpose.core.rotations`: ``axes (k,)`` are the dofs' axis
indices in the order they are applied, so ``R = R_{axes[k-1]}(t[k-1]) ... R_{axes[0]}(t[0])``.
"""

from __future__ import annotations

import numpy as np

from ikpose.core.rotations import axis_angle_matrix, matrix_to_euler, rotation_about
from ikpose.core.skeleton import Skeleton

_TURNS = np.array([-2, -1, 0, 1, 2]) * (2.0 * np.pi)
_SWEEPS = 60


def local_rotations(skel: Skeleton, dofs: np.ndarray, bones) -> np.ndarray:
    """Local rotations ``C M C^-1`` of ``bones (k,)`` for dofs ``(..., n_dofs)`` -> ``(..., k, 3, 3)``."""
    bones = np.asarray(bones, dtype=np.int64)
    lay = skel.layout
    out = np.broadcast_to(np.eye(3), dofs.shape[:-1] + (len(bones), 3, 3)).copy()
    for slot in range(3):  # slot 0 is applied first
        d = lay.rot_slot_dof[bones, slot]
        angle = np.where(d >= 0, dofs[..., np.maximum(d, 0)], 0.0)
        out = axis_angle_matrix(lay.rot_slot_axis[bones, slot], angle) @ out
    return out


def body_rotations(skel: Skeleton, dofs: np.ndarray) -> np.ndarray:
    """Each bone's rotation in the root's frame (the root's own rotation left out; the root's
    is the identity): ``(..., n_bones, 3, 3)``."""
    local = local_rotations(skel, dofs, skel.all_bones)
    out = np.empty_like(local)
    out[..., 0, :, :] = np.eye(3)
    for b in range(1, skel.n_bones):  # parents come first
        out[..., b, :, :] = out[..., int(skel.parents[b]), :, :] @ local[..., b, :, :]
    return out


def _violation(t: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    return np.maximum(lower - t, 0.0) + np.maximum(t - upper, 0.0)


def _nearest_turn(t: np.ndarray, ref: np.ndarray, lower: np.ndarray,
                  upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Each angle plus the whole turn that puts it inside its limits if one does, else nearest
    ``ref``; with its cost (limit violation first, then distance to ``ref``)."""
    cand = t[..., None] + _TURNS
    cost = _violation(cand, lower[..., None], upper[..., None]) * 1e6 + np.abs(cand - ref[..., None])
    pick = np.argmin(cost, axis=-1)
    take = lambda a: np.take_along_axis(a, pick[..., None], axis=-1)[..., 0]  # noqa: E731
    return take(cand), take(cost)


def _axis_fit(x: np.ndarray, axis: int) -> np.ndarray:
    """The angle of the rotation about ``axis`` nearest ``x (..., 3, 3)`` (Frobenius norm)."""
    i, j = (axis + 1) % 3, (axis + 2) % 3
    return np.arctan2(x[..., j, i] - x[..., i, j], x[..., i, i] + x[..., j, j])


def _chain(axes, t: np.ndarray, lo: int, hi: int) -> np.ndarray:
    """``R_{axes[hi-1]} ... R_{axes[lo]}`` for angles ``t (..., k)``."""
    out = np.broadcast_to(np.eye(3), t.shape[:-1] + (3, 3)).copy()
    for s in range(lo, hi):
        out = rotation_about(axes[s], t[..., s]) @ out
    return out


def _coordinate_fit(r: np.ndarray, axes, start: np.ndarray) -> np.ndarray:
    """Best fit by sweeps of exact one-axis fits from ``start`` (any number of dofs)."""
    t = np.array(start, dtype=float)
    k = len(axes)
    for _ in range(_SWEEPS):
        before = t.copy()
        for s in range(k):
            after = _chain(axes, t, s + 1, k)  # applied after slot s
            first = _chain(axes, t, 0, s)  # applied before it
            t[..., s] = _axis_fit(np.swapaxes(after, -1, -2) @ r @ np.swapaxes(first, -1, -2), axes[s])
        if np.all(np.abs(t - before) < 1e-15):
            break
    return t


def pick_equivalent(t: np.ndarray, ref: np.ndarray, lower: np.ndarray, upper: np.ndarray, *,
                    branches: bool) -> np.ndarray:
    """Among the angle sets that give the same rotation as ``t (..., k)``, the one inside the
    limits ``lower, upper (k,)`` if any, else nearest ``ref (..., k)``: whole turns per angle
    and, with ``branches`` (three distinct axes), ``(a + pi, pi - b, c + pi)`` as well."""
    best, best_cost = _nearest_turn(t, ref, lower, upper)
    if not branches:
        return best
    alt = np.stack([t[..., 0] + np.pi, np.pi - t[..., 1], t[..., 2] + np.pi], axis=-1)
    other, other_cost = _nearest_turn(alt, ref, lower, upper)
    take = (np.sum(other_cost, axis=-1) < np.sum(best_cost, axis=-1))[..., None]
    return np.where(take, other, best)


def _euler_fit(r: np.ndarray, axes, ref: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """Three distinct axes: the exact decomposition (:func:`pick_equivalent` chooses the branch).
    At gimbal lock the last angle is ``ref``'s and the first takes the rest."""
    e = matrix_to_euler(r, tuple(axes))
    out = pick_equivalent(e, ref, lower, upper, branches=True)
    locked = np.abs(np.cos(e[..., 1])) < 1e-7
    if np.any(locked):
        fixed = out.copy()
        fixed[..., 2] = ref[..., 2]
        rest = (rotation_about(axes[1], fixed[..., 1]).swapaxes(-1, -2)
                @ rotation_about(axes[2], fixed[..., 2]).swapaxes(-1, -2) @ r)
        first = _axis_fit(rest, axes[0])
        fixed[..., 0] = _nearest_turn(first, ref[..., 0], np.asarray(lower[0]), np.asarray(upper[0]))[0]
        out = np.where(locked[..., None], fixed, out)
    return out


def fit_angles(r: np.ndarray, axes, ref: np.ndarray, lower: np.ndarray,
               upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Angles ``(..., k)`` for dofs about ``axes`` (applied in that order) whose rotation is
    ``r (..., 3, 3)``, exactly where it can be, else nearest (Frobenius); and the angle
    ``(...)`` between ``r`` and what they give (0 when exact). ``ref (..., k)`` and the limits
    ``lower, upper (k,)`` choose among equal answers."""
    axes = tuple(int(a) for a in axes)
    ref = np.asarray(ref, dtype=float)
    if not axes:
        t = np.zeros(r.shape[:-2] + (0,))
    elif len(axes) == 3 and len(set(axes)) == 3:
        t = _euler_fit(r, axes, ref, lower, upper)
    else:
        t = _nearest_turn(_coordinate_fit(r, axes, ref), ref, lower, upper)[0]
    return t, rotation_angle(np.swapaxes(_chain(axes, t, 0, len(axes)), -1, -2) @ r)


def rotation_angle(d: np.ndarray) -> np.ndarray:
    """The angle ``(...)`` of rotations ``d (..., 3, 3)``, accurate near 0 and pi."""
    s = np.stack([d[..., 2, 1] - d[..., 1, 2], d[..., 0, 2] - d[..., 2, 0], d[..., 1, 0] - d[..., 0, 1]], axis=-1)
    return np.arctan2(0.5 * np.linalg.norm(s, axis=-1), 0.5 * (np.trace(d, axis1=-2, axis2=-1) - 1.0))

"""Forward kinematics and the analytic position Jacobian, vectorised over bones and batches.

Per bone ``i`` with parent ``p``::

    A_i     = A_p  C_i M_i C_i^-1        (world rotation; root: A_0 = M_0)
    start_i = end_p + A_p C_i t_i        (t_i: the bone's tx ty tz dofs, usually none)
    end_i   = start_i + (length_i + l_i) A_i direction_i

``M_i`` is the product of the bone's dof rotations in dof order, first listed applied
first (``dof rx ry rz`` -> ``M = Rz Ry Rx``). The root's start and end are the root
translation. Any leading batch dimensions of the pose are carried through.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .skeleton import DofKind, Pose, Skeleton

_EYE = np.eye(3)


class FKResult(NamedTuple):
    """World-space result of FK.

    ``R_world (..., n_bones, 3, 3)``, ``starts``/``ends (..., n_bones, 3)`` and
    ``slots (..., n_bones, 3, 3, 3)``: each bone's three rest-frame slot rotations
    ``S_0, S_1, S_2`` with ``C M C^-1 = S_2 S_1 S_0`` (identity where unused).
    """

    R_world: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    slots: np.ndarray


def _slot_generators(skel: Skeleton) -> tuple[np.ndarray, np.ndarray]:
    """``K = skew(u)`` and ``K @ K`` for each bone's slot axes: ``(n_bones, 3, 3, 3)`` each."""
    cached = skel._cache.get("slot_generators")
    if cached is None:
        from .rotations import skew

        k = skew(skel.layout.rot_slot_axis)
        cached = skel._cache["slot_generators"] = (k, k @ k)
    return cached


def slot_rotations(skel: Skeleton, dofs: np.ndarray) -> np.ndarray:
    """Rotation of every bone's dof slots: ``(..., n_dofs) -> (..., n_bones, 3, 3, 3)``."""
    k, k2 = _slot_generators(skel)
    padded = np.concatenate([dofs, np.zeros(dofs.shape[:-1] + (1,))], axis=-1)
    theta = padded[..., skel.layout.rot_slot_dof]  # index -1 -> the appended zero
    s = np.sin(theta)[..., None, None]
    c = np.cos(theta)[..., None, None]
    return _EYE + s * k + (1.0 - c) * k2


def forward_kinematics(skel: Skeleton, pose: Pose) -> FKResult:
    """World rotations, bone starts and ends for a pose (any leading batch shape)."""
    dofs = np.asarray(pose.dofs, dtype=float)
    root = np.asarray(pose.root_translation, dtype=float)
    if dofs.shape[-1] != skel.n_dofs or root.shape[-1] != 3 or root.shape[:-1] != dofs.shape[:-1]:
        raise ValueError(
            f"pose shapes {root.shape}, {dofs.shape} do not fit a skeleton with {skel.n_dofs} dofs"
        )
    batch = dofs.shape[:-1]
    n = skel.n_bones
    slots = slot_rotations(skel, dofs)
    local = slots[..., 2, :, :] @ slots[..., 1, :, :] @ slots[..., 0, :, :]
    lengths = skel.lengths
    lay = skel.layout
    if np.any(lay.length_dof >= 0):
        padded = np.concatenate([dofs, np.zeros(batch + (1,))], axis=-1)
        lengths = lengths + np.where(lay.length_dof >= 0, padded[..., lay.length_dof], 0.0)
    offsets = lengths[..., None] * skel.directions  # (..., n, 3)
    shifts = None
    if len(lay.trans_dof):
        shifts = np.zeros(batch + (n, 3))
        contrib = dofs[..., lay.trans_dof, None] * lay.trans_axis
        for j, b in enumerate(lay.bone[lay.trans_dof]):
            shifts[..., b, :] += contrib[..., j, :]
    R = np.empty(batch + (n, 3, 3))
    starts = np.empty(batch + (n, 3))
    ends = np.empty(batch + (n, 3))
    R[..., 0, :, :] = local[..., 0, :, :]
    starts[..., 0, :] = root
    ends[..., 0, :] = root
    parents = skel.parents
    for lo, hi in skel.levels[1:]:
        p = parents[lo:hi]
        Rp = R[..., p, :, :]
        R[..., lo:hi, :, :] = Rp @ local[..., lo:hi, :, :]
        st = ends[..., p, :]
        if shifts is not None:
            st = st + (Rp @ shifts[..., lo:hi, :, None])[..., 0]
        starts[..., lo:hi, :] = st
        ends[..., lo:hi, :] = st + (R[..., lo:hi, :, :] @ offsets[..., lo:hi, :, None])[..., 0]
    return FKResult(R, starts, ends, slots)


def dof_axes(skel: Skeleton, fk: FKResult) -> tuple[np.ndarray, np.ndarray]:
    """World axis and pivot of every dof: ``(..., n_dofs, 3)`` each.

    Rotation dof in slot ``s`` of bone ``b``: axis ``A_p S_2 .. S_{s+1} u_s``, pivot the
    bone's start. Translation dof: axis ``A_p u``. ``l`` dof: the bone's world direction.
    """
    lay = skel.layout
    batch = fk.starts.shape[:-2]
    n = skel.n_bones
    Rp = np.empty(batch + (n, 3, 3))
    Rp[..., 0, :, :] = _EYE
    Rp[..., 1:, :, :] = fk.R_world[..., skel.parents[1:], :, :]
    g2 = Rp
    g1 = g2 @ fk.slots[..., 2, :, :]
    g0 = g1 @ fk.slots[..., 1, :, :]
    u = lay.rot_slot_axis  # (n, 3, 3)
    slot_axes = np.stack(
        [(g0 @ u[:, 0, :, None])[..., 0], (g1 @ u[:, 1, :, None])[..., 0], (g2 @ u[:, 2, :, None])[..., 0]], axis=-2
    )  # (..., n, 3 slots, 3)
    axes = np.zeros(batch + (skel.n_dofs, 3))
    used = lay.rot_slot_dof >= 0
    b_idx, s_idx = np.nonzero(used)
    axes[..., lay.rot_slot_dof[b_idx, s_idx], :] = slot_axes[..., b_idx, s_idx, :]
    if len(lay.trans_dof):
        tb = lay.bone[lay.trans_dof]
        axes[..., lay.trans_dof, :] = (Rp[..., tb, :, :] @ lay.trans_axis[:, :, None])[..., 0]
    lb = np.flatnonzero(lay.length_dof >= 0)
    if len(lb):
        axes[..., lay.length_dof[lb], :] = (fk.R_world[..., lb, :, :] @ skel.directions[lb, :, None])[..., 0]
    pivots = fk.starts[..., lay.bone, :]
    return axes, pivots


def rotation_dof_mask(skel: Skeleton) -> np.ndarray:
    """``(n_dofs,)`` bool: which dofs are rotations."""
    return skel.layout.kind <= int(DofKind.RZ)


def position_jacobian(
    skel: Skeleton,
    fk: FKResult,
    bone: int,
    dofs: np.ndarray | None = None,
    *,
    point: np.ndarray | None = None,
    axes_pivots: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Analytic Jacobian of a point on ``bone`` (default: its end) w.r.t. ``dofs``.

    Column for a rotation dof: ``a_i x (e - r_i)``; for a translation or ``l`` dof: its
    axis. Dofs that do not move ``bone`` give zero columns. Returns ``(..., 3, k)`` for
    ``k = len(dofs)`` (all dofs when None). Root translation is not a dof here: its
    columns are the identity.
    """
    if dofs is None:
        dofs = np.arange(skel.n_dofs)
    axes, pivots = axes_pivots if axes_pivots is not None else dof_axes(skel, fk)
    e = fk.ends[..., bone, :] if point is None else np.asarray(point, dtype=float)
    a = axes[..., dofs, :]
    rot = rotation_dof_mask(skel)[dofs]
    cols = np.where(rot[:, None], np.cross(a, e[..., None, :] - pivots[..., dofs, :]), a)
    moves = np.isin(skel.layout.bone[dofs], skel.chain(bone))
    cols = cols * moves[:, None]
    return np.swapaxes(cols, -1, -2)


def world_positions(skel: Skeleton, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """Convenience: ``(starts, ends)`` of every bone, ``(..., n_bones, 3)`` each."""
    r = forward_kinematics(skel, pose)
    return r.starts, r.ends

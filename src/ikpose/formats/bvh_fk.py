"""BVH forward kinematics, with rotation helpers of its own: deliberately independent of the
ikpose core (:mod:`ikpose.core`), so it serves as an independent reference when checking the
ASF/AMC forward kinematics against a third-party BVH conversion."""

from __future__ import annotations

import numpy as np

from ikpose.formats.bvh import _AXIS_INDEX, Bvh

# ---------------------------------------------------------------------------
# Rotations and forward kinematics
# ---------------------------------------------------------------------------

def _axis_rotation(axis: int, rad: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) about coordinate axis 0/1/2 by ``rad``."""
    rad = np.asarray(rad, dtype=np.float64)
    c, s = np.cos(rad), np.sin(rad)
    m = np.zeros(rad.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    m[..., axis, axis] = 1.0
    m[..., i, i] = c
    m[..., j, j] = c
    m[..., i, j] = -s
    m[..., j, i] = s
    return m


def euler_matrix(axes: str, angles_deg) -> np.ndarray:
    """``R = R_axes[0](a0) · R_axes[1](a1) · ...`` for column vectors.

    ``axes`` is e.g. ``"ZXY"``; ``angles_deg`` has shape ``(..., len(axes))``.
    This is the BVH channel convention: the last listed axis acts first.
    """
    a = np.asarray(angles_deg, dtype=np.float64)
    if a.shape[-1:] != (len(axes),):
        raise ValueError(f"angles must have last dimension {len(axes)}, got shape {a.shape}")
    r = np.broadcast_to(np.eye(3), a.shape[:-1] + (3, 3)).copy()
    for k, ax in enumerate(axes.upper()):
        r = r @ _axis_rotation(_AXIS_INDEX[ax], np.radians(a[..., k]))
    return r


def _frame_indices(n: int, frames) -> np.ndarray:
    if frames is None:
        return np.arange(n)
    idx = np.arange(n)[frames]  # ints, slices, int arrays, bool masks
    return np.atleast_1d(idx)


def bvh_fk(
    bvh: Bvh,
    frames=None,
    *,
    position_mode: str = "replace",
    return_rotations: bool = False,
):
    """World position of every joint (incl. end sites) for the given frames.

    ``frames``: None (all), an int, a slice, or an index array/bool mask.
    Returns ``positions`` of shape ``(n_sel, n_joints, 3)`` (an int gives
    ``n_sel == 1``), and with ``return_rotations=True`` also the world rotation
    of every joint, ``(n_sel, n_joints, 3, 3)`` (an end site has its parent's).
    See the module docstring for the conventions, including ``position_mode``
    ("replace": position channels replace the OFFSET components; "add": they
    are added to it).
    """
    if position_mode not in ("replace", "add"):
        raise ValueError("position_mode must be 'replace' or 'add'")
    idx = _frame_indices(bvh.n_frames, frames)
    data = bvh.motion[idx]
    nf, nj = len(idx), bvh.n_joints
    pos = np.zeros((nf, nj, 3))
    rot = np.zeros((nf, nj, 3, 3))
    for i, j in enumerate(bvh.joints):
        t = np.broadcast_to(j.offset, (nf, 3)).copy()
        r = None
        c0 = bvh.channel_start[i]
        for k, ch in enumerate(j.channels):
            col = data[:, c0 + k]
            ax = _AXIS_INDEX[ch[0]]
            if ch.endswith("position"):
                if position_mode == "replace":
                    t[:, ax] = col
                else:
                    t[:, ax] += col
            else:
                m = _axis_rotation(ax, np.radians(col))
                r = m if r is None else r @ m
        if j.parent < 0:
            pos[:, i] = t
            rot[:, i] = np.eye(3) if r is None else r
        else:
            pr = rot[:, j.parent]
            pos[:, i] = pos[:, j.parent] + np.einsum("fab,fb->fa", pr, t)
            rot[:, i] = pr if r is None else pr @ r
    return (pos, rot) if return_rotations else pos


def bvh_rest_positions(bvh: Bvh) -> np.ndarray:
    """Joint positions ``(n_joints, 3)`` of the rest pose: OFFSETs only, all
    channels ignored (so the root sits at its OFFSET)."""
    pos = np.zeros((bvh.n_joints, 3))
    for i, j in enumerate(bvh.joints):
        pos[i] = j.offset if j.parent < 0 else pos[j.parent] + j.offset
    return pos

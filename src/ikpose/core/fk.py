"""Forward kinematics and the analytic position Jacobian, for one pose or any batch.

Per bone ``i`` with parent ``p``::

    A_i     = A_p  C_i M_i C_i^-1        (world rotation; root: A_0 = M_0)
    start_i = end_p + A_p C_i t_i        (t_i: the bone's tx ty tz dofs, usually none)
    end_i   = start_i + (length_i + l_i) A_i direction_i

``M_i`` is the product of the bone's dof rotations in dof order, first listed applied
first (``dof rx ry rz`` -> ``M = Rz Ry Rx``); ``C R_k(t) C^-1`` is a rotation about the
rest-frame axis ``C e_k``. The root's start and end are the root translation.

The work is done by the compiled kernels of :mod:`ikpose.core.kernels` (the same ones the IK
solvers run): one pose in a few microseconds, a motion's frames in parallel.
"""

from __future__ import annotations

import os
import threading
from typing import NamedTuple

import numpy as np

from ikpose.core import aot_loader
from ikpose.core.skeleton import DofKind, Pose, Skeleton
from ikpose.errors import check_argument

#: frames per call of the serial kernel
CHUNK = 65536
#: from this many frames a batch runs on numba's threads (:func:`ikpose.core.fk_kernels.fk_frames`)
PARALLEL_FRAMES = 64
_PARALLEL = threading.Lock()
try:
    _THREADS = max(1, len(os.sched_getaffinity(0)))
except (AttributeError, OSError):
    _THREADS = max(1, os.cpu_count() or 1)


class FKResult(NamedTuple):
    """World-space result of FK.

    ``R_world (..., n_bones, 3, 3)`` world rotation ``A_i`` of each bone,
    ``starts``/``ends (..., n_bones, 3)``; for a single pose also ``axes`` and ``pivots``
    ``(n_dofs + 3, 3)``: each dof's world axis and pivot (see :func:`dof_axes`), the last
    three the root translation's (world axes); None for batches.
    """

    R_world: np.ndarray
    starts: np.ndarray
    ends: np.ndarray
    axes: np.ndarray | None = None
    pivots: np.ndarray | None = None


_F64 = np.dtype(np.float64)
_ONE: list = []


def _jit():
    """The JIT kernels' modules ``(kernels, fk_kernels)`` (importing numba, the cache guarded)."""
    from ikpose.core import numba_cache

    numba_cache.install()  # before the first kernel call: a broken disk cache means compiling, not a traceback
    from ikpose.core import fk_kernels, kernels

    return kernels, fk_kernels


def _one_kernel():
    """One pose's FK: compiled ahead of time if built (:mod:`ikpose.core.aot_loader`), else the JIT's."""
    if not _ONE:
        _ONE.append(aot_loader.entry("fk_one") or _jit()[1].fk_one)
    return _ONE[0]


def _plain(a, n: int) -> bool:
    """Whether ``a`` is a C-contiguous float64 vector of length ``n`` (the kernels' own type)."""
    return type(a) is np.ndarray and a.dtype is _F64 and a.shape == (n,) and a.strides == _STRIDE


_STRIDE = (8,)


def _fk_one(skel: Skeleton, dofs: np.ndarray, root: np.ndarray) -> FKResult:
    """One pose in one kernel call: a fresh buffer, so the result aliases nothing."""
    ints, floats = skel.packed
    nb, m = ints.shape[0], dofs.shape[0] + 3
    out = np.empty((5 * nb + 2 * m, 3))
    (_ONE[0] if _ONE else _one_kernel())(ints, floats, dofs, root, out)
    a = 3 * nb
    return FKResult(out[:a].reshape(nb, 3, 3), out[a:a + nb], out[a + nb:a + 2 * nb], out[a + 2 * nb:a + 2 * nb + m],
                    out[a + 2 * nb + m:])


def _pose_arrays(skel: Skeleton, pose: Pose) -> tuple[np.ndarray, np.ndarray]:
    """``dofs (..., n_dofs)`` and ``root (..., 3)`` as float arrays; ValueError for shapes that
    do not fit the skeleton."""
    dofs = np.asarray(pose.dofs, dtype=float)
    root = np.asarray(pose.root_translation, dtype=float)
    if dofs.shape[-1:] != (skel.n_dofs,) or root.shape != dofs.shape[:-1] + (3,):
        raise ValueError(f"pose shapes {root.shape}, {dofs.shape} do not fit a skeleton with {skel.n_dofs} dofs")
    return dofs, root


def pose_state(skel: Skeleton, pose: Pose) -> np.ndarray:
    """The state ``q (..., n_dofs + 3)`` = [dofs, root translation] of a pose; ValueError
    for shapes that do not fit the skeleton."""
    return np.concatenate(_pose_arrays(skel, pose), axis=-1)


def forward_kinematics(skel: Skeleton, pose: Pose) -> FKResult:
    """World rotations, bone starts and ends for a pose (any leading batch shape).

    One pose is one kernel call (:func:`ikpose.core.fk_kernels.fk_one`); a batch of at least
    ``PARALLEL_FRAMES`` frames runs on numba's threads (``fk_frames``). Both give bit for bit
    the serial kernels' numbers. The result's arrays are new: nothing later overwrites them."""
    if type(skel) is not Skeleton or type(pose) is not Pose:  # (the exact types pass at once: a hot path)
        check_argument(skel, Skeleton, "forward_kinematics(skeleton, pose)", "skeleton", "a Skeleton")
        check_argument(pose, Pose, "forward_kinematics(skeleton, pose)", "pose", "a Pose (skeleton.rest_pose())")
    dofs = pose.dofs
    if _plain(dofs, skel.n_dofs) and _plain(pose.root_translation, 3):
        return _fk_one(skel, dofs, pose.root_translation)
    dofs, root = _pose_arrays(skel, pose)
    if dofs.ndim == 1:  # a list, another dtype, a strided view: as a plain copy
        return _fk_one(skel, np.ascontiguousarray(dofs), np.ascontiguousarray(root))
    ints, floats = skel.packed
    nb = skel.n_bones
    K, FK = _jit()
    batch = dofs.shape[:-1]
    D = np.ascontiguousarray(dofs.reshape(-1, skel.n_dofs))
    T = np.ascontiguousarray(root.reshape(-1, 3))
    n = D.shape[0]
    R = np.empty((n, nb, 3, 3))
    S = np.empty((n, nb, 3))
    E = np.empty((n, nb, 3))
    if n >= PARALLEL_FRAMES and _THREADS > 1 and _PARALLEL.acquire(blocking=False):
        try:  # numba's threads, one caller at a time (its workqueue layer takes no concurrent launches)
            FK.fk_frames(ints, floats, D, T, R, S, E)
        finally:
            _PARALLEL.release()
    else:
        for a in range(0, n, CHUNK):
            Q = np.concatenate([D[a:a + CHUNK], T[a:a + CHUNK]], axis=1)
            K.fk_many(ints, floats, Q, skel.n_dofs, R[a:a + CHUNK], S[a:a + CHUNK], E[a:a + CHUNK])
    return FKResult(R.reshape(batch + (nb, 3, 3)), S.reshape(batch + (nb, 3)), E.reshape(batch + (nb, 3)))


def dof_axes(skel: Skeleton, fk: FKResult) -> tuple[np.ndarray, np.ndarray]:
    """World axis and pivot of every dof of a single pose's FK: ``(n_dofs, 3)`` each.

    Rotation dof: its rotation axis and the bone's start. Translation dof: the direction it
    moves the bone. ``l`` dof: the bone's world direction. (Pivots matter for rotations only.)
    """
    if fk.axes is None or fk.pivots is None:
        raise ValueError("dof_axes needs the FK of a single pose")
    return fk.axes[: skel.n_dofs], fk.pivots[: skel.n_dofs]


def rotation_dof_mask(skel: Skeleton) -> np.ndarray:
    """``(n_dofs,)`` bool: which dofs are rotations."""
    return skel.layout.kind <= int(DofKind.RZ)


def position_jacobian(skel: Skeleton, fk: FKResult, bone: int, dofs: np.ndarray | None = None, *,
                      point: np.ndarray | None = None) -> np.ndarray:
    """Analytic Jacobian ``(3, k)`` of a point on ``bone`` (default: its end) of a single
    pose w.r.t. ``dofs`` (all when None).

    Column for a rotation dof: ``a_i x (e - r_i)``; for a translation or ``l`` dof: its
    axis. Dofs that do not move ``bone`` give zero columns. (The root translation is not a
    dof: its columns would be the identity.)
    """
    dofs = np.arange(skel.n_dofs) if dofs is None else np.asarray(dofs, dtype=np.int64)
    axes, pivots = dof_axes(skel, fk)
    e = fk.ends[bone] if point is None else np.asarray(point, dtype=float)
    a = axes[dofs]
    cols = np.cross(a, e - pivots[dofs])
    rot = rotation_dof_mask(skel)[dofs]
    cols = np.where(rot[:, None], cols, a)
    moves = np.isin(skel.layout.bone[dofs], skel.chain(bone))
    return (cols * moves[:, None]).T

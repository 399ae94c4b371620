"""Compiled forward kinematics (numba ``@njit(cache=True)``): the one implementation behind
:func:`ikpose.core.fk.forward_kinematics` and every IK solver's chain evaluation.

A skeleton is packed into two arrays (:meth:`ikpose.core.skeleton.Skeleton.packed`):

``ints (n_bones, 8)``: parent, the dof of rotation slots 0..2 (-1 unused), the dof of
``tx ty tz`` (-1), the ``l`` dof (-1);
``floats (n_bones, 22)``: length, direction (3), the three slot axes ``C e_k`` (9, slot-major),
the three translation axes ``C e_x, C e_y, C e_z`` (9).

Per bone ``b`` with parent ``p`` (root: ``A_p = I``, start = the root translation)::

    start_b = end_p + A_p sum_k t_k (C e_k)
    A_b     = A_p R(u_2, q_2) R(u_1, q_1) R(u_0, q_0)     (slot 0 applied first)
    end_b   = start_b + (length_b + l_b) A_b direction_b

Besides positions and rotations, the kernels give each evaluated dof's world axis and pivot:
a rotation slot's axis is the frame just above it times ``u_k`` (pivot: the bone's start), a
translation dof's axis ``A_p C e_k``, an ``l`` dof's ``A_b direction_b``. The root translation
is not a dof; its three "axes" are the world axes (entries ``n_dofs .. n_dofs + 2``).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ikpose.core.numba_start import skip_blas_probe
from ikpose.core.packed_columns import (  # noqa: F401 - the column layout of the packed arrays
    F_DIR,
    F_LENGTH,
    F_SLOT_AXES,
    F_TRANS_AXES,
    I_LEN,
    I_PARENT,
    I_SLOT,
    I_TRANS,
    N_FLOATS,
    N_INTS,
)

skip_blas_probe()


@njit(cache=True)
def rodrigues_entries(ux, uy, uz, angle):
    """The nine entries ``r00, r01, ..., r22`` of the rotation by ``angle`` about the unit axis
    ``u`` (Rodrigues), row by row."""
    c = np.cos(angle)
    s = np.sin(angle)
    t = 1.0 - c
    return (c + t * ux * ux, t * ux * uy - s * uz, t * ux * uz + s * uy,
            t * ux * uy + s * uz, c + t * uy * uy, t * uy * uz - s * ux,
            t * ux * uz - s * uy, t * uy * uz + s * ux, c + t * uz * uz)


@njit(cache=True)
def rotate_frame(F, ux, uy, uz, angle, out):
    """``out = F @ R(u, angle)`` (Rodrigues) for 3x3 ``F``; ``out`` may not alias ``F``."""
    r00, r01, r02, r10, r11, r12, r20, r21, r22 = rodrigues_entries(ux, uy, uz, angle)
    for i in range(3):
        a, b, d = F[i, 0], F[i, 1], F[i, 2]
        out[i, 0] = a * r00 + b * r10 + d * r20
        out[i, 1] = a * r01 + b * r11 + d * r21
        out[i, 2] = a * r02 + b * r12 + d * r22


@njit(cache=True)
def fk_bones(ints, floats, order, q, n_dofs, R, S, E, axes, pivots):
    """FK of the bones in ``order`` (a topological list, parents first) for one state
    ``q (n_dofs + 3,)`` = [dofs, root translation]: fills ``R (n_bones, 3, 3)``, starts
    ``S``, ends ``E (n_bones, 3)`` and, unless ``axes`` is empty, for every dof of those
    bones ``axes`` and ``pivots`` ``(n_dofs + 3, 3)``. Bones not in ``order`` are left as they
    are. (Flags are array shapes, not arguments: numba compiles a version per constant.)

    The frame ``F`` being built is nine scalars (registers, no scratch arrays); each slot's
    ``F R(u, q)`` is :func:`rotate_frame`'s arithmetic term for term, so the numbers are
    the same bit for bit."""
    want_axes = axes.shape[0] > 0
    for ii in range(order.shape[0]):
        b = order[ii]
        p = ints[b, I_PARENT]
        if p < 0:
            f00, f01, f02, f10, f11, f12, f20, f21, f22 = 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0
            s0, s1, s2 = q[n_dofs], q[n_dofs + 1], q[n_dofs + 2]
            if want_axes:
                for k in range(3):
                    d = n_dofs + k
                    axes[d, 0] = 1.0 if k == 0 else 0.0
                    axes[d, 1] = 1.0 if k == 1 else 0.0
                    axes[d, 2] = 1.0 if k == 2 else 0.0
                    pivots[d, 0] = s0
                    pivots[d, 1] = s1
                    pivots[d, 2] = s2
        else:
            f00, f01, f02 = R[p, 0, 0], R[p, 0, 1], R[p, 0, 2]
            f10, f11, f12 = R[p, 1, 0], R[p, 1, 1], R[p, 1, 2]
            f20, f21, f22 = R[p, 2, 0], R[p, 2, 1], R[p, 2, 2]
            s0, s1, s2 = E[p, 0], E[p, 1], E[p, 2]
            for k in range(3):
                d = ints[b, I_TRANS + k]
                if d >= 0:
                    o = F_TRANS_AXES + 3 * k
                    c0, c1, c2 = floats[b, o], floats[b, o + 1], floats[b, o + 2]
                    a0 = f00 * c0 + f01 * c1 + f02 * c2
                    a1 = f10 * c0 + f11 * c1 + f12 * c2
                    a2 = f20 * c0 + f21 * c1 + f22 * c2
                    if want_axes:
                        axes[d, 0] = a0
                        axes[d, 1] = a1
                        axes[d, 2] = a2
                        pivots[d, 0] = E[p, 0]
                        pivots[d, 1] = E[p, 1]
                        pivots[d, 2] = E[p, 2]
                    s0 += q[d] * a0
                    s1 += q[d] * a1
                    s2 += q[d] * a2
        for k in range(2, -1, -1):  # last slot outermost: slot 0 is applied first
            d = ints[b, I_SLOT + k]
            if d < 0:
                continue
            o = F_SLOT_AXES + 3 * k
            ux, uy, uz = floats[b, o], floats[b, o + 1], floats[b, o + 2]
            if want_axes:
                axes[d, 0] = f00 * ux + f01 * uy + f02 * uz
                axes[d, 1] = f10 * ux + f11 * uy + f12 * uz
                axes[d, 2] = f20 * ux + f21 * uy + f22 * uz
                pivots[d, 0] = s0
                pivots[d, 1] = s1
                pivots[d, 2] = s2
            r00, r01, r02, r10, r11, r12, r20, r21, r22 = rodrigues_entries(ux, uy, uz, q[d])
            g00 = f00 * r00 + f01 * r10 + f02 * r20
            g01 = f00 * r01 + f01 * r11 + f02 * r21
            g02 = f00 * r02 + f01 * r12 + f02 * r22
            g10 = f10 * r00 + f11 * r10 + f12 * r20
            g11 = f10 * r01 + f11 * r11 + f12 * r21
            g12 = f10 * r02 + f11 * r12 + f12 * r22
            g20 = f20 * r00 + f21 * r10 + f22 * r20
            g21 = f20 * r01 + f21 * r11 + f22 * r21
            g22 = f20 * r02 + f21 * r12 + f22 * r22
            f00, f01, f02, f10, f11, f12, f20, f21, f22 = g00, g01, g02, g10, g11, g12, g20, g21, g22
        length = floats[b, F_LENGTH]
        ld = ints[b, I_LEN]
        if ld >= 0:
            length += q[ld]
        R[b, 0, 0], R[b, 0, 1], R[b, 0, 2] = f00, f01, f02
        R[b, 1, 0], R[b, 1, 1], R[b, 1, 2] = f10, f11, f12
        R[b, 2, 0], R[b, 2, 1], R[b, 2, 2] = f20, f21, f22
        S[b, 0], S[b, 1], S[b, 2] = s0, s1, s2
        dx, dy, dz = floats[b, F_DIR], floats[b, F_DIR + 1], floats[b, F_DIR + 2]
        w0 = f00 * dx + f01 * dy + f02 * dz
        w1 = f10 * dx + f11 * dy + f12 * dz
        w2 = f20 * dx + f21 * dy + f22 * dz
        E[b, 0] = s0 + length * w0
        E[b, 1] = s1 + length * w1
        E[b, 2] = s2 + length * w2
        if ld >= 0 and want_axes:
            axes[ld, 0], axes[ld, 1], axes[ld, 2] = w0, w1, w2
            pivots[ld, 0], pivots[ld, 1], pivots[ld, 2] = s0, s1, s2


@njit(cache=True)
def fk_pose(ints, floats, q, n_dofs, R, SE, AP):
    """FK of every bone for one state: ``R (n_bones, 3, 3)``, ``SE (2, n_bones, 3)`` starts
    and ends, ``AP (2, n_dofs + 3, 3)`` dof axes and pivots."""
    order = np.arange(ints.shape[0])
    fk_bones(ints, floats, order, q, n_dofs, R, SE[0], SE[1], AP[0], AP[1])


@njit(cache=True, nogil=True)
def fk_many(ints, floats, Q, n_dofs, R, S, E):
    """FK of every bone for many states ``Q (B, n_dofs + 3)``: ``R (B, n_bones, 3, 3)``,
    ``S``, ``E (B, n_bones, 3)`` (a motion's frames, a batch). It releases the GIL, so
    threads run slices in parallel (:func:`ikpose.core.fk.forward_kinematics`)."""
    order = np.arange(ints.shape[0])
    none = np.empty((0, 3))
    for f in range(Q.shape[0]):
        fk_bones(ints, floats, order, Q[f], n_dofs, R[f], S[f], E[f], none, none)

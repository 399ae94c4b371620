"""Closed-form hinge updates shared by CCD and FABRIK: the angle about a world axis ``a``
through a pivot that best turns points toward targets and a frame toward a target frame.

For a point at ``r`` and its target at ``t`` (both from the pivot), turning by ``phi`` gives
``(R r).t = cos(phi) (r.t - (a.r)(a.t)) + sin(phi) a.(r x t) + const``; for a frame ``A``
and target ``T`` (``X = A T^T``), ``tr(R X) = sin(phi) tr([a]x X) - cos(phi) ... + const``
with ``tr([a]x^2 X) = a^T X a - tr X``. Summing the weighted ``sin``/``cos`` coefficients,
the best angle is ``atan2(num, den)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True)
def point_terms(a0, a1, a2, rx, ry, rz, tx, ty, tz):
    """``(num, den)`` of turning the point ``r`` toward ``t`` about ``a`` (weight 1)."""
    ar = a0 * rx + a1 * ry + a2 * rz
    at = a0 * tx + a1 * ty + a2 * tz
    den = rx * tx + ry * ty + rz * tz - ar * at
    num = a0 * (ry * tz - rz * ty) + a1 * (rz * tx - rx * tz) + a2 * (rx * ty - ry * tx)
    return num, den


@njit(cache=True)
def frame_terms(a0, a1, a2, X):
    """``(num, den)`` of turning a frame toward its target about ``a``: ``X = A T^T``."""
    s1 = a0 * (X[1, 2] - X[2, 1]) + a1 * (X[2, 0] - X[0, 2]) + a2 * (X[0, 1] - X[1, 0])
    axa = (a0 * (X[0, 0] * a0 + X[0, 1] * a1 + X[0, 2] * a2) + a1 * (X[1, 0] * a0 + X[1, 1] * a1 + X[1, 2] * a2)
           + a2 * (X[2, 0] * a0 + X[2, 1] * a1 + X[2, 2] * a2))
    s2 = axa - (X[0, 0] + X[1, 1] + X[2, 2])
    return s1, -s2


@njit(cache=True)
def axis_rotation(a0, a1, a2, phi, G):
    """``G`` = the rotation by ``phi`` about the unit axis ``a`` (Rodrigues)."""
    c = np.cos(phi)
    sn = np.sin(phi)
    c1 = 1.0 - c
    G[0, 0] = c + c1 * a0 * a0
    G[0, 1] = c1 * a0 * a1 - sn * a2
    G[0, 2] = c1 * a0 * a2 + sn * a1
    G[1, 0] = c1 * a0 * a1 + sn * a2
    G[1, 1] = c + c1 * a1 * a1
    G[1, 2] = c1 * a1 * a2 - sn * a0
    G[2, 0] = c1 * a0 * a2 - sn * a1
    G[2, 1] = c1 * a1 * a2 + sn * a0
    G[2, 2] = c + c1 * a2 * a2


@njit(cache=True)
def rotate_about(G, p0, p1, p2, v):
    """``v = p + G (v - p)`` in place (a point turned about a pivot)."""
    x, y, z = v[0] - p0, v[1] - p1, v[2] - p2
    v[0] = p0 + G[0, 0] * x + G[0, 1] * y + G[0, 2] * z
    v[1] = p1 + G[1, 0] * x + G[1, 1] * y + G[1, 2] * z
    v[2] = p2 + G[2, 0] * x + G[2, 1] * y + G[2, 2] * z


@njit(cache=True)
def rotate_frame_left(G, F):
    """``F = G F`` in place (a frame turned by a world rotation)."""
    for m in range(3):
        v0, v1, v2 = F[0, m], F[1, m], F[2, m]
        F[0, m] = G[0, 0] * v0 + G[0, 1] * v1 + G[0, 2] * v2
        F[1, m] = G[1, 0] * v0 + G[1, 1] * v1 + G[1, 2] * v2
        F[2, m] = G[2, 0] * v0 + G[2, 1] * v1 + G[2, 2] * v2


@njit(cache=True)
def frame_target_product(F, t_f, t, X):
    """``X = F T^T`` for the target rotation ``T`` stored row-major in ``t_f[t, 0:9]``."""
    for i in range(3):
        for m in range(3):
            X[i, m] = F[i, 0] * t_f[t, 3 * m] + F[i, 1] * t_f[t, 3 * m + 1] + F[i, 2] * t_f[t, 3 * m + 2]

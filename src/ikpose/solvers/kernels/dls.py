"""Damped least squares (Levenberg-Marquardt): the linear solve of the DLS method, also the
damped solve the secondary steps and the pins' priority use."""

from __future__ import annotations

import numpy as np
from numba import njit

from ikpose.solvers.kernels.linalg import solve_spd


@njit(cache=True)
def dls_step(Js, rs, m, n, frozen, lam, dx):
    """``dx = -J^T (J J^T + lam^2 I)^-1 r`` over the free columns (the smaller system)."""
    if m <= n:
        A = np.empty((m, m))
        for i in range(m):
            for k in range(i, m):
                s = 0.0
                for j in range(n):
                    if not frozen[j]:
                        s += Js[i, j] * Js[k, j]
                A[i, k] = s
                A[k, i] = s
            A[i, i] += lam * lam
        b = np.empty(m)
        for i in range(m):
            b[i] = -rs[i]
        y = np.zeros(m)
        if not solve_spd(A, b, m, y):
            y[:] = 0.0
        for j in range(n):
            s = 0.0
            if not frozen[j]:
                for i in range(m):
                    s += Js[i, j] * y[i]
            dx[j] = s
    else:
        A = np.empty((n, n))
        b = np.empty(n)
        for j in range(n):
            for k in range(j, n):
                s = 0.0
                if not frozen[j] and not frozen[k]:
                    for i in range(m):
                        s += Js[i, j] * Js[i, k]
                A[j, k] = s
                A[k, j] = s
            A[j, j] += lam * lam if not frozen[j] else 1.0
            s = 0.0
            if not frozen[j]:
                for i in range(m):
                    s -= Js[i, j] * rs[i]
            b[j] = s
        if not solve_spd(A, b, n, dx):
            dx[:] = 0.0

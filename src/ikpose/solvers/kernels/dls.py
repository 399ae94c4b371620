"""Damped least squares (Levenberg-Marquardt): the linear solve of the DLS method, also the
damped solve the secondary steps and the pins' priority use."""

from __future__ import annotations

import numpy as np
from numba import njit

from ikpose.solvers.kernels.linalg import col_gram, row_gram, solve_spd


@njit(cache=True)
def dls_step(Js, rs, m, n, frozen, lam, dx):
    """``dx = -J^T (J J^T + lam^2 I)^-1 r`` over the free columns (the smaller system)."""
    if m <= n:
        _row_solve(row_gram(Js, m, n, frozen), Js, rs, m, n, frozen, lam, dx)
    else:
        A = col_gram(Js, m, n, frozen)
        b = np.empty(n)
        for j in range(n):
            A[j, j] += lam * lam if not frozen[j] else 1.0
            s = 0.0
            if not frozen[j]:
                for i in range(m):
                    s -= Js[i, j] * rs[i]
            b[j] = s
        if not solve_spd(A, b, n, dx):
            dx[:] = 0.0


@njit(cache=True)
def dls_from_gram(G, Js, rs, m, n, frozen, lam, dx):
    """:func:`dls_step` for ``m <= n`` from ``G (m, m)``, ``J J^T`` over the free columns
    already formed (left as it is): the limits' rounds fix columns and take them out of ``G``
    (:func:`~.linalg.gram_downdate`) instead of forming it again."""
    _row_solve(G.copy(), Js, rs, m, n, frozen, lam, dx)


@njit(cache=True)
def _row_solve(A, Js, rs, m, n, frozen, lam, dx):
    """``dx = -J^T (A + lam^2 I)^-1 r`` over the free columns, ``A`` the Gram matrix (overwritten)."""
    for i in range(m):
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

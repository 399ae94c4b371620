"""Selectively damped least squares (Buss & Kim 2005): the SDLS method's linear solve."""

from __future__ import annotations

import numpy as np
from numba import njit

from ikpose.solvers.kernels.linalg import thin_svd

GAMMA_MAX = np.pi / 4.0  # SDLS: largest change of any joint in one step


@njit(cache=True)
def _clamp_max_abs(v, n, d):
    mx = 0.0
    for j in range(n):
        if abs(v[j]) > mx:
            mx = abs(v[j])
    if mx > d:
        f = d / mx
        for j in range(n):
            v[j] *= f


@njit(cache=True)
def sdls_step(blk, nblk, Js, rs, m, n, frozen, dx):
    """Selectively damped least squares (Buss & Kim 2005): each singular direction's step is
    clamped by ``gamma_i = gamma_max min(1, N_i / M_i)``, where ``N_i`` sums the norms of
    ``u_i``'s blocks (one block per goal term; one per posture row) and ``M_i`` estimates the
    end-effector motion that direction's joint change causes; then the whole step by
    ``gamma_max``. Blocks: rows ``blk[k]:blk[k + 1]``, ``k < nblk``."""
    kmax = min(m, n)
    sig = np.empty(kmax)
    U = np.empty((m, kmax))
    V = np.empty((n, kmax))
    k = thin_svd(Js, m, n, frozen, sig, U, V)
    # rho_j: sum over blocks of the norm of the block's column j
    rho = np.zeros(n)
    for j in range(n):
        if frozen[j]:
            continue
        s = 0.0
        for t in range(nblk):
            b2 = 0.0
            for i in range(blk[t], blk[t + 1]):
                b2 += Js[i, j] * Js[i, j]
            s += np.sqrt(b2)
        rho[j] = s
    phi = np.empty(n)
    for j in range(n):
        dx[j] = 0.0
    for c in range(k):
        if sig[c] <= 1e-12 * sig[0]:
            continue
        alpha = 0.0
        for i in range(m):
            alpha -= U[i, c] * rs[i]
        N = 0.0
        for t in range(nblk):
            b2 = 0.0
            for i in range(blk[t], blk[t + 1]):
                b2 += U[i, c] * U[i, c]
            N += np.sqrt(b2)
        M = 0.0
        for j in range(n):
            M += abs(V[j, c]) * rho[j]
        M /= sig[c]
        gamma = GAMMA_MAX * (min(1.0, N / M) if M > 0 else 1.0)
        for j in range(n):
            phi[j] = alpha / sig[c] * V[j, c]
        _clamp_max_abs(phi, n, gamma)
        for j in range(n):
            dx[j] += phi[j]
    _clamp_max_abs(dx, n, GAMMA_MAX)

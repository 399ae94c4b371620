"""The truncated-SVD pseudoinverse's linear solve."""

from __future__ import annotations

import numpy as np
from numba import njit

from ikpose.solvers.kernels.linalg import thin_svd


@njit(cache=True)
def pinv_step(Js, rs, m, n, frozen, sig2_max, rcond, dx):
    """Truncated-SVD pseudoinverse step ``-J+ r``: singular values below
    ``rcond * sqrt(sig2_max)`` (the full Jacobian's ``|J|_F``) are dropped."""
    kmax = min(m, n)
    sig = np.empty(kmax)
    U = np.empty((m, kmax))
    V = np.empty((n, kmax))
    k = thin_svd(Js, m, n, frozen, sig, U, V)
    cut = rcond * np.sqrt(sig2_max)
    for j in range(n):
        dx[j] = 0.0
    for c in range(k):
        if sig[c] <= cut:
            continue
        a = 0.0
        for i in range(m):
            a -= U[i, c] * rs[i]
        a /= sig[c]
        for j in range(n):
            dx[j] += a * V[j, c]

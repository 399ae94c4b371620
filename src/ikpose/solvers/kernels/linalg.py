"""Small dense linear algebra for the solver kernels, written out (numba needs scipy for
``np.linalg``; these systems are at most a few dozen unknowns).

- :func:`solve_spd`: Cholesky solve of a symmetric positive definite system (DLS);
- :func:`eigh_jacobi`: eigen-decomposition of a symmetric matrix by cyclic Jacobi rotations
  (the truncated-SVD pseudoinverse and SDLS take the SVD of ``J`` from its smaller Gram matrix);
- :func:`thin_svd`: that SVD of a matrix's free columns.
"""

from __future__ import annotations

import numpy as np
from numba import njit


@njit(cache=True, _nrt=False)
def solve_spd(A, b, n, x):
    """``x[:n] = A[:n, :n]^-1 b[:n]`` for SPD ``A``, overwriting ``A`` with its Cholesky
    factor. Returns False (x untouched) if ``A`` is not numerically positive definite."""
    for j in range(n):
        s = A[j, j]
        for k in range(j):
            s -= A[j, k] * A[j, k]
        if not s > 1e-300:
            return False
        d = np.sqrt(s)
        A[j, j] = d
        for i in range(j + 1, n):
            s = A[i, j]
            for k in range(j):
                s -= A[i, k] * A[j, k]
            A[i, j] = s / d
    for i in range(n):  # L y = b
        s = b[i]
        for k in range(i):
            s -= A[i, k] * x[k]
        x[i] = s / A[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = y
        s = x[i]
        for k in range(i + 1, n):
            s -= A[k, i] * x[k]
        x[i] = s / A[i, i]
    return True


@njit(cache=True)
def eigh_jacobi(A, n, w, V):
    """Eigenvalues ``w[:n]`` and eigenvectors (columns of ``V[:n, :n]``) of the symmetric
    ``A[:n, :n]`` (overwritten). Cyclic Jacobi sweeps until the off-diagonal part is below
    1e-15 of the norm (at most 30 sweeps)."""
    for i in range(n):
        for j in range(n):
            V[i, j] = 1.0 if i == j else 0.0
    norm = 0.0
    for i in range(n):
        for j in range(n):
            norm += A[i, j] * A[i, j]
    if norm == 0.0:
        for i in range(n):
            w[i] = 0.0
        return
    for _ in range(30):
        off = 0.0
        for i in range(n):
            for j in range(i + 1, n):
                off += A[i, j] * A[i, j]
        if off <= 1e-30 * norm:
            break
        for p in range(n - 1):
            for q in range(p + 1, n):
                apq = A[p, q]
                if apq == 0.0:
                    continue
                theta = (A[q, q] - A[p, p]) / (2.0 * apq)
                t = (1.0 if theta >= 0 else -1.0) / (abs(theta) + np.sqrt(theta * theta + 1.0))
                c = 1.0 / np.sqrt(t * t + 1.0)
                s = t * c
                for k in range(n):
                    akp = A[k, p]
                    akq = A[k, q]
                    A[k, p] = c * akp - s * akq
                    A[k, q] = s * akp + c * akq
                for k in range(n):
                    apk = A[p, k]
                    aqk = A[q, k]
                    A[p, k] = c * apk - s * aqk
                    A[q, k] = s * apk + c * aqk
                for k in range(n):
                    vkp = V[k, p]
                    vkq = V[k, q]
                    V[k, p] = c * vkp - s * vkq
                    V[k, q] = s * vkp + c * vkq
    for i in range(n):
        w[i] = A[i, i]


@njit(cache=True)
def weighted_gram(Js, m, n, w):
    """``J W J^T (m, m)`` of ``Js[:m, :n]``, ``W = diag(w (n,))``, the columns of zero weight
    left out. Each entry is summed over the columns in order, four entries at a time: four
    independent sums run about twice as fast as one (a sum waits on its last addition), and
    give the same bits."""
    G = np.empty((m, m))
    gram_into(Js, m, n, w, G)
    return G


@njit(cache=True, _nrt=False)
def gram_into(Js, m, n, w, G):
    """:func:`weighted_gram` into ``G (>= m, >= m)`` (no allocation)."""
    for i in range(m):
        k = i
        while k + 3 < m:
            s0 = 0.0
            s1 = 0.0
            s2 = 0.0
            s3 = 0.0
            for j in range(n):
                if w[j] != 0.0:
                    a = Js[i, j] * w[j]
                    s0 += a * Js[k, j]
                    s1 += a * Js[k + 1, j]
                    s2 += a * Js[k + 2, j]
                    s3 += a * Js[k + 3, j]
            G[i, k] = G[k, i] = s0
            G[i, k + 1] = G[k + 1, i] = s1
            G[i, k + 2] = G[k + 2, i] = s2
            G[i, k + 3] = G[k + 3, i] = s3
            k += 4
        while k < m:
            s = 0.0
            for j in range(n):
                if w[j] != 0.0:
                    s += Js[i, j] * w[j] * Js[k, j]
            G[i, k] = G[k, i] = s
            k += 1


@njit(cache=True)
def row_gram(Js, m, n, frozen):
    """``J J^T (m, m)`` over the free columns of ``Js[:m, :n]``."""
    w = np.empty(n)
    for j in range(n):
        w[j] = 0.0 if frozen[j] else 1.0
    return weighted_gram(Js, m, n, w)


@njit(cache=True, _nrt=False)
def gram_downdate(G, Js, m, j):
    """Take column ``j`` of ``Js[:m]`` out of the Gram matrix ``G = J J^T (m, m)`` in place."""
    for i in range(m):
        a = Js[i, j]
        for k in range(m):
            G[i, k] -= a * Js[k, j]


@njit(cache=True)
def col_gram(Js, m, n, frozen):
    """``J^T J (n, n)`` of ``Js[:m, :n]``, frozen columns' rows and columns zero."""
    G = np.empty((n, n))
    for j in range(n):
        for k in range(j, n):
            s = 0.0
            if not frozen[j] and not frozen[k]:
                for i in range(m):
                    s += Js[i, j] * Js[i, k]
            G[j, k] = s
            G[k, j] = s
    return G


@njit(cache=True)
def thin_svd(Js, m, n, frozen, sig, U, V):
    """Thin SVD of the free columns of ``Js[:m]`` from the smaller Gram matrix: returns k,
    with ``sig[:k]``, ``U[:m, :k]``, ``V[:n, :k]`` (singular values below 1e-150 dropped)."""
    if m <= n:
        G = row_gram(Js, m, n, frozen)
        w = np.empty(m)
        W = np.empty((m, m))
        eigh_jacobi(G, m, w, W)
        kk = 0
        for c in range(m):
            if w[c] > 1e-300:
                sv = np.sqrt(w[c])
                sig[kk] = sv
                for i in range(m):
                    U[i, kk] = W[i, c]
                for j in range(n):
                    s = 0.0
                    if not frozen[j]:
                        for i in range(m):
                            s += Js[i, j] * W[i, c]
                    V[j, kk] = s / sv
                kk += 1
        return kk
    G = col_gram(Js, m, n, frozen)
    w = np.empty(n)
    W = np.empty((n, n))
    eigh_jacobi(G, n, w, W)
    kk = 0
    for c in range(n):
        if w[c] > 1e-300:
            sv = np.sqrt(w[c])
            sig[kk] = sv
            for j in range(n):
                V[j, kk] = W[j, c]
            for i in range(m):
                s = 0.0
                for j in range(n):
                    s += Js[i, j] * W[j, c]
                U[i, kk] = s / sv
            kk += 1
    return kk

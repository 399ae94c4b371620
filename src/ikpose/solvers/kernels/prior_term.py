"""The learned prior's rows (:class:`ikpose.solvers.goals.prior.Prior`): a Gaussian mixture's
max-mixture negative log-likelihood as least-squares rows (SMPLify's form).

At the current state the component ``k`` with the lowest NLL ``c_k + |A_k (x - mu_k)|^2 / 2`` is
picked (``x (d,)`` the prior's dof values, ``A_k`` lower triangular); the rows are
``w s A_k (x - mu_k)`` (``d`` rows, ``w = sqrt(weight)``, ``s`` a length per unit of
log-likelihood) and one constant row ``w s sqrt(2 (c_k - c_min))`` so that the rows' squares
are ``2 w^2 s^2 (NLL - c_min)``; the Jacobian is ``w s A_k`` on the columns of the dofs that are
unknowns (the constant row's is zero). It is Posture with a full matrix.

``pr_i``: ``[K, d, t (the term's index), dof (d), column (d; -1: not an unknown)]``;
``pr_f``: ``[s, c_min, c (K), mu (K*d), A (K*d*d)]`` (the problem's tables of those names, see
``layout.TABLES``). Empty tables: no prior in the problem.
"""

from __future__ import annotations

import numpy as np
from numba import njit

PI_HEAD = 3


@njit(cache=True)
def prior_rows(P, q, r, J, errs):
    """Fill the prior term's rows of ``r (m,)`` (and of ``J (m, n)`` unless it is empty) and its
    error ``errs[t]`` (the whitened distance ``sqrt(2 (NLL - c_min))``) at state ``q`` of the
    problem ``P`` (:class:`~.bundle.Problem`: its tables ``pr_i``, ``pr_f``)."""
    pr_i, pr_f, t_row, t_w, uscale = P.pr_i, P.pr_f, P.t_row, P.t_w, P.uscale
    if pr_i.shape[0] == 0:
        return
    K, d, t = pr_i[0], pr_i[1], pr_i[2]
    dof = pr_i[PI_HEAD:PI_HEAD + d]
    col = pr_i[PI_HEAD + d:PI_HEAD + 2 * d]
    s = pr_f[0]
    cmin = pr_f[1]
    c = pr_f[2:2 + K]
    mu = pr_f[2 + K:2 + K + K * d].reshape((K, d))
    A = pr_f[2 + K + K * d:2 + K + K * d + K * d * d].reshape((K, d, d))
    x = np.empty(d)
    for i in range(d):
        x[i] = q[dof[i]]
    e = np.empty(d)
    z = np.empty(d)
    best = np.empty(d)
    kbest = 0
    fbest = np.inf
    for k in range(K):
        for i in range(d):
            e[i] = x[i] - mu[k, i]
        f = 0.0
        for i in range(d):
            v = 0.0
            for j in range(i + 1):  # lower triangular
                v += A[k, i, j] * e[j]
            z[i] = v
            f += v * v
        f = c[k] + 0.5 * f
        if f < fbest:
            fbest = f
            kbest = k
            for i in range(d):
                best[i] = z[i]
    w = t_w[t]
    row = t_row[t]
    for i in range(d):
        r[row + i] = w * s * best[i]
    gap = c[kbest] - cmin
    r[row + d] = w * s * np.sqrt(2.0 * gap if gap > 0.0 else 0.0)
    errs[t] = np.sqrt(max(0.0, 2.0 * (fbest - cmin)))
    if J.shape[0] == 0:
        return
    n = J.shape[1]
    for i in range(d + 1):
        for j in range(n):
            J[row + i, j] = 0.0
    for i in range(d):
        for jf in range(i + 1):
            cj = col[jf]
            if cj >= 0:
                J[row + i, cj] = w * s * A[kbest, i, jf] * uscale[cj]

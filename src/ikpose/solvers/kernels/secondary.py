"""The secondary steps of the Jacobian methods (Liegeois' gradient projection): the soft
terms' rows (poles) solved in the null space of the hard rows, then the posture's step
toward its reference, weighted by the stiffness, in the null space of both, so neither keeps
a goal from being reached."""

from __future__ import annotations

import numpy as np
from numba import njit

from ikpose.solvers.kernels.dls import dls_step
from ikpose.solvers.kernels.layout import C_HEIGHT, C_LIMITS
from ikpose.solvers.kernels.linalg import row_gram, solve_spd, weighted_gram

#: the least damping (x the skeleton height) of the secondary steps' solves: the rows of a
#: pole, or of a limb near straight, are rank-deficient, and the undamped pseudoinverse has none
SECONDARY_DAMPING = 1e-3


@njit(cache=True)
def has_posture(P):
    p_w = P.p_w
    for j in range(p_w.shape[0]):
        if p_w[j] > 0.0:
            return True
    return False


@njit(cache=True)
def secondary_step(P, p_ref, cfg, Jh, mh, Jo, ro, mo, n, x, dx1, lam, dx2):
    """What the soft terms and the posture add to the primary step ``dx1`` without
    disturbing the hard goals to first order (:func:`_secondary_once`); unknowns it would
    carry past a bound are left out and it is solved again, once."""
    lo, hi = P.lo, P.hi
    free = np.ones(n, dtype=np.bool_)
    _secondary_once(P, p_ref, cfg, Jh, mh, Jo, ro, mo, n, x, dx1, lam, dx2, free)
    if cfg[C_LIMITS] <= 0:
        return
    again = False
    for j in range(n):
        v = x[j] + dx1[j] + dx2[j]
        if v < lo[j] or v > hi[j]:
            free[j] = False
            again = True
    if again:
        _secondary_once(P, p_ref, cfg, Jh, mh, Jo, ro, mo, n, x, dx1, lam, dx2, free)


@njit(cache=True)
def _secondary_once(P, p_ref, cfg, Jh, mh, Jo, ro, mo, n, x, dx1, lam, dx2, free):
    """The soft rows solved (damped) in the null space of the hard rows ``Jh[:mh]``, then
    the posture's step in the null space of both, over the ``free`` unknowns."""
    lam2 = max(lam, SECONDARY_DAMPING * cfg[C_HEIGHT]) ** 2
    for j in range(n):
        dx2[j] = 0.0
    Jc = np.empty((mh + mo, n))  # the rows the posture must not disturb
    for i in range(mh):
        for j in range(n):
            Jc[i, j] = Jh[i, j] if free[j] else 0.0
    if mo > 0:
        JoN = np.empty((mo, n))
        rr = np.empty(mo)
        K = row_gram(Jc, mh, n, ~free)
        for i in range(mh):
            K[i, i] += lam2
        b = np.empty(mh)
        y = np.zeros(mh)
        for i in range(mo):
            for k in range(mh):
                s = 0.0
                for j in range(n):
                    s += Jc[k, j] * Jo[i, j]
                b[k] = s
            if mh > 0 and not solve_spd(K, b, mh, y):
                y[:] = 0.0
            s = ro[i]
            for j in range(n):
                v = Jo[i, j] if free[j] else 0.0
                for k in range(mh):
                    v -= y[k] * Jc[k, j]
                JoN[i, j] = v
                s += Jo[i, j] * dx1[j]
            rr[i] = s
        frozen = np.zeros(n, dtype=np.bool_)
        for j in range(n):
            frozen[j] = not free[j]
        dls_step(JoN, rr, mo, n, frozen, max(lam, SECONDARY_DAMPING * cfg[C_HEIGHT]), dx2)
        for i in range(mo):
            for j in range(n):
                Jc[mh + i, j] = Jo[i, j] if free[j] else 0.0
    if has_posture(P):
        step = np.zeros(n)
        both = np.empty(n)
        for j in range(n):
            both[j] = dx1[j] + dx2[j]
        if _posture_step(P, p_ref, cfg, Jc, mh + mo, n, x, both, lam, step, free):
            for j in range(n):
                dx2[j] += step[j]


@njit(cache=True)
def _posture_step(P, p_ref, cfg, Js, m, n, x, dx1, lam, dx2, free):
    """The posture's step in the null space of the rows ``Js[:m]`` after the step ``dx1``:
    ``d = -e + W^-1 J^T (J W^-1 J^T + l^2)^-1 J e`` with ``e = x + dx1 - ref`` (zero where
    the posture has no weight), ``W`` the stiffness (normalised; weightless unknowns nearly
    free) and the unknowns not ``free`` left out. Returns False when there is no posture."""
    p_w = P.p_w
    wmax = 0.0
    for j in range(n):
        if p_w[j] > wmax:
            wmax = p_w[j]
    if wmax <= 0.0:
        return False
    winv = np.zeros(n)
    e = np.zeros(n)
    for j in range(n):
        if not free[j]:
            continue  # it would go past a bound: the posture does not move it
        winv[j] = wmax / (p_w[j] + 1e-3 * wmax)
        if p_w[j] > 0.0:
            e[j] = x[j] + dx1[j] - p_ref[j]
    A = weighted_gram(Js, m, n, winv)
    b = np.empty(m)
    for i in range(m):
        A[i, i] += max(lam, SECONDARY_DAMPING * cfg[C_HEIGHT]) ** 2
        s = 0.0
        for j in range(n):
            s += Js[i, j] * e[j]
        b[i] = s
    mu = np.zeros(m)
    if m > 0 and not solve_spd(A, b, m, mu):
        return False
    for j in range(n):
        s = 0.0
        for i in range(m):
            s += Js[i, j] * mu[i]
        dx2[j] = -e[j] + winv[j] * s
    return True

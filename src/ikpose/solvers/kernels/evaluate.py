"""Evaluating a state: FK of the problem's bones, the terms' residuals (and Jacobian), the
objective, the error measure; and the numeric (finite-difference) Jacobian.

The problem bundle ``P`` is a tuple of arrays (built by :mod:`ikpose.solvers.model`)::

    P = (sk_i, sk_f, order, anc, n_dofs, unk, unk_bone, unk_kind, uscale, lo, hi,
         t_i, t_w, t_row, t_hard, t_tol, t_pin, p_w, p_ref, reach, inner, top, pairs, pair_len, pr_i, pr_f)

and the term floats ``t_f (T, 16)`` travel separately (the batched solver gives every item
its own targets). ``Buf`` holds one FK: ``(R, S, E, AX, PV)``.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ikpose.core.kernels import fk_bones
from ikpose.solvers.kernels.layout import C_TOL, POSITION, TF_TARGET
from ikpose.solvers.kernels.prior_term import prior_rows
from ikpose.solvers.kernels.terms import eval_terms


@njit(cache=True)
def new_buf(P):
    sk_i = P[0]
    nb = sk_i.shape[0]
    nq = P[4] + 3
    return (np.zeros((nb, 3, 3)), np.zeros((nb, 3)), np.zeros((nb, 3)), np.zeros((nq, 3)), np.zeros((nq, 3)))


@njit(cache=True)
def copy_buf(src, dst):
    dst[0][...] = src[0]
    dst[1][...] = src[1]
    dst[2][...] = src[2]
    dst[3][...] = src[3]
    dst[4][...] = src[4]


@njit(cache=True)
def n_rows(P):
    return P[13][-1]


@njit(cache=True)
def evaluate(P, t_f, q, buf, r, J, errs, huber):
    """FK of ``q`` into ``buf``, residuals into ``r`` (and ``J`` unless it is empty), term errors into
    ``errs``; returns the objective: per term the Huber loss of its (weighted) error with
    threshold ``huber`` (times the term's ``sqrt(weight)``; ``inf``: plain squares), plus the
    posture's squares. Quadratic up to the threshold and linear beyond, it is the merit
    function the clamped residuals (Buss & Kim's ``max_delta``) are the gradient of, so a
    step computed from them is always judged by the loss it descends."""
    sk_i, sk_f, order, anc, n_dofs, unk, unk_bone, unk_kind, uscale = P[0], P[1], P[2], P[3], P[4], P[5], P[6], P[7], P[8]
    t_i, t_w, t_row, p_w, p_ref = P[11], P[12], P[13], P[17], P[18]
    R, S, E, AX, PV = buf
    fk_bones(sk_i, sk_f, order, q, n_dofs, R, S, E, AX, PV)
    eval_terms(t_i, t_f, t_w, t_row, unk.shape[0], unk, unk_bone, unk_kind, uscale, anc, R, S, E, AX, PV,
               r, J, errs)
    prior_rows(P[24], P[25], q, t_row, t_w, uscale, r, J, errs)
    f = 0.0
    for t in range(t_i.shape[0]):
        x2 = 0.0
        for i in range(t_row[t], t_row[t + 1]):
            x2 += r[i] * r[i]
        d = huber * t_w[t]
        if x2 <= d * d:
            f += x2
        else:
            f += 2.0 * d * np.sqrt(x2) - d * d
    for j in range(unk.shape[0]):
        if p_w[j] > 0.0:
            d = q[unk[j]] / uscale[j] - p_ref[j]
            f += p_w[j] * d * d
    return f


@njit(cache=True)
def jacobian_at(P, t_f, q, buf, r, J, errs):
    """The analytic Jacobian at the FK already in ``buf`` (no new FK)."""
    anc, unk, unk_bone, unk_kind, uscale = P[3], P[5], P[6], P[7], P[8]
    t_i, t_w, t_row = P[11], P[12], P[13]
    R, S, E, AX, PV = buf
    eval_terms(t_i, t_f, t_w, t_row, unk.shape[0], unk, unk_bone, unk_kind, uscale, anc, R, S, E, AX, PV,
               r, J, errs)
    prior_rows(P[24], P[25], q, t_row, t_w, uscale, r, J, errs)


@njit(cache=True)
def numeric_jacobian(P, t_f, q, r, J, delta, scratch):
    """Forward differences: each unknown perturbed by ``delta`` (scaled units), FK and the
    residuals evaluated again (``J (m, n)``, columns per scaled unknown)."""
    unk, uscale = P[5], P[8]
    m = r.shape[0]
    rp = np.empty(m)
    errs = np.empty(P[11].shape[0])
    qp = q.copy()
    dummy = np.empty((0, 0))
    for j in range(unk.shape[0]):
        qi = unk[j]
        qp[qi] = q[qi] + delta * uscale[j]
        evaluate(P, t_f, qp, scratch, rp, dummy, errs, np.inf)
        for i in range(m):
            J[i, j] = (rp[i] - r[i]) / delta
        qp[qi] = q[qi]


@njit(cache=True)
def error_measure(P, cfg, errs):
    """The solve's error: the largest hard term's error in units of the position tolerance
    (``distance`` for positions, ``angle * tol / angle_tol`` for angles): converged <=> <= tol."""
    t_hard, t_tol = P[14], P[15]
    tol = cfg[C_TOL]
    e = 0.0
    for t in range(errs.shape[0]):
        if t_hard[t]:
            v = errs[t] * (tol / t_tol[t])
            if v > e:
                e = v
    return e


@njit(cache=True)
def out_of_reach(P, t_f, cfg, buf, errs, root_free):
    """A hard position goal whose target no pose can meet: farther from its chain's root
    joint than the chain reaches, nearer than the folded chain allows, or farther from a
    pinned goal's target than the bones between them reach (and not met now)."""
    t_i, reach, inner, top, pairs, pair_len = P[11], P[19], P[20], P[21], P[22], P[23]
    S = buf[1]
    tol = cfg[C_TOL]
    for t in range(t_i.shape[0]):
        if t_i[t, 0] != POSITION or errs[t] <= tol:
            continue
        if not root_free and top[t] >= 0:
            b = top[t]
            d = 0.0
            for i in range(3):
                v = t_f[t, TF_TARGET + i] - S[b, i]
                d += v * v
            d = np.sqrt(d)
            if d > reach[t] + tol or d < inner[t] - tol:
                return True
        for k in range(pairs.shape[0]):
            if pairs[k, 0] == t:
                m = pairs[k, 1]
                d = 0.0
                for i in range(3):
                    v = t_f[t, i] - t_f[m, i]
                    d += v * v
                if np.sqrt(d) > pair_len[k] + tol:
                    return True
    return False

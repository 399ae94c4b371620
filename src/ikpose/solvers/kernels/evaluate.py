"""Evaluating a state: FK of the problem's bones, the terms' residuals (and Jacobian), the
objective, the error measure; and the numeric (finite-difference) Jacobian.

The problem ``P`` is a :class:`~.bundle.Problem` (its tables by name, see
:data:`~.layout.TABLES`); what one solve aims at travels separately as
:class:`~.bundle.Targets` ``tg`` (term floats and the posture's reference: the batched solver
gives every item its own); a buffer ``buf`` holds one :class:`~.bundle.FK`.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ikpose.core.kernels import fk_bones
from ikpose.solvers.kernels.bundle import FK
from ikpose.solvers.kernels.layout import C_TOL, POSITION, TF_TARGET
from ikpose.solvers.kernels.prior_term import prior_rows
from ikpose.solvers.kernels.terms import eval_terms


@njit(cache=True)
def new_buf(P):
    """An :class:`FK` buffer for the problem's bones and dofs."""
    nb = P.sk_i.shape[0]
    nq = P.n_dofs + 3
    return FK(np.zeros((nb, 3, 3)), np.zeros((nb, 3)), np.zeros((nb, 3)), np.zeros((nq, 3)), np.zeros((nq, 3)))


@njit(cache=True)
def n_rows(P):
    return P.t_row[-1]


@njit(cache=True)
def evaluate(P, tg, q, buf, r, J, errs, huber):
    """FK of ``q`` into ``buf``, residuals into ``r`` (and ``J`` unless it is empty), term errors into
    ``errs``; returns the objective: per term the Huber loss of its (weighted) error with
    threshold ``huber`` (times the term's ``sqrt(weight)``; ``inf``: plain squares), plus the
    posture's squares. Quadratic up to the threshold and linear beyond, it is the merit
    function the clamped residuals (Buss & Kim's ``max_delta``) are the gradient of, so a
    step computed from them is always judged by the loss it descends."""
    unk, uscale, t_w, t_row, p_w, p_ref = P.unk, P.uscale, P.t_w, P.t_row, P.p_w, tg.p_ref
    fk_bones(P.sk_i, P.sk_f, P.order, q, P.n_dofs, buf.R, buf.S, buf.E, buf.AX, buf.PV)
    eval_terms(P, tg.t_f, buf, r, J, errs)
    prior_rows(P, q, r, J, errs)
    f = 0.0
    for t in range(t_w.shape[0]):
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
def jacobian_at(P, tg, q, buf, r, J, errs):
    """The analytic Jacobian at the FK already in ``buf`` (no new FK)."""
    eval_terms(P, tg.t_f, buf, r, J, errs)
    prior_rows(P, q, r, J, errs)


@njit(cache=True)
def numeric_jacobian(P, tg, q, r, J, delta, scratch):
    """Forward differences: each unknown perturbed by ``delta`` (scaled units), FK and the
    residuals evaluated again (``J (m, n)``, columns per scaled unknown)."""
    unk, uscale = P.unk, P.uscale
    m = r.shape[0]
    rp = np.empty(m)
    errs = np.empty(P.t_i.shape[0])
    qp = q.copy()
    dummy = np.empty((0, 0))
    for j in range(unk.shape[0]):
        qi = unk[j]
        qp[qi] = q[qi] + delta * uscale[j]
        evaluate(P, tg, qp, scratch, rp, dummy, errs, np.inf)
        for i in range(m):
            J[i, j] = (rp[i] - r[i]) / delta
        qp[qi] = q[qi]


@njit(cache=True)
def error_measure(P, cfg, errs):
    """The solve's error: the largest hard term's error in units of the position tolerance
    (``distance`` for positions, ``angle * tol / angle_tol`` for angles): converged <=> <= tol."""
    t_hard, t_tol = P.t_hard, P.t_tol
    tol = cfg[C_TOL]
    e = 0.0
    for t in range(errs.shape[0]):
        if t_hard[t]:
            v = errs[t] * (tol / t_tol[t])
            if v > e:
                e = v
    return e


@njit(cache=True)
def out_of_reach(P, tg, cfg, buf, errs, root_free):
    """A hard position goal whose target no pose can meet: farther from its chain's root
    joint than the chain reaches, nearer than the folded chain allows, or farther from a
    pinned goal's target than the bones between them reach (and not met now)."""
    t_i, reach, inner, top, pairs, pair_len = P.t_i, P.reach, P.inner, P.top, P.pairs, P.pair_len
    S, t_f = buf.S, tg.t_f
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

"""The lean DLS iteration: the common case, position goals only, without the general step's
detours.

A problem is *lean* (``cfg[C_LEAN]``, decided once from its tables by
:func:`ikpose.solvers.problem.lean_eligible`) when every term is a hard position goal, there
is no posture, no learned prior and no pins-first priority, and its rows are at most its
unknowns (``m = 3 x goals <= n``). For such a problem solved by DLS with the analytic
Jacobian, :func:`~.run._run` calls :func:`lean_iterate` instead of
:func:`~.jacobian_step.jacobian_iterate`. It does what the general step does for that case,
operation for operation, so the poses are the same: the Jacobian rows ``a_j x (e - p_j)``
from the FK already there, the residuals clamped to ``max_delta``, ``J J^T`` formed once per
iteration, the damped ``m x m`` system solved by Cholesky, the limits' active set (up to 3
rounds, the fixed columns taken out of ``J J^T``), the step scaled and clamped, the trial
judged by the objective, the damping raised on a rejection. What it leaves out is the
general step's bookkeeping for cases it cannot meet (the soft and hard rows split and copied,
the secondary step, the pins' priority, the numeric Jacobian) and its allocations: every
array one iteration needs lives in a :class:`Work` made once per solve (:func:`new_work`).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from ikpose.core.kernels import fk_bones
from ikpose.solvers.kernels.layout import (
    C_DAMPING,
    C_DAMPING_MIN,
    C_HEIGHT,
    C_LEAN,
    C_LIMITS,
    C_MAX_DELTA,
    C_MAX_DTHETA,
    C_METHOD,
    C_NUMERIC,
    C_STEP,
    M_DLS,
    S_LAMBDA,
    S_MOVE,
    TI_B0,
    U_ROT,
)
from ikpose.solvers.kernels.linalg import gram_downdate, gram_into, solve_spd
from ikpose.solvers.kernels.terms import moves_end, point_col

#: one solve's scratch: the clamped residual ``rs (m,)``, ``J J^T`` of the free columns ``G0``
#: (once per iteration) and ``G`` (the limits' rounds downdate it), the Cholesky factor ``A``
#: ``(m, m)``, the right side ``b`` and solution ``y (m,)``, the error left ``r2 (m,)``; per
#: unknown the current values ``x``, the step ``dx``, the free-column weights ``w``, the
#: bound steps ``fixed`` and ``frozen``; the trial state ``qn (n_dofs + 3,)`` and one column ``col (3,)``
Work = namedtuple("Work", ("rs", "G0", "G", "A", "b", "y", "r2", "x", "dx", "w", "fixed", "frozen", "qn", "col"))


@njit(cache=True)
def lean(cfg):
    """Whether a solve with settings ``cfg`` takes the lean path."""
    return cfg[C_LEAN] > 0 and cfg[C_METHOD] == M_DLS and cfg[C_NUMERIC] <= 0


@njit(cache=True)
def new_work(m, n, nq):
    """A :class:`Work` for ``m`` rows, ``n`` unknowns and a state of ``nq`` values."""
    return Work(np.empty(m), np.empty((m, m)), np.empty((m, m)), np.empty((m, m)), np.empty(m), np.empty(m),
                np.empty(m), np.empty(n), np.empty(n), np.ones(n), np.zeros(n), np.zeros(n, dtype=np.bool_),
                np.empty(nq), np.empty(3))


@njit(cache=True, _nrt=False)
def lean_evaluate(P, t_f, q, buf, r, errs, huber):
    """:func:`~.evaluate.evaluate` for a lean problem (position terms only, no posture, no
    prior): FK of ``q`` into ``buf``, residuals ``r``, errors ``errs``; returns the objective."""
    fk_bones(P.sk_i, P.sk_f, P.order, q, P.n_dofs, buf.R, buf.S, buf.E, buf.AX, buf.PV)
    t_row, t_w, E = P.t_row, P.t_w, buf.E
    f = 0.0
    for t in range(t_w.shape[0]):
        row, w, b = t_row[t], t_w[t], P.t_i[t, TI_B0]
        d2 = 0.0
        x2 = 0.0
        for i in range(3):
            d = E[b, i] - t_f[t, i]
            r[row + i] = w * d
            d2 += d * d
            x2 += r[row + i] * r[row + i]
        errs[t] = np.sqrt(d2)
        d = huber * w
        if x2 <= d * d:
            f += x2
        else:
            f += 2.0 * d * np.sqrt(x2) - d * d
    return f


@njit(cache=True, _nrt=False)
def lean_jacobian(P, buf, J, col):
    """The position rows of ``J (m, n)`` at the FK in ``buf``: ``w a_j x (e - p_j)`` for a
    rotation, ``w a_j`` for a translation, zero for an unknown that does not move the end."""
    unk, unk_bone, unk_kind, uscale, anc = P.unk, P.unk_bone, P.unk_kind, P.uscale, P.anc
    E, AX, PV = buf.E, buf.AX, buf.PV
    for t in range(P.t_w.shape[0]):
        row, w, b = P.t_row[t], P.t_w[t], P.t_i[t, TI_B0]
        for j in range(unk.shape[0]):
            if moves_end(j, b, unk_bone, unk_kind, anc):
                point_col(j, E[b, 0], E[b, 1], E[b, 2], unk[j], unk_kind, uscale, AX, PV, col)
                for i in range(3):
                    J[row + i, j] = w * col[i]
            else:
                for i in range(3):
                    J[row + i, j] = 0.0


@njit(cache=True, _nrt=False)
def _clamped_rows(P, cfg, r, rs):
    """``rs``: each term's residual clamped to ``max_delta`` (its unweighted error)."""
    t_row, t_w = P.t_row, P.t_w
    md = cfg[C_MAX_DELTA]
    for t in range(t_w.shape[0]):
        a, b = t_row[t], t_row[t + 1]
        nrm = 0.0
        for i in range(a, b):
            nrm += r[i] * r[i]
        nrm = np.sqrt(nrm) / max(t_w[t], 1e-300)
        f = 1.0 if nrm <= md else md / nrm
        for i in range(a, b):
            rs[i] = r[i] * f


@njit(cache=True, _nrt=False)
def _damped_solve(W, J, rhs, m, n, lam):
    """``dx = -J^T (G + lam^2 I)^-1 rhs`` over the free columns (``G = W.G``, left as it is)."""
    A, b, y, dx, frozen = W.A, W.b, W.y, W.dx, W.frozen
    for i in range(m):
        for k in range(m):
            A[i, k] = W.G[i, k]
        A[i, i] += lam * lam
        b[i] = -rhs[i]
        y[i] = 0.0
    if not solve_spd(A, b, m, y):
        for i in range(m):
            y[i] = 0.0
    for j in range(n):
        s = 0.0
        if not frozen[j]:
            for i in range(m):
                s += J[i, j] * y[i]
        dx[j] = s


@njit(cache=True, _nrt=False)
def _limited_step(P, cfg, W, J, m, n, lam):
    """The DLS step within the limits into ``W.dx``: unknowns the step carries past a bound
    are fixed there and the others solved again for the error left, up to 3 rounds."""
    lo, hi, x, dx, fixed, frozen, rs, r2 = P.lo, P.hi, W.x, W.dx, W.fixed, W.frozen, W.rs, W.r2
    G = W.G
    for i in range(m):
        for k in range(m):
            G[i, k] = W.G0[i, k]
    for j in range(n):
        frozen[j] = False
        fixed[j] = 0.0
    _damped_solve(W, J, rs, m, n, lam)
    if cfg[C_LIMITS] <= 0:
        return
    for _round in range(3):
        again = False
        for j in range(n):
            if frozen[j]:
                continue
            v = x[j] + dx[j]
            if v < lo[j] or v > hi[j]:
                frozen[j] = True
                fixed[j] = min(max(v, lo[j]), hi[j]) - x[j]
                again = True
                gram_downdate(G, J, m, j)
        if not again:
            break
        for i in range(m):  # the error left once the fixed unknowns have moved to their bounds
            s = rs[i]
            for j in range(n):
                if frozen[j]:
                    s += J[i, j] * fixed[j]
            r2[i] = s
        _damped_solve(W, J, r2, m, n, lam)
        for j in range(n):
            if frozen[j]:
                dx[j] = fixed[j]


@njit(cache=True, _nrt=False)
def _scale_step(P, cfg, dx, n, scale):
    """The step times ``step * scale``, then shortened so that no rotation turns more than ``max_dtheta``."""
    f = cfg[C_STEP] * scale
    for j in range(n):
        dx[j] *= f
    mdt = cfg[C_MAX_DTHETA]
    if mdt > 0:
        mx = 0.0
        for j in range(n):
            if P.unk_kind[j] == U_ROT and abs(dx[j]) > mx:
                mx = abs(dx[j])
        if mx > mdt:
            g = mdt / mx
            for j in range(n):
                dx[j] *= g


@njit(cache=True, _nrt=False)
def lean_iterate(P, W, tg, cfg, st, q, cur, trial, r, J, errs, r_t, errs_t, f_cur, j_valid):
    """One DLS iteration of a lean problem from ``q``, as
    :func:`~.jacobian_step.jacobian_iterate` (the same arguments and result, scratch ``W``)."""
    unk, uscale, lo, hi = P.unk, P.uscale, P.lo, P.hi
    n = unk.shape[0]
    m = r.shape[0]
    if not j_valid:
        lean_jacobian(P, cur, J, W.col)
    _clamped_rows(P, cfg, r, W.rs)
    gram_into(J, m, n, W.w, W.G0)
    x, dx, qn = W.x, W.dx, W.qn
    for j in range(n):
        x[j] = q[unk[j]] / uscale[j]
    for i in range(q.shape[0]):
        qn[i] = q[i]
    adaptive = cfg[C_DAMPING] <= 0
    lam = st[S_LAMBDA]
    scale = 1.0
    tries = 0
    max_tries = 8 if adaptive else 6
    while True:
        tries += 1
        _limited_step(P, cfg, W, J, m, n, lam)
        _scale_step(P, cfg, dx, n, scale)
        for j in range(n):
            v = x[j] + dx[j]
            if cfg[C_LIMITS] > 0:
                v = min(max(v, lo[j]), hi[j])
            qn[unk[j]] = v * uscale[j]
        f_new = lean_evaluate(P, tg.t_f, qn, trial, r_t, errs_t, cfg[C_MAX_DELTA])
        if f_new <= f_cur and np.isfinite(f_new):
            if adaptive:
                st[S_LAMBDA] = max(lam / 3.0, cfg[C_DAMPING_MIN] * cfg[C_HEIGHT])
            mv = 0.0
            for j in range(n):
                d = abs(qn[unk[j]] - q[unk[j]]) / uscale[j]
                if d > mv:
                    mv = d
            st[S_MOVE] = mv
            for i in range(q.shape[0]):
                q[i] = qn[i]
            return f_new, True
        if adaptive:
            lam = min(lam * 4.0, 1e3 * cfg[C_HEIGHT])
            st[S_LAMBDA] = lam
        else:
            scale *= 0.5
        if tries >= max_tries:
            return f_cur, False

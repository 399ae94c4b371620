"""One iteration of the Jacobian methods, the step they share: the rows, the limits' active
set, the secondary terms (:mod:`.secondary`) and the step control, over each method's linear
solve: damped least squares (:mod:`.dls`, adaptive Levenberg-Marquardt damping), the
truncated-SVD pseudoinverse (:mod:`.pinv`) and selectively damped least squares
(:mod:`.sdls`, Buss & Kim 2005).

The system: rows ``Jw (m, n)`` and residual ``rw (m,)`` of the goal terms (weighted), each
term's error clamped to ``max_delta`` first (Buss & Kim): every method solves
``min |J dx + r|^2`` for its primary step. The primary step
solves the hard terms' rows only. Soft terms (poles) and the posture are secondary
(Liegeois' gradient projection): the poles' rows are solved in the null space of the hard
rows, then the posture's step toward its reference pose, weighted by the stiffness, in the
null space of both, so neither keeps a goal from being reached. A trial is accepted when the
hard terms' loss drops, or when the hard goals stay met (within their tolerance) and the
rest of the objective drops.

Limits (one model for every method): unknowns sitting at a bound whose step pushes outward
are frozen (their column taken out) and the step solved again, once; then every unknown is
clamped into its box. Steps are scaled by ``step`` and so that no rotation turns more than
``max_dtheta``; a step that raises the objective is rejected: DLS raises its damping, the
others halve the step (the pseudoinverse and SDLS then try the steepest-descent step).
"""

from __future__ import annotations

import numpy as np
from numba import njit

from ikpose.solvers.kernels.dls import dls_from_gram, dls_step
from ikpose.solvers.kernels.evaluate import evaluate, jacobian_at, numeric_jacobian
from ikpose.solvers.kernels.layout import (
    C_DAMPING,
    C_DAMPING_MIN,
    C_FD_DELTA,
    C_HEIGHT,
    C_LIMITS,
    C_MAX_DELTA,
    C_MAX_DTHETA,
    C_METHOD,
    C_NUMERIC,
    C_PRIORITY,
    C_STEP,
    C_SVD_RCOND,
    M_DLS,
    M_PINV,
    S_LAMBDA,
    S_MOVE,
    U_ROT,
)
from ikpose.solvers.kernels.linalg import gram_downdate, row_gram
from ikpose.solvers.kernels.pinv import pinv_step
from ikpose.solvers.kernels.sdls import sdls_step
from ikpose.solvers.kernels.secondary import has_posture, secondary_step


@njit(cache=True)
def split_rows(P, cfg, r, J, Jh, rh, blk, bpin, Jo, ro):
    """The goal rows, each term's error clamped to ``max_delta``: the hard terms' into
    ``Jh``/``rh`` (block ``k`` of them is rows ``blk[k]:blk[k + 1]``, ``bpin[k]`` whether it
    is a pin), the soft terms' (poles) into ``Jo``/``ro``. Returns ``(m_hard, m_soft,
    n_blocks)``."""
    t_row, t_w, t_hard, t_pin, unk = P.t_row, P.t_w, P.t_hard, P.t_pin, P.unk
    n = unk.shape[0]
    md = cfg[C_MAX_DELTA]
    mh = 0
    mo = 0
    nb = 0
    blk[0] = 0
    for t in range(t_row.shape[0] - 1):
        a, b = t_row[t], t_row[t + 1]
        nrm = 0.0
        for i in range(a, b):
            nrm += r[i] * r[i]
        nrm = np.sqrt(nrm) / max(t_w[t], 1e-300)  # the unweighted error
        f = 1.0 if nrm <= md else md / nrm
        for i in range(a, b):
            if t_hard[t]:
                rh[mh] = r[i] * f
                for j in range(n):
                    Jh[mh, j] = J[i, j]
                mh += 1
            else:
                ro[mo] = r[i] * f
                for j in range(n):
                    Jo[mo, j] = J[i, j]
                mo += 1
        if t_hard[t]:
            bpin[nb] = t_pin[t] != 0
            nb += 1
            blk[nb] = mh
    return mh, mo, nb


@njit(cache=True)
def hard_loss(P, r, huber):
    """The hard terms' part of :func:`~.evaluate.evaluate`'s objective at residual ``r``."""
    t_row, t_w, t_hard = P.t_row, P.t_w, P.t_hard
    f = 0.0
    for t in range(t_row.shape[0] - 1):
        if not t_hard[t]:
            continue
        x2 = 0.0
        for i in range(t_row[t], t_row[t + 1]):
            x2 += r[i] * r[i]
        d = huber * t_w[t]
        f += x2 if x2 <= d * d else 2.0 * d * np.sqrt(x2) - d * d
    return f


@njit(cache=True)
def _goals_met(P, errs, frac):
    """Every hard term within ``frac`` of its tolerance."""
    t_hard, t_tol = P.t_hard, P.t_tol
    for t in range(errs.shape[0]):
        if t_hard[t] and errs[t] > frac * t_tol[t]:
            return False
    return True


@njit(cache=True)
def _direction(blk, nblk, cfg, method, Js, rs, m, n, frozen, lam, sig2_max, dx):
    if m == 0:
        for j in range(n):
            dx[j] = 0.0
    elif method == M_DLS:
        dls_step(Js, rs, m, n, frozen, lam, dx)
    elif method == M_PINV:
        pinv_step(Js, rs, m, n, frozen, sig2_max, cfg[C_SVD_RCOND], dx)
    else:
        sdls_step(blk, nblk, Js, rs, m, n, frozen, dx)


@njit(cache=True)
def _prioritized(blk, bpin, nblk, cfg, method, Js, rs, m, n, frozen, lam, sig2_max, dx):
    """Pins first: ``dx1`` solves the pinned blocks' rows; the other rows are solved in the
    null space of the pins' (damped) Jacobian and added."""
    n1 = blk[0] - blk[0]  # 0, not a constant to numba (it compiles a version per constant)
    for t in range(nblk):
        if bpin[t]:
            n1 += blk[t + 1] - blk[t]
    if n1 == 0 or n1 == m:
        _direction(blk, nblk, cfg, method, Js, rs, m, n, frozen, lam, sig2_max, dx)
        return
    J1 = np.zeros((n1, n))
    r1 = np.zeros(n1)
    J2 = np.zeros((m - n1, n))
    r2 = np.zeros(m - n1)
    a = 0
    c = 0
    for t in range(nblk):
        for i in range(blk[t], blk[t + 1]):
            if bpin[t]:
                J1[a] = Js[i]
                r1[a] = rs[i]
                a += 1
            else:
                J2[c] = Js[i]
                r2[c] = rs[i]
                c += 1
    dx1 = np.zeros(n)
    dls_step(J1, r1, n1, n, frozen, max(lam, 1e-6 * cfg[C_HEIGHT]), dx1)
    # projector onto the pins' row space: P1 = J1^T (J1 J1^T + lam^2)^-1 J1 (column by column)
    lam1 = max(lam, 1e-6 * cfg[C_HEIGHT])
    P1 = np.zeros((n, n))
    e = np.zeros(n1)
    col = np.zeros(n)
    for j in range(n):
        if frozen[j]:
            continue
        for i in range(n1):
            e[i] = -J1[i, j]  # _dls solves J dx = -r
        dls_step(J1, e, n1, n, frozen, lam1, col)
        for k in range(n):
            P1[k, j] = col[k]
    J2N = np.zeros((m - n1, n))
    for i in range(m - n1):
        for j in range(n):
            s = J2[i, j]
            for k in range(n):
                s -= J2[i, k] * P1[k, j]
            J2N[i, j] = s
        s = r2[i]
        for k in range(n):
            s += J2[i, k] * dx1[k]
        r2[i] = s
    dx2 = np.zeros(n)
    blk2 = np.zeros(2, dtype=np.int64)
    blk2[1] = m - n1  # the secondary rows as one block
    _direction(blk2, 1, cfg, method, J2N, r2, m - n1, n, frozen, lam, sig2_max, dx2)
    for j in range(n):
        dx[j] = dx1[j] + dx2[j]


@njit(cache=True)
def _solve_free(blk, bpin, nblk, cfg, method, Js, rs, m, n, frozen, lam, sig2_max, dx):
    if cfg[C_PRIORITY] > 0:
        _prioritized(blk, bpin, nblk, cfg, method, Js, rs, m, n, frozen, lam, sig2_max, dx)
    else:
        _direction(blk, nblk, cfg, method, Js, rs, m, n, frozen, lam, sig2_max, dx)


@njit(cache=True)
def _limited_direction(P, blk, bpin, nblk, cfg, method, Js, rs, m, n, x, lam, sig2_max, dx):
    """The step within the limits (the active set): unknowns the step would carry past a
    bound are fixed at that bound (those already there and pushing outward stay put), and
    the other unknowns' step is solved again for the error that remains, up to 3 rounds."""
    lo, hi = P.lo, P.hi
    frozen = np.zeros(n, dtype=np.bool_)
    fixed = np.zeros(n)
    # DLS (no pins first) forms J J^T once; each round takes the columns it fixes out of it
    gram = method == M_DLS and cfg[C_PRIORITY] <= 0 and 0 < m <= n
    G = row_gram(Js, m, n, frozen) if gram else np.empty((0, 0))
    if gram:
        dls_from_gram(G, Js, rs, m, n, frozen, lam, dx)
    else:
        _solve_free(blk, bpin, nblk, cfg, method, Js, rs, m, n, frozen, lam, sig2_max, dx)
    if cfg[C_LIMITS] <= 0:
        return
    r2 = np.empty(m)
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
                if gram:
                    gram_downdate(G, Js, m, j)
        if not again:
            break
        for i in range(m):  # the error left once the fixed unknowns have moved to their bounds
            s = rs[i]
            for j in range(n):
                if frozen[j]:
                    s += Js[i, j] * fixed[j]
            r2[i] = s
        if gram:
            dls_from_gram(G, Js, r2, m, n, frozen, lam, dx)
        else:
            _solve_free(blk, bpin, nblk, cfg, method, Js, r2, m, n, frozen, lam, sig2_max, dx)
        for j in range(n):
            if frozen[j]:
                dx[j] = fixed[j]


@njit(cache=True)
def _cauchy(Js, rs, m, n, dx):
    """Steepest descent ``-J^T r`` with the length minimising the linearised error."""
    for j in range(n):
        s = 0.0
        for i in range(m):
            s -= Js[i, j] * rs[i]
        dx[j] = s
    den = 0.0
    num = 0.0
    for i in range(m):
        s = 0.0
        for j in range(n):
            s += Js[i, j] * dx[j]
        den += s * s
    for j in range(n):
        num += dx[j] * dx[j]
    f = num / den if den > 0 else 0.0
    for j in range(n):
        dx[j] *= f


@njit(cache=True)
def jacobian_iterate(P, tg, cfg, st, q, cur, trial, r, J, errs, r_t, errs_t, f_cur, j_valid, scratch):
    """One iteration from ``q`` (FK in ``cur``, residual ``r``; Jacobian ``J`` valid if
    ``j_valid``). On an accepted step ``q`` holds the new state and ``trial``, ``r_t``,
    ``errs_t`` its FK, residual and errors (the caller swaps them with ``cur``, ``r``,
    ``errs``). Returns ``(f_new, accepted)``."""
    unk, uscale, lo, hi, unk_kind = P.unk, P.uscale, P.lo, P.hi, P.unk_kind
    n = unk.shape[0]
    method = int(cfg[C_METHOD])
    if not j_valid:
        if cfg[C_NUMERIC] > 0:
            numeric_jacobian(P, tg, q, r, J, cfg[C_FD_DELTA], scratch)
        else:
            jacobian_at(P, tg, q, cur, r, J, errs)
    m_goal = r.shape[0]
    Js = np.empty((m_goal, n))
    rs = np.empty(m_goal)
    Jo = np.empty((m_goal, n))
    ro = np.empty(m_goal)
    blk = np.empty(P.t_row.shape[0], dtype=np.int64)
    bpin = np.empty(P.t_row.shape[0], dtype=np.bool_)
    m, mo, nblk = split_rows(P, cfg, r, J, Js, rs, blk, bpin, Jo, ro)
    fh_cur = hard_loss(P, r, cfg[C_MAX_DELTA])
    f2_cur = f_cur - fh_cur  # the soft terms' and the posture's part
    dx2 = np.zeros(n)
    secondary = mo > 0 or has_posture(P)
    sig2_max = 0.0
    for i in range(m):
        for j in range(n):
            sig2_max += Js[i, j] * Js[i, j]
    x = np.empty(n)
    for j in range(n):
        x[j] = q[unk[j]] / uscale[j]
    dx = np.empty(n)
    qn = q.copy()
    adaptive = method == M_DLS and cfg[C_DAMPING] <= 0
    lam = st[S_LAMBDA] if method == M_DLS else 0.0
    scale = 1.0
    tries = 0
    cauchy = False
    dummy = np.empty((0, 0))
    max_tries = 8 if adaptive else 6
    while True:
        tries += 1
        if cauchy:
            _cauchy(Js, rs, m, n, dx)
            if cfg[C_LIMITS] > 0:
                for j in range(n):
                    eps = 1e-12 * max(1.0, abs(x[j]))
                    if (x[j] <= lo[j] + eps and dx[j] < 0) or (x[j] >= hi[j] - eps and dx[j] > 0):
                        dx[j] = 0.0
        else:
            _limited_direction(P, blk, bpin, nblk, cfg, method, Js, rs, m, n, x, lam, sig2_max, dx)
            if secondary:
                secondary_step(P, tg.p_ref, cfg, Js, m, Jo, ro, mo, n, x, dx, lam, dx2)
                for j in range(n):
                    dx[j] += dx2[j]
        f = cfg[C_STEP] * scale
        for j in range(n):
            dx[j] *= f
        mdt = cfg[C_MAX_DTHETA]
        if mdt > 0:
            mx = 0.0
            for j in range(n):
                if unk_kind[j] == U_ROT and abs(dx[j]) > mx:
                    mx = abs(dx[j])
            if mx > mdt:
                g = mdt / mx
                for j in range(n):
                    dx[j] *= g
        for j in range(n):
            v = x[j] + dx[j]
            if cfg[C_LIMITS] > 0:
                v = min(max(v, lo[j]), hi[j])
            qn[unk[j]] = v * uscale[j]
        f_new = evaluate(P, tg, qn, trial, r_t, dummy, errs_t, cfg[C_MAX_DELTA])
        fh_new = hard_loss(P, r_t, cfg[C_MAX_DELTA])
        better = fh_new <= fh_cur or (f_new - fh_new < f2_cur and _goals_met(P, errs_t, 1.0))
        if better and np.isfinite(f_new):
            if adaptive:
                st[S_LAMBDA] = max(lam / 3.0, cfg[C_DAMPING_MIN] * cfg[C_HEIGHT])
            mv = 0.0
            for j in range(n):
                d = abs(qn[unk[j]] - q[unk[j]]) / uscale[j]
                if d > mv:
                    mv = d
            st[S_MOVE] = mv
            q[:] = qn
            return f_new, True
        if secondary:
            secondary = False  # try the primary step alone before damping it
            tries -= 1
            continue
        if adaptive:
            lam = min(lam * 4.0, 1e3 * cfg[C_HEIGHT])
            st[S_LAMBDA] = lam
        else:
            scale *= 0.5
        if tries >= max_tries:
            if method != M_DLS and not cauchy:
                cauchy = True  # near a singularity every length of the step may fail
                tries = 0
                scale = 1.0
                continue
            return f_cur, False

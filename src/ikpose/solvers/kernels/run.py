"""The solve loop, compiled: every method's iterations, the stopping rules, singular-pose
nudges and restarts, in one call per :meth:`Solver.solve` (or per :meth:`Solver.step`).

Stopping, checked after every iteration in this order:

- converged: every hard goal within its tolerance (with soft terms, a posture or a pole,
  only once an iteration lowers the objective by less than ``stall_rtol``: they settle);
- max_iterations: the cap on the whole solve;
- a singular pose: no progress at all although the targets are within reach and no small
  move reduces the error (a straight limb, its target on its line): the pose is nudged by a
  small seeded amount toward the middle of each rotation's range, at most ``C_NUDGE`` times;
- stalled: the objective fell by less than ``stall_rtol`` over ``stall_window`` iterations;
  the solve first restarts (up to ``restarts`` times, from a seeded perturbation of the pose,
  keeping the best pose) unless a target is out of reach.

A stop other than converged is reported as unreachable when a target is out of reach, or for
a stall when the pose is a stationary point of the objective.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from ikpose.solvers.kernels.bundle import Targets, unpack
from ikpose.solvers.kernels.ccd_step import ccd_sweep
from ikpose.solvers.kernels.evaluate import (
    error_measure,
    evaluate,
    jacobian_at,
    n_rows,
    new_buf,
    numeric_jacobian,
    out_of_reach,
)
from ikpose.solvers.kernels.fabrik_step import fabrik_iterate
from ikpose.solvers.kernels.jacobian_step import jacobian_iterate
from ikpose.solvers.kernels.layout import (
    C_DAMPING,
    C_HEIGHT,
    C_LIMITS,
    C_MAX_DELTA,
    C_MAX_ITER,
    C_METHOD,
    C_NUDGE,
    C_RESTARTS,
    C_ROOT_TRANS,
    C_SETTLE,
    C_STALL_RTOL,
    C_STALL_WINDOW,
    C_TOL,
    M_CCD,
    M_FABRIK,
    N_ST,
    OBJ_RING,
    POLE,
    R_CONVERGED,
    R_MAX_ITERATIONS,
    R_RUNNING,
    R_STALLED,
    R_UNREACHABLE,
    S_BEST_ERR,
    S_LAMBDA,
    S_MOVE,
    S_NOBJ,
    S_NUDGES,
    S_OBJ,
    S_REASON,
    S_RESTARTS,
    S_SINCE,
    S_STARTED,
    S_TOTAL,
    U_ROOT,
    U_ROT,
)
from ikpose.solvers.kernels.lean_dls import lean, lean_iterate, new_work
from ikpose.solvers.kernels.terms import moves_end

_GOLDEN = np.uint64(0x9E3779B97F4A7C15)
_M1 = np.uint64(0xBF58476D1CE4E5B9)
_M2 = np.uint64(0x94D049BB133111EB)


@njit(cache=True)
def _uniform(state):
    """splitmix64: returns (new state, a uniform number in [0, 1))."""
    state = state + _GOLDEN
    z = state
    z = (z ^ (z >> np.uint64(30))) * _M1
    z = (z ^ (z >> np.uint64(27))) * _M2
    z = z ^ (z >> np.uint64(31))
    return state, float(z >> np.uint64(11)) / 9007199254740992.0


@njit(cache=True)
def _reset_method(cfg, st):
    st[S_LAMBDA] = (cfg[C_DAMPING] if cfg[C_DAMPING] > 0 else 0.05) * cfg[C_HEIGHT]


@njit(cache=True)
def _push_obj(st, f):
    k = int(st[S_NOBJ])
    st[S_OBJ + k % OBJ_RING] = f
    st[S_NOBJ] = k + 1


@njit(cache=True)
def _obj(st, back):
    """The objective ``back`` entries before the newest (0: the newest)."""
    k = int(st[S_NOBJ]) - 1 - back
    return st[S_OBJ + k % OBJ_RING]


#: radians: a step of the soft terms still moving a joint by more than this is not settled
SETTLE_MOVE = 1e-3


@njit(cache=True)
def _restart_mask(P, errs, mask):
    """``mask[j]``: unknown ``j`` moves a hard term that is not met and no pinned term that
    is (a restart leaves what holds alone); if no unknown is so, every one that moves an
    unmet hard term."""
    unk_bone, unk_kind, anc = P.unk_bone, P.unk_kind, P.anc
    t_i, t_hard, t_tol, t_pin = P.t_i, P.t_hard, P.t_tol, P.t_pin
    n = unk_bone.shape[0]
    found = False
    for rnd in range(2):
        for j in range(n):
            unmet = False
            holds = False
            for t in range(t_i.shape[0]):
                if not t_hard[t]:
                    continue
                b = t_i[t, 3] if t_i[t, 0] == POLE else t_i[t, 1]
                if not moves_end(j, b, unk_bone, unk_kind, anc):
                    continue
                if errs[t] > t_tol[t]:
                    unmet = True
                elif t_pin[t]:
                    holds = True
            mask[j] = unmet and (rnd == 1 or not holds)
            found = found or mask[j]
        if found:
            return


@njit(cache=True)
def _nudge(P, q, seed, angle, errs):
    """Turn every rotation unknown of the unmet goals (:func:`_restart_mask`) by ``angle *
    u`` (u in [0.5, 1], seeded) toward the middle of its range (a random sign where
    unlimited), at most a quarter of its range."""
    unk, unk_kind, lo, hi = P.unk, P.unk_kind, P.lo, P.hi
    mask = np.zeros(unk.shape[0], dtype=np.bool_)
    _restart_mask(P, errs, mask)
    s = np.uint64(10000 + seed) * _GOLDEN
    for j in range(unk.shape[0]):
        s, u = _uniform(s)
        s, v = _uniform(s)
        if unk_kind[j] != U_ROT or not mask[j]:
            continue
        x = q[unk[j]]
        u = 0.5 + 0.5 * u
        if np.isfinite(lo[j]) and np.isfinite(hi[j]):
            mid = 0.5 * (lo[j] + hi[j])
            sign = 1.0 if mid > x else -1.0
            if abs(mid - x) <= 1e-9:
                sign = 1.0 if v < 0.5 else -1.0
            amount = min(angle, 0.25 * (hi[j] - lo[j]))
        else:
            sign = 1.0 if v < 0.5 else -1.0
            amount = angle
        q[unk[j]] = min(max(x + sign * amount * u, lo[j]), hi[j])


@njit(cache=True)
def _perturb(P, cfg, q, seed, errs):
    """A restart point: every limited unknown of the unmet goals (:func:`_restart_mask`) at
    a seeded random value in its range (a fresh start, not a small shake: a stall short of a
    reachable target is a local minimum among the limits), unlimited ones moved by up to
    +-0.5 rad (+-0.05 height for the root)."""
    unk, unk_kind, uscale, lo, hi = P.unk, P.unk_kind, P.uscale, P.lo, P.hi
    mask = np.zeros(unk.shape[0], dtype=np.bool_)
    _restart_mask(P, errs, mask)
    s = np.uint64(seed) * _GOLDEN
    for j in range(unk.shape[0]):
        s, u = _uniform(s)
        if not mask[j]:
            continue
        x = q[unk[j]] / uscale[j]
        if np.isfinite(lo[j]) and np.isfinite(hi[j]):
            xn = lo[j] + u * (hi[j] - lo[j])
        else:
            span = 0.05 * cfg[C_HEIGHT] / uscale[j] if unk_kind[j] == U_ROOT else 0.5
            xn = x + span * (2.0 * u - 1.0)
        q[unk[j]] = min(max(xn, lo[j]), hi[j]) * uscale[j]


@njit(cache=True)
def _stationary(P, cfg, q, J, r, rtol):
    """No small move of the free unknowns lowers the goals' loss: the projected gradient
    ``J^T r`` of the hard terms' rows is below ``rtol |J|_F |r|`` (poles and the posture are
    secondary: they do not count)."""
    unk, uscale, lo, hi = P.unk, P.uscale, P.lo, P.hi
    n = unk.shape[0]
    m = r.shape[0]
    g2 = 0.0
    jf = 0.0
    rn = 0.0
    t_row, t_hard = P.t_row, P.t_hard
    hard_row = np.zeros(m, dtype=np.bool_)
    for t in range(t_row.shape[0] - 1):
        for i in range(t_row[t], t_row[t + 1]):
            hard_row[i] = t_hard[t] != 0
    for i in range(m):
        if hard_row[i]:
            rn += r[i] * r[i]
    for j in range(n):
        x = q[unk[j]] / uscale[j]
        g = 0.0
        for i in range(m):
            if hard_row[i]:
                g += J[i, j] * r[i]
                jf += J[i, j] * J[i, j]
        if cfg[C_LIMITS] > 0:
            span = hi[j] - lo[j]
            eps = 1e-9 * (span if np.isfinite(span) else 1.0)
            if (x <= lo[j] + eps and g > 0) or (x >= hi[j] - eps and g < 0):
                g = 0.0  # pushing against a limit (the step is -g)
        g2 += g * g
    return np.sqrt(g2) <= rtol * np.sqrt(jf) * np.sqrt(rn)


@njit(cache=True)
def run(ib, fb, t_f, p_ref, cfg, st, q, best_q, budget, hist, errs):
    """Iterate from ``q`` (updated in place) for at most ``budget`` iterations, continuing
    the carried state ``st`` (problem blobs ``ib``, ``fb``: see :mod:`.bundle`; term floats
    ``t_f (T, 16)``, the posture's reference ``p_ref (n,)``). ``best_q`` carries the best pose
    seen. ``hist[0]`` gets the error at the start, ``hist[1 + k]`` after iteration ``k``;
    ``errs (T,)`` the final term errors. Returns the iterations done."""
    P = unpack(ib, fb)
    if not _clamp_start(P, q):
        return -1
    return _run(P, Targets(t_f, p_ref), cfg, st, q, best_q, budget, hist, errs, new_scratch(P, cfg, q.shape[0]))


#: one solve's buffers: the current and trial FK and a spare one (:class:`~.bundle.FK`), the
#: current and trial residuals ``r``, ``r_t (m,)``, the Jacobian ``J (m, n)``, the trial's
#: term errors ``errs_t (T,)`` and the lean path's :class:`~.lean_dls.Work` (empty when it
#: is not taken); :func:`run_many` reuses them from item to item (every one is written before
#: it is read)
Scratch = namedtuple("Scratch", ("cur", "trial", "scratch", "r", "r_t", "J", "errs_t", "work"))


@njit(cache=True)
def new_scratch(P, cfg, nq):
    """A :class:`Scratch` for problem ``P`` with settings ``cfg`` and a state of ``nq`` values."""
    n = P.unk.shape[0]
    m = n_rows(P)
    fast = lean(cfg)
    return Scratch(new_buf(P), new_buf(P), new_buf(P), np.empty(m), np.empty(m), np.zeros((m, n)),
                   np.empty(P.t_i.shape[0]), new_work(m if fast else 0, n if fast else 0, nq))


@njit(cache=True)
def _clamp_start(P, q):
    """The start pose ``q`` clamped into the limits; False (``q`` untouched) when it has a
    NaN or an infinite value."""
    unk, uscale, lo, hi = P.unk, P.uscale, P.lo, P.hi
    for i in range(q.shape[0]):
        if not np.isfinite(q[i]):
            return False
    for j in range(unk.shape[0]):
        q[unk[j]] = min(max(q[unk[j]], lo[j] * uscale[j]), hi[j] * uscale[j])
    return True


@njit(cache=True)
def _run(P, tg, cfg, st, q, best_q, budget, hist, errs, sc):
    """The solve loop (see :func:`run`) with the scratch ``sc`` (:func:`new_scratch`)."""
    errs_out = errs
    method = int(cfg[C_METHOD])
    tol = cfg[C_TOL]
    cur, trial, scratch, r, r_t, J, errs_t, work = sc
    dummy = np.empty((0, 0))
    fast = lean(cfg)  # the lean DLS path (kernels.lean_dls)
    root_free = cfg[C_ROOT_TRANS] > 0
    window = int(cfg[C_STALL_WINDOW])
    rtol = cfg[C_STALL_RTOL]
    f = evaluate(P, tg, q, cur, r, dummy, errs, cfg[C_MAX_DELTA])
    err = error_measure(P, cfg, errs)
    if st[S_STARTED] == 0:
        st[S_STARTED] = 1
        _reset_method(cfg, st)
        st[S_BEST_ERR] = err  # the best pose seen so far is the start
        best_q[:] = q
        _push_obj(st, f)
        # soft terms (poles, a posture) settle even from a pose that meets the goals
        st[S_REASON] = R_CONVERGED if err <= tol and cfg[C_SETTLE] <= 0 else R_RUNNING
    hist[0] = err
    reason = int(st[S_REASON])
    if reason != R_RUNNING:
        return 0
    j_valid = budget < 0  # False, not a constant to numba (it compiles a version per constant)
    done = 0
    while reason == R_RUNNING and done < budget:
        f_prev = f
        if method == M_CCD:
            ccd_sweep(P, tg, cfg, q, scratch)
            f = evaluate(P, tg, q, cur, r, dummy, errs, cfg[C_MAX_DELTA])
            j_valid = False
        elif method == M_FABRIK:
            fabrik_iterate(P, tg, cfg, q, scratch)
            f = evaluate(P, tg, q, cur, r, dummy, errs, cfg[C_MAX_DELTA])
            j_valid = False
        else:
            if fast:
                f, accepted = lean_iterate(P, work, tg, cfg, st, q, cur, trial, r, J, errs, r_t, errs_t, f, j_valid)
            else:
                f, accepted = jacobian_iterate(P, tg, cfg, st, q, cur, trial, r, J, errs, r_t, errs_t, f,
                                               j_valid, scratch)
            if accepted:  # the trial's FK, residual and errors become the current ones
                cur, trial = trial, cur
                r, r_t = r_t, r
                errs, errs_t = errs_t, errs
            j_valid = not accepted  # a rejected step leaves q and its Jacobian as they were
        done += 1
        st[S_TOTAL] += 1
        err = error_measure(P, cfg, errs)
        if not (np.isfinite(err) and np.isfinite(f)):  # numerical failure: keep the last good pose
            reason = R_STALLED
            hist[done] = hist[done - 1]
            _push_obj(st, f_prev)
            f = f_prev
            continue
        # no progress: for the sweeping methods, less than 0.01% (they can creep along a level set)
        stuck = f >= f_prev * (1.0 - (1e-4 if method == M_CCD or method == M_FABRIK else 1e-9))
        _push_obj(st, f)
        hist[done] = err
        if err < st[S_BEST_ERR]:
            st[S_BEST_ERR] = err
            best_q[:] = q
        # soft terms settle while the objective drops by rtol, or drops at all with steps that
        # still move a joint by more than SETTLE_MOVE (a pole's plane turning under a posture)
        settling = cfg[C_SETTLE] > 0 and (f_prev - f > rtol * f_prev or (f < f_prev and st[S_MOVE] > SETTLE_MOVE))
        converged = err <= tol and not settling
        capped = st[S_TOTAL] >= cfg[C_MAX_ITER]
        singular = False
        if (not converged and not capped and stuck and st[S_NUDGES] < cfg[C_NUDGE]
                and not out_of_reach(P, tg, cfg, cur, errs, root_free)):
            if method == M_CCD or method == M_FABRIK:
                singular = True  # a sweep that moves nothing is its own fixed point: move off it
            else:
                if not j_valid:
                    jacobian_at(P, tg, q, cur, r, J, errs)
                    j_valid = True
                singular = _stationary(P, cfg, q, J, r, 1e-2)
        if converged:
            reason = R_CONVERGED
        elif capped:
            reason = R_MAX_ITERATIONS
        elif singular:
            st[S_NUDGES] += 1  # a singular pose: every step is zero; move off it and go on
            _nudge(P, q, int(st[S_NUDGES]), 0.1, errs)
            _reset_method(cfg, st)
            f = evaluate(P, tg, q, cur, r, dummy, errs, cfg[C_MAX_DELTA])
            j_valid = False
            st[S_SINCE] = st[S_NOBJ]
        elif st[S_NOBJ] - st[S_SINCE] > window and _obj(st, window - window) > _obj(st, window) * (1.0 - rtol):
            if st[S_RESTARTS] < cfg[C_RESTARTS] and not out_of_reach(P, tg, cfg, cur, errs, root_free):
                st[S_RESTARTS] += 1
                _perturb(P, cfg, q, int(st[S_RESTARTS]), errs)
                _reset_method(cfg, st)
                f = evaluate(P, tg, q, cur, r, dummy, errs, cfg[C_MAX_DELTA])
                j_valid = False
                st[S_SINCE] = st[S_NOBJ]
                continue
            reason = R_STALLED
    if reason != R_RUNNING and err > tol and st[S_BEST_ERR] < err:  # never worse than the best pose seen
        q[:] = best_q
        f = evaluate(P, tg, q, cur, r, dummy, errs, cfg[C_MAX_DELTA])
        err = error_measure(P, cfg, errs)
        hist[done] = err  # the returned pose's error
    if reason == R_STALLED or reason == R_MAX_ITERATIONS:
        far = out_of_reach(P, tg, cfg, cur, errs, root_free)
        if not far and reason == R_STALLED:
            jacobian_at(P, tg, q, cur, r, J, errs)
            far = _stationary(P, cfg, q, J, r, 1e-2)
        if far:
            reason = R_UNREACHABLE
    st[S_REASON] = reason
    errs_out[:] = errs
    return done


@njit(cache=True, nogil=True)
def run_many(ib, fb, t_f_all, p_ref_all, cfg, Q, budget, errs_all, iters, reasons):
    """:func:`run` for many independent problems: item ``k`` solves ``t_f_all[k]`` (posture
    reference ``p_ref_all[k]``, or ``p_ref_all[0]`` for one shared) from ``Q[k]`` (updated in
    place, clamped into the limits first as :func:`run` does) with a fresh state; term errors,
    iterations and stop reasons come back per item (iterations -1: the start has a NaN or an
    infinite value, not solved). It releases the GIL, so threads run slices of a batch in
    parallel (:func:`ikpose.solvers.batch.solve_batch`)."""
    P = unpack(ib, fb)
    shared = p_ref_all.shape[0] == 1
    sc = new_scratch(P, cfg, Q.shape[1])  # the buffers once per call, not per item
    st = np.zeros(N_ST)
    best = np.empty(Q.shape[1])
    hist = np.empty(budget + 1)
    for k in range(Q.shape[0]):
        if not _clamp_start(P, Q[k]):
            iters[k] = -1
            continue
        st[:] = 0.0
        best[:] = Q[k]
        tg = Targets(t_f_all[k], p_ref_all[0] if shared else p_ref_all[k])
        iters[k] = _run(P, tg, cfg, st, Q[k], best, budget, hist, errs_all[k], sc)
        reasons[k] = int(st[S_REASON])


@njit(cache=True)
def evaluate_entry(ib, fb, t_f, p_ref, q, r, J, errs, E):
    """Residuals (and Jacobian), term errors and every bone's end ``E (n_bones, 3)`` at ``q``
    (for tests and tools); returns the objective."""
    P = unpack(ib, fb)
    buf = new_buf(P)
    f = evaluate(P, Targets(t_f, p_ref), q, buf, r, J, errs, np.inf)
    E[...] = buf.E
    return f


@njit(cache=True)
def numeric_entry(ib, fb, t_f, p_ref, q, r, J, delta):
    """The forward-difference Jacobian at ``q`` (``r``: the residual there)."""
    P = unpack(ib, fb)
    numeric_jacobian(P, Targets(t_f, p_ref), q, r, J, delta, new_buf(P))

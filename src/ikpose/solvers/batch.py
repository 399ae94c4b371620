"""Solve many independent targets at once: the same compiled kernel as :meth:`Solver.solve`,
run over slices of the batch on one thread per core (the kernel releases the GIL), so a
batch gives exactly the poses the serial solver gives item by item. A batch of a few items
runs item by item through the serial entry point (``ITEMWISE``: cheaper than one call of the
batch kernel)."""

from __future__ import annotations

import functools
import math
import os
import time
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np

from ikpose.core.skeleton import Pose
from ikpose.errors import IKInputError
from ikpose.solvers.aot import entry
from ikpose.solvers.base import _REASONS, _start_state
from ikpose.solvers.kernels import layout as L
from ikpose.solvers.problem import IKProblem

#: environment variable: at most this many threads per batch (a worker of a process pool
#: that already has one process per core sets it to 1)
THREADS_ENV = "IKPOSE_THREADS"


@functools.lru_cache(maxsize=1)
def threads() -> int:
    """Threads a batch uses: the cores this process may run on, or ``$IKPOSE_THREADS`` if
    smaller (read once; ``threads.cache_clear()`` reads again)."""
    cap = os.environ.get(THREADS_ENV, "").strip()
    if cap.isdigit() and int(cap) >= 1:
        return min(int(cap), _cores())
    return _cores()


def _cores() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


@functools.lru_cache(maxsize=1)
def _pool() -> ThreadPoolExecutor:
    """The batch's worker threads, started once (not per call: a batch of 100 solves is over
    in about the time it takes to start threads)."""
    return ThreadPoolExecutor(threads(), thread_name_prefix="ikpose-batch")


@functools.lru_cache(maxsize=64)
def _solver(method: str):
    from ikpose.solvers.methods import method_solver

    return method_solver(method)


class BatchResult(NamedTuple):
    """``poses`` batched ``Pose`` (``(B, 3)``, ``(B, n_dofs)``), ``converged (B,)``,
    ``iterations (B,)``, ``errors (B, g)`` (each position goal's distance), ``error (B,)``
    (their max), ``reasons (B,)`` (:class:`StopReason` values), ``time_ms`` (all)."""

    poses: Pose
    converged: np.ndarray
    iterations: np.ndarray
    errors: np.ndarray
    error: np.ndarray
    time_ms: float
    reasons: tuple = ()


#: batches up to this size run item by item through the serial entry point (``run``: ahead of
#: time when built), which costs less than one call of the JIT's ``run_many`` (its dispatch
#: checks ten arguments); both give the same numbers (the same kernel)
ITEMWISE = 3


def _run_many():
    """The batch kernel (JIT: it releases the GIL for the threads), numba's cache guarded."""
    if not _RUN_MANY:
        from ikpose.core import numba_cache

        numba_cache.install()
        from ikpose.solvers.kernels.run import run_many

        _RUN_MANY.append(run_many)
    return _RUN_MANY[0]


_RUN_MANY: list = []


def solve_batch(problem: IKProblem, targets, start: Pose | None = None, *, method: str = "dls") -> BatchResult:
    """Solve ``targets (B, g, 3)`` (or ``(B, 3)`` for one goal: the position goals' targets,
    in order) from ``start`` (one pose or a batch of B; default the skeleton's rest pose)
    with ``method`` (a method key: ``dls``, ``sdls``, ``jacobian-analytic``, ``ccd``...)."""
    t0 = time.perf_counter()
    try:
        solver = _solver(method if isinstance(method, str) else str(method))
    except ValueError as exc:
        raise IKInputError(f"solve_batch: {exc}") from None
    cfg = solver.prepared(problem)  # (checks the goal kinds once per compiled problem)
    g = len(problem.bones)
    T = np.asarray(targets, dtype=float)
    if T.ndim == 2 and g == 1:
        T = T[:, None, :]
    if T.ndim != 3 or T.shape[1:] != (g, 3):
        raise IKInputError(f"solve_batch: targets must be (B, {g}, 3), got {T.shape}")
    if not (all(map(math.isfinite, T.ravel().tolist())) if T.size <= 96 else np.isfinite(T).all()):
        raise IKInputError("solve_batch: targets contain NaN or inf")
    B = T.shape[0]
    start = problem.skeleton.rest_pose() if start is None else start
    if getattr(solver, "closed_form", False):  # no kernel loop to run in parallel: item by item
        return _serial(problem, solver, T, start, t0)
    q0 = _start_state(problem, start)  # one pose as it is (the kernel checks and clamps it), or a batch
    model = problem.model
    p_ref = model.p_ref
    if problem.posture_follows_start:
        if q0.ndim > 1 and not np.all(q0 == q0[:1]):
            raise IKInputError("solve_batch: a posture term without a reference pulls toward the start pose; "
                               "with a batch of different start poses give it a reference (Posture(reference=...))")
        p_ref = model.posture_ref(q0.reshape(-1, q0.shape[-1])[0])
    pos = problem.position_terms
    budget = int(problem.settings.max_iterations)
    nd = problem.skeleton.n_dofs
    errs = np.zeros((B, model.n_terms))
    if B <= ITEMWISE:
        return _itemwise(problem, T, p_ref, cfg, q0, budget, errs, t0)
    t_f = np.repeat(model.t_f[None], B, axis=0)
    t_f[:, pos, 0:3] = T
    Q = np.repeat(q0[None, :], B, axis=0) if q0.ndim == 1 else np.array(np.broadcast_to(q0, (B, q0.shape[-1])))
    iters = np.empty(B, dtype=np.int64)
    reasons = np.empty(B, dtype=np.int64)
    _threaded(model, t_f, p_ref[None], cfg, Q, budget, errs, iters, reasons)
    if iters.min(initial=0) < 0:
        raise IKInputError("solve_batch: the start pose has NaN or infinite values")
    d = errs[:, pos]
    err = d.max(axis=1) if g else np.zeros(B)
    conv = (reasons == L.R_CONVERGED) | (err <= problem.tolerance)
    return BatchResult(Pose(Q[:, nd:].copy(), Q[:, :nd].copy()), conv, iters, d, err,
                       (time.perf_counter() - t0) * 1e3, tuple(map(_REASONS.__getitem__, reasons.tolist())))


def _itemwise(problem: IKProblem, T, p_ref, cfg, q0, budget: int, errs, t0: float) -> BatchResult:
    """A small batch through the serial entry point, item by item, its bookkeeping in Python
    scalars (numpy's fancy indexing and reductions over a few values cost more than the loop)."""
    run = entry("run")
    model = problem.model
    B, g = T.shape[0], T.shape[1]
    Q = np.empty((B, q0.shape[-1]))
    Q[:] = q0
    pos = problem.position_terms.tolist()
    tol = problem.tolerance
    iters, reasons, conv, worst = [], [], [], []
    for k in range(B):
        t_f = model.t_f.copy()
        for j in range(g):
            t_f[pos[j], 0:3] = T[k, j]
        st = np.zeros(L.N_ST)
        q = Q[k]
        done = run(model.ib, model.fb, t_f, p_ref, cfg, st, q, q.copy(), budget, np.empty(budget + 1), errs[k])
        if done < 0:
            raise IKInputError("solve_batch: the start pose has NaN or infinite values")
        e = errs[k].tolist()
        w = max([e[t] for t in pos]) if g else 0.0
        r = int(st[L.S_REASON])
        iters.append(done)
        reasons.append(_REASONS[r])
        conv.append(r == L.R_CONVERGED or w <= tol)
        worst.append(w)
    nd = problem.skeleton.n_dofs
    return BatchResult(Pose(Q[:, nd:].copy(), Q[:, :nd].copy()), np.array(conv, dtype=bool),
                       np.array(iters, dtype=np.int64), errs[:, problem.position_terms], np.array(worst, dtype=float),
                       (time.perf_counter() - t0) * 1e3, tuple(reasons))


def _threaded(model, t_f, p_ref, cfg, Q, budget, errs, iters, reasons) -> None:
    """``run_many`` over slices of the batch, one thread per core (it releases the GIL)."""
    run_many = _run_many()
    B = Q.shape[0]
    n_threads = min(threads(), max(1, B // 8))

    def part(a: int, b: int) -> None:
        run_many(model.ib, model.fb, t_f[a:b], p_ref, cfg, Q[a:b], budget, errs[a:b], iters[a:b], reasons[a:b])

    def own(a: int, b: int) -> None:
        """``part`` on this thread's own copies: every array numba sees holds a reference
        count (an atomic add and subtract per view the kernel takes), and one shared between
        threads bounces its cache line between the cores (a third more CPU per solve)."""
        q, e, it, r = Q[a:b].copy(), errs[a:b].copy(), iters[a:b].copy(), reasons[a:b].copy()
        run_many(model.ib.copy(), model.fb.copy(), t_f[a:b].copy(), p_ref.copy(), cfg.copy(), q, budget, e, it, r)
        Q[a:b], errs[a:b], iters[a:b], reasons[a:b] = q, e, it, r

    if n_threads <= 1:
        part(0, B)
    else:  # the kernel releases the GIL: one slice per core
        cuts = np.linspace(0, B, n_threads + 1).astype(int)
        list(_pool().map(lambda ab: own(*ab), zip(cuts[:-1], cuts[1:], strict=True)))


def _serial(problem: IKProblem, solver, T: np.ndarray, start: Pose, t0: float) -> BatchResult:
    """A closed-form solver's batch: one :meth:`Solver.solve` per item (the same poses)."""
    B = T.shape[0]
    nd = problem.skeleton.n_dofs
    q0 = problem.state(start)
    starts = np.broadcast_to(q0, (B, q0.shape[-1]))
    Q = np.zeros((B, nd + 3))
    conv = np.zeros(B, dtype=bool)
    iters = np.zeros(B, dtype=np.int64)
    d = np.zeros((B, problem.n_goals))
    reasons = []
    for k in range(B):
        r = solver.solve(problem.with_targets(T[k]), Pose(starts[k, nd:], starts[k, :nd]))
        Q[k, :nd], Q[k, nd:] = r.pose.dofs, r.pose.root_translation
        conv[k], iters[k] = r.converged, r.iterations
        d[k] = r.errors[problem.position_terms]
        reasons.append(r.reason)
    err = d.max(axis=1) if problem.n_goals else np.zeros(B)
    return BatchResult(Pose(Q[:, nd:].copy(), Q[:, :nd].copy()), conv, iters, d, err,
                       (time.perf_counter() - t0) * 1e3, tuple(reasons))

"""Solve many independent targets at once: the same compiled kernel as :meth:`Solver.solve`,
run over slices of the batch on one thread per core (the kernel releases the GIL), so a
batch gives exactly the poses the serial solver gives item by item."""

from __future__ import annotations

import functools
import os
import time
from concurrent.futures import ThreadPoolExecutor
from typing import NamedTuple

import numpy as np

from ikpose.core.skeleton import Pose
from ikpose.errors import IKInputError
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


def solve_batch(problem: IKProblem, targets, start: Pose | None = None, *, method: str = "dls") -> BatchResult:
    """Solve ``targets (B, g, 3)`` (or ``(B, 3)`` for one goal: the position goals' targets,
    in order) from ``start`` (one pose or a batch of B; default the skeleton's rest pose)
    with ``method`` (a method key: ``dls``, ``sdls``, ``jacobian-analytic``, ``ccd``...)."""
    from ikpose.solvers.base import _REASONS, _start_state
    from ikpose.solvers.kernels.run import run_many

    t0 = time.perf_counter()
    try:
        solver = _solver(str(method))
    except ValueError as exc:
        raise IKInputError(f"solve_batch: {exc}") from None
    solver.check(problem)
    g = problem.n_goals
    T = np.asarray(targets, dtype=float)
    if T.ndim == 2 and g == 1:
        T = T[:, None, :]
    if T.ndim != 3 or T.shape[1:] != (g, 3):
        raise IKInputError(f"solve_batch: targets must be (B, {g}, 3), got {T.shape}")
    if not np.all(np.isfinite(T)):
        raise IKInputError("solve_batch: targets contain NaN or inf")
    B = T.shape[0]
    start = problem.skeleton.rest_pose() if start is None else start
    if getattr(solver, "closed_form", False):  # no kernel loop to run in parallel: item by item
        return _serial(problem, solver, T, start, t0)
    q0 = _start_state(problem, start)  # one pose as it is (the kernel checks and clamps it), or a batch
    Q = np.repeat(q0[None, :], B, axis=0) if q0.ndim == 1 else np.array(np.broadcast_to(q0, (B, q0.shape[-1])))
    model = problem.model
    p_ref = model.p_ref[None]
    if problem.posture_follows_start:
        if q0.ndim > 1 and not np.all(q0 == q0[:1]):
            raise IKInputError("solve_batch: a posture term without a reference pulls toward the start pose; "
                               "with a batch of different start poses give it a reference (Posture(reference=...))")
        p_ref = model.posture_ref(q0.reshape(-1, q0.shape[-1])[0])[None]
    t_f = np.repeat(model.t_f[None], B, axis=0)
    t_f[:, problem.position_terms, 0:3] = T
    errs = np.zeros((B, model.n_terms))
    iters = np.zeros(B, dtype=np.int64)
    reasons = np.zeros(B, dtype=np.int64)
    cfg = solver.config(problem)
    budget = int(problem.settings.max_iterations)
    n_threads = min(threads(), max(1, B // 8))

    def part(a: int, b: int) -> None:
        run_many(model.ib, model.fb, t_f[a:b], p_ref, cfg, Q[a:b], budget, errs[a:b], iters[a:b], reasons[a:b])

    if n_threads <= 1:
        part(0, B)
    else:  # the kernel releases the GIL: one slice per core
        cuts = np.linspace(0, B, n_threads + 1).astype(int)
        list(_pool().map(lambda ab: part(*ab), zip(cuts[:-1], cuts[1:], strict=True)))
    if iters.min(initial=0) < 0:
        raise IKInputError("solve_batch: the start pose has NaN or infinite values")
    d = errs[:, problem.position_terms]
    err = d.max(axis=1) if g else np.zeros(B)
    nd = problem.skeleton.n_dofs
    conv = (reasons == L.R_CONVERGED) | (err <= problem.tolerance)
    return BatchResult(Pose(Q[:, nd:].copy(), Q[:, :nd].copy()), conv, iters, d, err,
                       (time.perf_counter() - t0) * 1e3, tuple(_REASONS[int(r)] for r in reasons))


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

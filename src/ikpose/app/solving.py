"""Running the registered IK solvers on the :class:`AppState` once per frame (pure: no GL).

The GUI does no IK math of its own: it builds an :class:`ikpose.solvers.IKProblem` from
the app's goals (cached; a drag only swaps targets with ``with_targets``) and calls the
chosen solver's ``solve`` (converge mode: up to ``max_iterations`` per frame) or ``step``
(incremental mode: ``iterations_per_frame`` iterations, continuing the previous state).
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ikpose.app.state import AppState, Mode, SolveStats
from ikpose.errors import IkposeError
from ikpose.solvers import IKProblem, IKSettings, get_solver, warmup
from ikpose.solvers.methods import Method, get_method

_SOLVER_CACHE: dict = {}


def solver_for(method: Method):
    s = _SOLVER_CACHE.get(method.solver)
    if s is None:
        s = _SOLVER_CACHE[method.solver] = get_solver(method.solver)
    return s


def settings_for(state: AppState, method: Method) -> IKSettings:
    base = state.settings if state.settings is not None else IKSettings()
    return replace(base, **dict(method.overrides)) if method.overrides else base


_PROBLEMS: dict = {}


def problem_for(state: AppState, method: Method) -> IKProblem | None:
    """The compiled problem for the app's goals (None without goals). Compiled once per
    (skeleton, goal bones, settings); new targets reuse it through ``with_targets``."""
    if not state.goals:
        return None
    settings = settings_for(state, method)
    key = (id(state.skeleton), tuple((g.bone, g.pinned, g.weight) for g in state.goals), settings)
    targets = np.array([g.target for g in state.goals], dtype=float)
    hit = _PROBLEMS.get(key)
    if hit is not None:
        if np.array_equal(hit.targets, targets):
            return hit
        p = hit.with_targets(targets)
    else:
        goals = list(state.goals)
        p = IKProblem.build(state.skeleton, goals, settings)
        if len(_PROBLEMS) > 32:
            _PROBLEMS.clear()
    _PROBLEMS[key] = p
    return p


def _stats(res, prev_total: int = 0) -> SolveStats:
    st = getattr(res, "state", None)
    total = int(getattr(st, "total_iterations", prev_total + res.iterations))
    reason = getattr(res.reason, "value", str(res.reason))
    return SolveStats(res.solver, int(res.iterations), total, float(res.error), reason, float(res.time_ms),
                      bool(res.converged), tuple(float(h) for h in res.history))


CHUNK = 1  # iterations per step() call inside the converge-mode time budget


def _run_one(state: AppState, method: Method, pose, prev_state, *, budget_ms: float | None = None):
    """One frame of solving for ``method`` from ``pose``; returns the result.

    Incremental mode: ``iterations_per_frame`` steps, continuing ``prev_state``. Converge
    mode: steps of :data:`CHUNK` iterations until the solve stops or ``budget_ms`` (default
    ``state.budget_ms``) is spent; an unfinished solve continues next frame from its state
    (``max_iterations`` still caps the whole solve). The history and iteration counts are
    those of the whole solve."""
    problem = problem_for(state, method)
    solver = solver_for(method)
    cont = prev_state if (prev_state is not None and getattr(prev_state, "problem", None) is problem) else None
    if state.mode is Mode.INCREMENTAL:
        return solver.step(problem, pose, iterations=max(1, int(state.iterations_per_frame)), state=cont)
    budget = state.budget_ms if budget_ms is None else budget_ms
    t0 = time.perf_counter()
    res = solver.step(problem, pose, iterations=CHUNK, state=cont)
    n = res.iterations
    while not res.done and (time.perf_counter() - t0) * 1e3 < budget:
        res = solver.step(problem, res.pose, iterations=CHUNK, state=res.state)
        n += res.iterations
    return replace_result(res, iterations=n, time_ms=(time.perf_counter() - t0) * 1e3)


def replace_result(res, **kw):
    from dataclasses import replace as _r

    return _r(res, **kw)


def advance(state: AppState, now: float = 0.0, *, budget_ms: float | None = None) -> bool:
    """Run the solver(s) for this frame if a goal changed. Returns True if a pose changed.

    ``budget_ms`` overrides ``state.budget_ms`` for converge mode; while recording the app
    passes ``inf`` so each frame's work is set by iterations, not by machine speed."""
    if not warmup.ready():
        return False  # the kernels are still compiling (first run): solve once they are ready
    if state.compare.enabled:
        return _advance_compare(state, now, budget_ms=budget_ms)
    if not state.solve_pending or not state.goals:
        state.solve_pending = False
        state.resolve_before = None  # the change moved nothing: no undo step
        return False
    try:
        method = get_method(state.method)
        res = _run_one(state, method, state.pose, state.solver_state, budget_ms=budget_ms)
    except IkposeError as exc:
        state.solve_pending = False
        state.error(f"solver: {exc}", now)
        return False
    before = state.resolve_before
    if before is not None and not np.array_equal(res.pose.dofs, before.pose.dofs):
        state.history.push(before)  # the re-solve after a solver / settings change moved the pose
        state.resolve_before = None
    state.pose = res.pose
    state.solver_state = res.state
    state.stats = _stats(res, state.stats.total_iterations)
    if res.done:
        state.solve_pending = False  # a new target (cursor position) sets it again
    state.touch()
    return True


def _advance_compare(state: AppState, now: float, *, budget_ms: float | None = None) -> bool:
    c = state.compare
    if not c.runs or not state.goals:
        state.solve_pending = False
        return False
    if not state.solve_pending and all(r.done for r in c.runs):
        return False
    changed = False
    # every run chases the target from its own pose (continuing its solve while the target
    # stays put); a race from the common start is compare_restart (called when a drag ends)
    budget = max(state.budget_ms, 8.0) / len(c.runs) if budget_ms is None else budget_ms
    for r in c.runs:
        if r.done and not state.solve_pending:
            continue
        try:
            m = get_method(r.method)
            res = _run_one(state, m, r.pose, r.state, budget_ms=budget)
        except IkposeError as exc:
            state.error(f"compare ({r.method}): {exc}", now)
            r.done = True
            continue
        r.pose, r.state = res.pose, res.state
        r.stats = _stats(res, r.stats.total_iterations)
        r.done = bool(res.done)
        changed = True
    state.pose = c.runs[0].pose.copy()
    state.stats = c.runs[0].stats
    state.solve_pending = not all(r.done for r in c.runs)
    if changed:
        state.touch()
    return changed


def show_frames(state: AppState, shown) -> None:
    """Put the poses of a "solve and record" frame (one per method, see
    :class:`ikpose.app.recording.SolveFrame`) into the view(s) instead of solving."""
    c = state.compare
    runs = c.runs if c.enabled and len(c.runs) == len(shown) else None
    for i, f in enumerate(shown):
        stats = SolveStats(f.key, int(f.iterations), int(f.iterations), float(f.error), f.reason, math.nan,
                           f.reason == "converged", tuple(f.history))
        if runs is not None:
            runs[i].pose, runs[i].stats, runs[i].state, runs[i].done = f.pose.copy(), stats, None, f.done
        if i == 0:
            state.pose, state.stats = f.pose.copy(), stats
    state.solve_pending = False
    state.solver_state = None
    state.touch()

"""The one small interface every IK method implements: a name, the goal kinds it supports,
and the compiled kernel that iterates it. The loop, the stopping rules and the result live
in :mod:`ikpose.solvers.kernels.run`, once; this class validates, calls it and builds the
:class:`~ikpose.solvers.result.SolveResult`."""

from __future__ import annotations

import time
from typing import ClassVar

import numpy as np

from ikpose.core.skeleton import Pose
from ikpose.errors import IKInputError
from ikpose.solvers.aot import entry
from ikpose.solvers.goals import Aim, Orientation, Pole, Position, Posture, Prior
from ikpose.solvers.kernels import layout as L
from ikpose.solvers.problem import IKProblem, JacobianKind
from ikpose.solvers.result import SolveResult, SolveState, StopReason

_REASONS = {L.R_RUNNING: StopReason.RUNNING, L.R_CONVERGED: StopReason.CONVERGED,
            L.R_MAX_ITERATIONS: StopReason.MAX_ITERATIONS, L.R_STALLED: StopReason.STALLED,
            L.R_UNREACHABLE: StopReason.UNREACHABLE}


def _start_state(problem: IKProblem, pose: Pose) -> np.ndarray:
    """``q = [dofs, root translation]`` of the start pose (the kernel checks and clamps it)."""
    dofs, root = pose.dofs, pose.root_translation
    nd = problem.skeleton.n_dofs
    if getattr(dofs, "shape", None) != (nd,) or getattr(root, "shape", None) != (3,):
        return problem.state(pose)  # converts, or names the bad shapes
    q = np.empty(nd + 3)  # (np.concatenate and a cast: twice the time)
    q[:nd] = dofs
    q[nd:] = root
    return q


def _result(**fields) -> SolveResult:
    """A :class:`SolveResult` of every field, without the frozen dataclass's ``__init__``
    (ten ``object.__setattr__`` calls: 3.3 us of a 40 us solve); the same object."""
    res = object.__new__(SolveResult)
    res.__dict__.update(fields)
    return res


class Solver:
    """An IK method: ``name`` (registry key), ``method`` (the kernel's method id),
    ``supports`` (the goal-term classes it can solve; others are refused with a clear
    error, never ignored), ``jacobian`` (a fixed Jacobian kind, or None: the problem's).

    :meth:`solve` iterates until a stop rule fires; :meth:`step` does at most N iterations
    and continues exactly where the previous call stopped (pass its ``state``), so repeated
    ``step`` calls give the same poses as one ``solve``. A solver never raises because it
    did not converge.
    """

    name: ClassVar[str] = ""
    method: ClassVar[int] = L.M_DLS
    supports: ClassVar[tuple] = (Position, Orientation, Aim, Pole, Posture, Prior)
    label: ClassVar[str] = ""

    def __init__(self, *, jacobian: str | None = None):
        self.jacobian = None if jacobian is None else JacobianKind(jacobian)

    # -- public ---------------------------------------------------------------------------
    def solve(self, problem: IKProblem, pose: Pose, *, state: SolveState | None = None) -> SolveResult:
        """Iterate until a stop rule fires (never raises for non-convergence)."""
        return self._run(problem, pose, problem.settings.max_iterations, state)

    def step(
        self, problem: IKProblem, pose: Pose, *, iterations: int = 1, state: SolveState | None = None
    ) -> SolveResult:
        """At most ``iterations`` iterations (the GUI's incremental mode). ``reason`` is
        ``RUNNING`` while no stop rule has fired."""
        if not isinstance(iterations, (int, np.integer)) or iterations < 1:
            raise IKInputError(f"step: iterations must be an integer >= 1, not {iterations!r}")
        return self._run(problem, pose, int(iterations), state)

    def check(self, problem: IKProblem) -> None:
        """IKInputError if the problem has a goal kind this method cannot solve."""
        for g in problem.goals:
            if not isinstance(g, self.supports):
                kinds = ", ".join(sorted({c.__name__.lower() for c in self.supports}))
                raise IKInputError(f"the {self.name} solver cannot solve {type(g).__name__.lower()} goals "
                                   f"(it supports {kinds}); use dls, sdls or a jacobian method")

    def config(self, problem: IKProblem) -> np.ndarray:
        """The kernels' settings vector of this method for ``problem``."""
        cfg = problem.cfg.copy()
        cfg[L.C_METHOD] = self.method
        if self.jacobian is not None:
            cfg[L.C_NUMERIC] = 1.0 if self.jacobian is JacobianKind.NUMERIC else 0.0
        return cfg

    def prepared(self, problem: IKProblem) -> np.ndarray:
        """:meth:`check` and :meth:`config` once per compiled problem (shared by its
        ``with_targets`` copies: the goal kinds and settings are the same); the settings vector."""
        done = problem.memo("solvers", dict)
        key = (type(self), self.method, self.jacobian)
        hit = done.get(key)
        if hit is None or hit[0] is not problem.cfg:  # (a problem copied with other settings: anew)
            self.check(problem)
            hit = done[key] = (problem.cfg, self.config(problem))
        return hit[1]

    # -- the call into the kernel ---------------------------------------------------------
    def _run(self, problem: IKProblem, pose: Pose, budget: int, state: SolveState | None) -> SolveResult:
        t0 = time.perf_counter()
        run = entry("run")  # compiled ahead of time if built, else the JIT's
        cfg = self.prepared(problem)
        q = _start_state(problem, pose)
        model = problem.model
        errs = np.empty(model.n_terms)
        hist = np.empty(budget + 1)
        # the state to go on from: ``state`` when it is this solver's on this problem
        prev = state if state is not None and state.problem is problem and state.solver == self.name else None
        if prev is not None:
            st = prev.kernel.copy()
            best = prev.best.copy()
            p_ref = prev.p_ref if prev.p_ref is not None else model.p_ref
        else:
            st = np.zeros(L.N_ST)
            best = q.copy()
            p_ref = model.posture_ref(q) if problem.posture_follows_start else model.p_ref
        done = run(model.ib, model.fb, model.t_f, p_ref, cfg, st, q, best, budget, hist, errs)
        if done < 0:
            raise IKInputError("the start pose has NaN or infinite values")
        if prev is not None:
            history = list(prev.history)
            history.extend(hist[1:done + 1].tolist())
            if done and st[L.S_REASON] != L.R_RUNNING:
                history[-1] = float(hist[done])
        else:
            history = hist[:done + 1].tolist()
        error = float(hist[done])
        reason = _REASONS[int(st[L.S_REASON])]
        nd = problem.skeleton.n_dofs
        return _result(
            pose=Pose(q[nd:].copy(), q[:nd].copy()),
            converged=reason is StopReason.CONVERGED or error <= problem.tolerance,
            iterations=done,
            errors=errs,
            error=error,
            history=tuple(history),
            reason=reason,
            time_ms=(time.perf_counter() - t0) * 1e3,
            solver=self.name,
            state=SolveState(problem, self.name, q, history, int(st[L.S_TOTAL]), st, best,
                             p_ref if p_ref is not model.p_ref else None),
        )

"""The one small interface every IK method implements, and the stopping logic they share."""

from __future__ import annotations

import math
import time
from abc import ABC, abstractmethod
from typing import ClassVar

import numpy as np

from ikpose.core.skeleton import Pose
from ikpose.solvers.problem import IKProblem
from ikpose.solvers.result import SolveResult, SolveState, StopReason


class Solver(ABC):
    """An IK method. Subclasses implement :meth:`iterate` (one iteration) and optionally
    :meth:`start`; the loop, the stopping rules and the result live here, once.

    Stopping (checked after every iteration, in this order):

    - ``CONVERGED``: every goal's distance <= ``problem.tolerance``;
    - ``MAX_ITERATIONS``: ``settings.max_iterations`` iterations in total;
    - ``STALLED``: the weighted squared error (the quantity every method minimises, so with
      pins a solve goes on while they still settle) has not dropped by more than
      ``settings.stall_rtol`` (relative) over the last ``settings.stall_window`` iterations.

    Singular poses: when an iteration makes no progress at all although the targets are
    within reach (a fully stretched limb with its target on the limb's line: every joint
    axis is perpendicular to the error, so every method's step is zero), the pose is nudged
    by a small deterministic amount (:meth:`IKProblem.nudged`: 0.1 rad toward the middle of
    each joint's range, so knees and elbows bend the way they can) and solving goes on at
    once, at most ``MAX_NUDGES`` times per solve.

    Any stop other than ``CONVERGED`` is reported as ``UNREACHABLE`` instead when a target is
    farther from its chain's root joint than the chain is long
    (:meth:`IKProblem.out_of_reach`), or, for a stall, when the pose is a stationary point of
    the weighted squared error (:meth:`IKProblem.stationary`: fully stretched toward a far
    target, blocked by pins or joint limits).
    """

    name: ClassVar[str] = ""
    MAX_NUDGES: ClassVar[int] = 3

    def start(self, problem: IKProblem, q: np.ndarray) -> dict:
        """Method state for a new solve (e.g. the DLS damping)."""
        return {}

    @abstractmethod
    def iterate(self, problem: IKProblem, q: np.ndarray, state: dict) -> tuple[np.ndarray, np.ndarray]:
        """One iteration from state vector ``q (n_dofs + 3,)``: returns the new ``q`` (within
        the limits of the unknowns) and its effector positions ``(n_goals, 3)``."""

    # -- public ---------------------------------------------------------------------------
    def solve(self, problem: IKProblem, pose: Pose, *, state: SolveState | None = None) -> SolveResult:
        """Iterate until a stop rule fires (never raises for non-convergence)."""
        return self._run(problem, pose, problem.settings.max_iterations, state)

    def step(self, problem: IKProblem, pose: Pose, *, iterations: int = 1, state: SolveState | None = None) -> SolveResult:
        """At most ``iterations`` iterations (the GUI's incremental mode). Pass the previous
        result's ``state`` to continue that solve exactly (damping, history, iteration count):
        repeated ``step`` calls then give the same poses as one ``solve``. ``reason`` is
        ``RUNNING`` while no stop rule has fired."""
        if iterations < 1:
            from ikpose.errors import IKInputError

            raise IKInputError(f"step: iterations must be >= 1, not {iterations}")
        return self._run(problem, pose, iterations, state)

    # -- shared loop ----------------------------------------------------------------------
    def _run(self, problem: IKProblem, pose: Pose, budget: int, state: SolveState | None) -> SolveResult:
        t0 = time.perf_counter()
        settings = problem.settings
        tol = problem.tolerance
        q = problem.state(pose)
        cont = state is not None and state.problem is problem and state.solver == self.name
        if cont:
            history = list(state.history)
            total = state.total_iterations
            mstate = state.method
            restarts, since, best, nudges = state.restarts, state.since, state.best, state.nudges
            d = problem.distances(q)
            objective = list(state.objective)
            reason = state.reason
        else:
            d = problem.distances(q)
            history = [float(d.max())]
            objective = [float(problem.weights @ (d * d))]
            total = 0
            mstate = self.start(problem, q)
            restarts, since, best, nudges = 0, 0, None, 0
            reason = StopReason.CONVERGED if d.max() <= tol else StopReason.RUNNING
        n = 0
        window = settings.stall_window
        final = reason is not StopReason.RUNNING
        while reason is StopReason.RUNNING and n < budget:
            q_new, E = self.iterate(problem, q, mstate)
            n += 1
            total += 1
            diff = problem.targets - E
            d_new = np.sqrt(np.sum(diff * diff, axis=-1))
            err = float(d_new.max())
            if not math.isfinite(err):
                reason = StopReason.STALLED  # numerical failure: keep the last good pose
                history.append(history[-1])
                objective.append(objective[-1])
                continue
            obj = float(problem.weights @ (d_new * d_new))
            stuck = obj >= objective[-1] * (1.0 - 1e-9)
            q, d = q_new, d_new
            history.append(err)
            objective.append(obj)
            if err <= tol:
                reason = StopReason.CONVERGED
            elif total >= settings.max_iterations:
                reason = StopReason.MAX_ITERATIONS
            elif (stuck and nudges < self.MAX_NUDGES and not np.any(problem.out_of_reach(q) & (d > tol))
                  and problem.stationary(q)):
                nudges += 1  # a singular pose: every step is zero; move off it and go on
                q = problem.nudged(q, nudges)
                mstate = self.start(problem, q)
                d = problem.distances(q)
                since = len(history)
            elif len(objective) - since > window and objective[-1] > objective[-1 - window] * (1.0 - settings.stall_rtol):
                if restarts < settings.restarts and not np.any(problem.out_of_reach(q) & (d > tol)):
                    if best is None or err < float(best[1].max()):
                        best = (q, d)
                    restarts += 1
                    q = problem.perturbed(q, restarts)
                    mstate = self.start(problem, q)
                    d = problem.distances(q)
                    since = len(history)
                    continue
                reason = StopReason.STALLED
        if reason is not StopReason.RUNNING and best is not None and float(best[1].max()) < float(d.max()):
            q, d = best
            history[-1] = float(d.max())  # the returned pose's error
        if not final and reason in (StopReason.STALLED, StopReason.MAX_ITERATIONS):
            far = problem.out_of_reach(q) & (d > tol)
            if np.any(far) or (reason is StopReason.STALLED and problem.stationary(q)):
                reason = StopReason.UNREACHABLE
        new_state = SolveState(problem, self.name, q, history, total, mstate, reason, restarts, since, best, nudges,
                               objective)
        return SolveResult(
            pose=problem.pose(q),
            converged=bool(d.max() <= tol),
            iterations=n,
            errors=np.array(d),
            error=float(d.max()),
            history=tuple(history),
            reason=reason,
            time_ms=(time.perf_counter() - t0) * 1e3,
            solver=self.name,
            state=new_state,
        )


# -- helpers shared by the Jacobian methods ------------------------------------------------
def clamp_residual(r: np.ndarray, max_delta: float) -> np.ndarray:
    """Buss & Kim: shorten each goal's error vector ``(..., g, 3)`` to at most ``max_delta``."""
    n = np.sqrt(np.sum(r * r, axis=-1, keepdims=True))
    return r * np.minimum(1.0, max_delta / np.maximum(n, 1e-300))

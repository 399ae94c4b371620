"""``two-bone``: the analytic limb solver (Maya's ik2Bsolver / rotate-plane idea).

For each leg or arm with a position goal (:func:`ikpose.core.limbs.limb_segments`: thigh
and shin, upper arm and forearm), the middle joint's angle from the law of cosines, the swivel
from the limb's pole (else the knee keeps its side), both mapped onto the ASF dofs of the two
joints in their axis orders within their limits (:mod:`ikpose.solvers.two_bone_geometry`).
An orientation goal on the ankle or wrist (or a bone below) sets that joint's dofs, the limb
aiming the joint at the target moved back by the turned offset. Several goals on different
limbs (a hand and both feet pinned) are independent two-bone solves.

- **What it moves**: the upper, lower and (with an orientation goal) end joints' rotation
  dofs of the limbs that have a goal, nothing else. The root (its translation and its
  rotation), the spine and the clavicles are left where they are, whatever the settings
  ask (a problem with a free root is solved as if the root were fixed).
- **What it refuses** (:class:`~ikpose.errors.IKInputError`, from :meth:`check`): a goal on
  a bone that is not at or below a knee or elbow of a leg or an arm (the spine, the head,
  the root, an upper arm), a chain that does not reach the hip or shoulder, two position
  goals on one limb, an orientation or pole without a position goal on its limb, aim goals.
- **Posture** terms are accepted and have no effect (the closed form moves only what the
  goals need).
- **Polish**: where the closed form is not exact (a two-dof lower joint, an ankle's two dofs
  against a full orientation, a limit that clamps), a few damped-least-squares steps on the
  same goals restricted to the limbs' dofs follow, kept if they get nearer.
- **Result**: a normal :class:`~ikpose.solvers.result.SolveResult`: ``iterations`` is 1 (the
  closed-form placement) plus the polish steps, ``history`` the error at the start, after the
  placement and after each polish step; ``reason`` ``converged``, ``unreachable`` (a target
  out of the limb's reach within its limits: the limb ends pointing at it, as far as it
  goes) or ``stalled``.
- :meth:`step` gives the whole answer in one step (there is nothing to show in between);
  continuing from its state solves again from the pose given, which changes nothing.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.solvers.base import Solver
from ikpose.solvers.goals import Orientation, Pole, Position, Posture
from ikpose.solvers.jacobian import DLSSolver
from ikpose.solvers.problem import IKProblem
from ikpose.solvers.result import SolveResult, SolveState, StopReason
from ikpose.solvers.two_bone_geometry import solve_limb
from ikpose.solvers.two_bone_plan import plan

#: the most damped-least-squares steps of the polish
POLISH_STEPS = 20


class TwoBoneSolver(Solver):
    """The closed-form limb solver (see the module docstring)."""

    name = "two-bone"
    method = -1
    supports = (Position, Orientation, Pole, Posture)
    #: no kernel iteration: :func:`ikpose.solvers.solve_batch` solves item by item
    closed_form = True

    def check(self, problem: IKProblem) -> None:
        super().check(problem)
        _plan(problem)

    def _run(self, problem: IKProblem, pose, budget: int, state: SolveState | None) -> SolveResult:
        t0 = time.perf_counter()
        self.check(problem)
        plans = _plan(problem)
        q = problem.state(pose)
        model = problem.model
        start_err = _error(problem, model.errors(q))
        skel = problem.skeleton
        fk = forward_kinematics(skel, problem.pose(q))
        tol = problem.tolerance
        terms = problem.terms
        short = False
        for lp in plans:
            target = np.asarray(terms[lp.goal].target, dtype=float)
            pole = np.asarray(terms[lp.pole].point, dtype=float) - fk.starts[lp.upper.bone] if lp.pole >= 0 else None
            rot = np.asarray(terms[lp.orient].rotation, dtype=float) if lp.orient >= 0 else None
            short |= solve_limb(skel, fk, lp, q, target, pole, rot, tol)
        errs = model.errors(q)
        error = _error(problem, errs)
        history = [start_err, error]
        polished = 0
        reason = StopReason.CONVERGED if error <= tol else StopReason.UNREACHABLE if short else StopReason.STALLED
        if error > tol and budget > 1:
            res = DLSSolver().solve(_polish_problem(problem, plans), problem.pose(q))
            if res.error < error:
                q = np.concatenate([res.pose.dofs, res.pose.root_translation])
                errs, error = res.errors, res.error
                polished = res.iterations
                history.extend(res.history[1:])
                if error <= tol:
                    reason = StopReason.CONVERGED
                elif not short:
                    reason = StopReason.UNREACHABLE if res.reason is StopReason.UNREACHABLE else StopReason.STALLED
        if state is not None and state.problem is problem and state.solver == self.name:
            history = list(state.history) + history[1:]
        new_state = SolveState(problem, self.name, q, history, len(history) - 1)
        return SolveResult(pose=problem.pose(q), converged=error <= tol, iterations=1 + polished,
                           errors=np.asarray(errs, dtype=float), error=float(error), history=tuple(history),
                           reason=reason, time_ms=(time.perf_counter() - t0) * 1e3, solver=self.name,
                           state=new_state)


def _plan(problem: IKProblem):
    return problem.memo("two-bone", lambda: plan(problem))


def _error(problem: IKProblem, errs: np.ndarray) -> float:
    """The largest hard term's error in units of the position tolerance (as the kernels do)."""
    scale = problem.tolerance / problem.settings.angle_tolerance
    out = 0.0
    for g, e in zip(problem.terms, errs, strict=False):
        if g.hard:
            out = max(out, float(e) * (scale if g.angular else 1.0))
    return out if math.isfinite(out) else math.inf


def _polish_problem(problem: IKProblem, plans) -> IKProblem:
    """The same goals (posture left out) with every dof but the limbs' locked, the root fixed
    and a short step budget; compiled once per problem, its targets refreshed per solve."""
    def build():
        skel = problem.skeleton
        keep = set(int(d) for lp in plans for d in lp.dofs)
        locked = tuple(d for d in range(skel.n_dofs) if d not in keep)
        settings = replace(problem.settings, locked=locked, root_translation=False, root_rotation=False,
                           max_iterations=POLISH_STEPS, restarts=0)
        return IKProblem.build(skel, problem.terms, settings)

    sub = problem.memo("two-bone-polish", build)
    return sub if sub.terms is problem.terms else sub.with_goals(problem.terms)

"""Inverse kinematics: goal terms, one compiled problem, one method per module behind one
small interface, and the kernels that run them.

Typical use (the GUI does this every frame of a drag)::

    from ikpose.solvers import Goal, IKSettings, IKProblem, get_solver, pin

    goals = [Goal("lhand", target), pin(skel, pose, "lfoot"), pin(skel, pose, "rfoot")]
    problem = IKProblem.build(skel, goals, IKSettings(chain_length=None))
    solver = get_solver("dls")              # or "ccd", "jacobian", "sdls", "fabrik", "two-bone"
    result = solver.solve(problem, pose)     # to convergence
    # or incrementally, one iteration per frame:
    result = solver.step(problem, pose)
    result = solver.step(problem, result.pose, state=result.state)
    problem = problem.with_targets(new_targets)   # a new drag position, same compilation

Methods are registered by name in :data:`SOLVERS` (:func:`register` adds one); the method
catalogue (:mod:`ikpose.solvers.methods`) names the choices users see.
"""

from __future__ import annotations

from ikpose.errors import IKInputError
from ikpose.solvers.base import Solver
from ikpose.solvers.batch import BatchResult, solve_batch
from ikpose.solvers.ccd import CCDSolver
from ikpose.solvers.fabrik import FABRIKSolver
from ikpose.solvers.goals import (
    PIN_WEIGHT,
    Aim,
    Goal,
    GoalTerm,
    Orientation,
    Pole,
    Position,
    Posture,
    Prior,
    hold_orientation,
    pin,
)
from ikpose.solvers.jacobian import DLSSolver, JacobianSolver, SDLSSolver, numeric_jacobian
from ikpose.solvers.methods import method_solver
from ikpose.solvers.problem import IKProblem, IKSettings, JacobianKind, make_problem
from ikpose.solvers.registry import SOLVERS, get_solver, register, solver_names
from ikpose.solvers.result import SolveResult, SolveState, StopReason
from ikpose.solvers.two_bone import TwoBoneSolver

for _cls in (CCDSolver, JacobianSolver, DLSSolver, SDLSSolver, FABRIKSolver, TwoBoneSolver):
    register(_cls)


def solve(
    skel, goals, pose=None, *, solver: str = "dls", settings: IKSettings | None = None, **overrides
) -> SolveResult:
    """One-shot convenience: build the problem and solve it from ``pose`` (default rest)."""
    problem = make_problem(skel, goals, settings, **overrides)
    return method_solver(solver).solve(problem, skel.rest_pose() if pose is None else pose)


__all__ = [
    "PIN_WEIGHT",
    "Aim",
    "BatchResult",
    "CCDSolver",
    "DLSSolver",
    "FABRIKSolver",
    "Goal",
    "GoalTerm",
    "IKInputError",
    "IKProblem",
    "IKSettings",
    "JacobianKind",
    "JacobianSolver",
    "Orientation",
    "Pole",
    "Position",
    "Posture",
    "Prior",
    "SDLSSolver",
    "SOLVERS",
    "Solver",
    "SolveResult",
    "SolveState",
    "StopReason",
    "TwoBoneSolver",
    "get_solver",
    "hold_orientation",
    "make_problem",
    "method_solver",
    "numeric_jacobian",
    "pin",
    "register",
    "solve",
    "solve_batch",
    "solver_names",
]

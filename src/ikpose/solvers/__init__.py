"""Inverse kinematics solvers: one module per method behind one small interface.

Typical use (the GUI does this every frame of a drag)::

    from ikpose.solvers import Goal, IKSettings, IKProblem, get_solver, pin

    goals = [Goal("lhand", target), pin(skel, pose, "lfoot"), pin(skel, pose, "rfoot")]
    problem = IKProblem.build(skel, goals, IKSettings(chain_length=None))
    solver = get_solver("dls")              # or "ccd", "jacobian"
    result = solver.solve(problem, pose)     # to convergence
    # or incrementally, one iteration per frame:
    result = solver.step(problem, pose)
    result = solver.step(problem, result.pose, state=result.state)
    problem = problem.with_targets(new_targets)   # a new drag position, same compilation

Methods are registered by name in :data:`SOLVERS` (:func:`register` adds one).
"""

from __future__ import annotations

from .base import Solver
from .batch import BatchResult, solve_batch
from .ccd import CCDSolver
from .dls import DLSSolver
from .jacobian import JacobianSolver, numeric_jacobian
from .problem import PIN_WEIGHT, Goal, IKInputError, IKProblem, IKSettings, JacobianKind, make_problem, pin, skeleton_height
from .result import SolveResult, SolveState, StopReason

#: registry: solver name -> class
SOLVERS: dict[str, type[Solver]] = {}


def register(cls: type[Solver]) -> type[Solver]:
    """Add a solver class to :data:`SOLVERS` under ``cls.name`` (usable as a decorator)."""
    if not cls.name:
        raise ValueError(f"{cls.__name__} has no name")
    SOLVERS[cls.name] = cls
    return cls


for _cls in (CCDSolver, JacobianSolver, DLSSolver):
    register(_cls)


def solver_names() -> list[str]:
    return list(SOLVERS)


def get_solver(name: str) -> Solver:
    """A solver instance by registry name; IKInputError listing the names if unknown."""
    try:
        return SOLVERS[name]()
    except KeyError:
        raise IKInputError(f"unknown solver {name!r}; choose from {', '.join(SOLVERS)}") from None


def solve(skel, goals, pose=None, *, solver: str = "dls", settings: IKSettings | None = None, **overrides) -> SolveResult:
    """One-shot convenience: build the problem and solve it from ``pose`` (default rest)."""
    problem = make_problem(skel, goals, settings, **overrides)
    return get_solver(solver).solve(problem, skel.rest_pose() if pose is None else pose)


__all__ = [
    "PIN_WEIGHT", "BatchResult", "CCDSolver", "DLSSolver", "Goal", "IKInputError", "IKProblem", "IKSettings", "JacobianKind",
    "JacobianSolver", "SOLVERS", "Solver", "SolveResult", "SolveState", "StopReason", "get_solver", "make_problem",
    "numeric_jacobian", "pin", "register", "skeleton_height", "solve", "solve_batch", "solver_names",
]

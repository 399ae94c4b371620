"""What a solve returns."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from ikpose.core.skeleton import Pose


class StopReason(str, Enum):
    """Why a solve (or a :meth:`~ikpose.solvers.base.Solver.step` call) stopped."""

    CONVERGED = "converged"  # every goal within the tolerance
    MAX_ITERATIONS = "max_iterations"  # the iteration cap was hit first
    STALLED = "stalled"  # the error stopped dropping, and the targets look reachable
    UNREACHABLE = "unreachable"  # a target is out of the chain's reach, or no move reduces the error
    RUNNING = "running"  # step(): the step budget ran out before any of the above


@dataclass
class SolveState:
    """Opaque carry-over between :meth:`Solver.step` calls (pass ``result.state`` back):
    the kernel's carried state (iterations, damping, nudges, restarts, objective history)
    and the best pose kept before a restart."""

    problem: object
    solver: str
    q: np.ndarray
    history: list
    total_iterations: int
    kernel: np.ndarray = field(default_factory=lambda: np.zeros(0))
    best: np.ndarray = field(default_factory=lambda: np.zeros(0))
    p_ref: np.ndarray | None = None  # this solve's posture reference (n,), if its own (not the problem's)

    @property
    def restarts(self) -> int:
        """Restarts from a perturbed pose so far."""
        from ikpose.solvers.kernels.layout import S_RESTARTS

        return int(self.kernel[S_RESTARTS]) if len(self.kernel) else 0

    @property
    def nudges(self) -> int:
        """Singular-pose nudges so far."""
        from ikpose.solvers.kernels.layout import S_NUDGES

        return int(self.kernel[S_NUDGES]) if len(self.kernel) else 0


@dataclass(frozen=True, eq=False)
class SolveResult:
    """The outcome of a solve. Never raised, always returned.

    ``pose``: the final pose (every dof within its limits when limits are on);
    ``converged``: every hard goal within its tolerance; ``iterations``: iterations done by
    this call; ``errors (n_terms,)``: each goal term's final error (distance for positions,
    radians for orientation, aim and pole goals), in the problem's term order;
    ``error``: the largest hard goal's error in units of the position tolerance (the
    distance for position goals; an angle scaled by ``tolerance / angle_tolerance``), the
    quantity compared with the tolerance;
    ``history``: ``error`` at the start and after every iteration, one entry per iteration
    (for plots; with ``step(..., state=...)`` it continues the earlier calls'; when a
    restart found a better pose than the last one, the last entry is the returned pose's); ``reason``: a
    :class:`StopReason`; ``time_ms``: wall time of this call; ``solver``: registry name;
    ``state``: pass back to ``step`` to continue exactly where this call stopped.
    """

    pose: Pose
    converged: bool
    iterations: int
    errors: np.ndarray
    error: float
    history: tuple
    reason: StopReason
    time_ms: float
    solver: str = ""
    state: SolveState | None = field(default=None, repr=False)

    @property
    def done(self) -> bool:
        """True when the solve stopped for good (anything but ``RUNNING``)."""
        return self.reason is not StopReason.RUNNING

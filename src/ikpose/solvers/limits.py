"""Joint limits for the Jacobian methods: clamp, and take saturated dofs out of the step.

After a step is computed, a free unknown that sits at a limit and whose step would push it
further out is frozen (its Jacobian column zeroed) and the step is computed again, once;
then the new values are clipped into ``[lower, upper]``. So no returned pose is ever out of
its limits, and a dof pressed against a limit does not soak up the step the others need.
"""

from __future__ import annotations

import numpy as np


def saturated(x: np.ndarray, dx: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """``(..., n)`` bool: unknowns at (or past) a limit that ``dx`` pushes outward."""
    return ((x + dx < lower) & (dx < 0)) | ((x + dx > upper) & (dx > 0))


def limited_step(step_fn, J: np.ndarray, r: np.ndarray, x: np.ndarray, lower, upper, *, enabled: bool = True):
    """``dx = step_fn(J, r)``; if some dofs at limits push outward, zero their columns and
    solve again. Returns ``dx`` (unclipped; the caller clips ``x + dx``)."""
    dx = step_fn(J, r)
    if enabled:
        at = ((x <= lower) & (dx < 0)) | ((x >= upper) & (dx > 0))
        if at.any():
            J = J * ~at
            dx = step_fn(J, r)
            dx[at] = 0.0
    return dx

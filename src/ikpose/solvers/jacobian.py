"""The Jacobian methods (see :mod:`ikpose.solvers.kernels.jacobian_step` for the iteration):

- ``jacobian``: ``delta_theta = -alpha J+ r``, ``J+`` a truncated SVD (singular values below
  ``svd_rcond * |J|_F`` dropped) with backtracking and a steepest-descent fallback; the
  Jacobian ``analytic`` (``a_i x (e - r_i)`` and the other terms' exact derivatives) or
  ``numeric`` (forward differences, FK evaluated again per unknown);
- ``dls``: damped least squares ``J^T (J J^T + lambda^2 I)^-1``, lambda adaptive
  (Levenberg-Marquardt) or fixed;
- ``sdls``: selectively damped least squares (Buss & Kim 2005), a damping per singular
  direction and a clamp on every joint's change.
"""

from __future__ import annotations

import numpy as np

from ikpose.solvers.base import Solver
from ikpose.solvers.kernels.layout import M_DLS, M_PINV, M_SDLS


class JacobianSolver(Solver):
    """Truncated-SVD pseudoinverse with backtracking."""

    name = "jacobian"
    method = M_PINV


class DLSSolver(Solver):
    name = "dls"
    method = M_DLS


class SDLSSolver(Solver):
    name = "sdls"
    method = M_SDLS


def numeric_jacobian(problem, q: np.ndarray, delta: float):
    """``(E (g, 3), J (m, n_unknowns))`` by forward differences: the position goals'
    effector points and the Jacobian of every term's (weighted) residual, per unit of
    ``unknowns / problem.unknown_scale``."""
    E = problem.model.positions(q)[problem.position_terms]
    return E, problem.model.numeric_jacobian(q, delta)

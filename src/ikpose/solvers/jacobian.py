"""Jacobian pseudoinverse (``jacobian``): ``delta_theta = alpha J+ delta_e``.

- Jacobian: ``analytic`` (columns ``a_i x (e - r_i)`` from :mod:`.kinematics`) or ``numeric``
  (forward differences: each unknown perturbed by ``fd_delta``, all ``k + 1`` poses in one
  batched FK call of the problem's kinematics model).
- ``J+`` by truncated SVD, computed from the small symmetric ``J J^T (3g x 3g)``:
  ``J J^T = U diag(sigma^2) U^T`` and ``J+ e = J^T U diag(1/sigma^2) U^T e`` over the singular
  values ``sigma_i > svd_rcond * sigma_max`` (default ``1e-3``); the rest are dropped. This
  is the same as the SVD pseudoinverse with that cutoff, at a 3g x 3g cost.
- ``delta_e`` per goal clamped to ``max_delta`` (Buss & Kim; default a quarter of the
  skeleton height); weights scale rows by ``sqrt(w)``; the step is scaled so no dof moves
  more than ``max_dtheta``; if the weighted squared error grew, the step is halved (up to 5
  times) so one bad linearisation near a singularity cannot throw the chain around.
- Limits: see :mod:`.limits`.
"""

from __future__ import annotations

import numpy as np

from .base import Solver, clamp_residual, weighted_sse
from .limits import limited_step
from .problem import IKProblem, JacobianKind


def numeric_jacobian(problem: IKProblem, q: np.ndarray, delta: float):
    """``(E (g, 3), J (3g, n_unknowns))`` by forward differences, one batched FK call."""
    unk = problem.unknowns
    n = len(unk)
    Q = np.repeat(q[None], n + 1, axis=0)
    Q[np.arange(1, n + 1), unk] += delta
    P = problem.model.positions(Q)  # (n+1, g, 3)
    J = (P[1:] - P[0]).reshape(n, -1).T / delta
    return P[0], J


def pinv_apply(J: np.ndarray, r: np.ndarray, rcond: float) -> np.ndarray:
    """Truncated-SVD ``J+ r`` via eigh of ``J J^T``."""
    w, U = np.linalg.eigh(J @ J.T)
    cut = (rcond * rcond) * w[-1]
    inv = np.where(w > max(cut, 1e-300), 1.0 / np.where(w > 0, w, 1.0), 0.0)
    return J.T @ (U @ (inv * (U.T @ r)))


class JacobianSolver(Solver):
    name = "jacobian"

    def start(self, problem, q):
        s = problem.settings
        return {
            "max_delta": s.max_delta if s.max_delta is not None else 0.25 * problem.height,
            "kind": JacobianKind(s.jacobian),
        }

    def _jacobian(self, problem, q, st):
        if st["kind"] is JacobianKind.NUMERIC:
            return numeric_jacobian(problem, q, problem.settings.fd_delta)
        return problem.model.jacobian(q)

    def _direction(self, problem, st):
        rcond = problem.settings.svd_rcond
        return lambda J, r: pinv_apply(J, r, rcond)

    def iterate(self, problem, q, st):
        s = problem.settings
        E, J = self._jacobian(problem, q, st)
        r = clamp_residual(problem.targets - E, st["max_delta"])
        sw = problem._cache.get("sw")
        if sw is None:
            sw = problem._cache["sw"] = np.repeat(np.sqrt(problem.weights), 3)
        Jw = J * sw[:, None]
        rw = r.reshape(-1) * sw
        unk = problem.unknowns
        x = q[unk]
        dx = limited_step(self._direction(problem, st), Jw, rw, x, problem.lower, problem.upper, enabled=s.limits)
        return self._apply(problem, q, E, x, dx, st)

    def _apply(self, problem, q, E, x, dx, st):
        s = problem.settings
        dx = dx * s.step
        if s.max_dtheta is not None:
            m = float(np.max(np.abs(dx))) if len(dx) else 0.0
            if m > s.max_dtheta:
                dx = dx * (s.max_dtheta / m)
        f0 = weighted_sse(problem, E)
        unk = problem.unknowns
        for _ in range(6):
            qn = q.copy()
            qn[unk] = np.clip(x + dx, problem.lower, problem.upper)
            En = problem.model.positions(qn)
            if weighted_sse(problem, En) <= f0:
                return qn, En
            dx = dx * 0.5
        return q, E



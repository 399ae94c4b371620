"""Damped least squares (``dls``): ``delta_theta = J^T (J J^T + lambda^2 I)^-1 delta_e``.

Lambda (a length, since J's entries are lengths per radian):

- ``damping=None`` (default): adaptive, Levenberg-Marquardt style. It starts at
  ``0.05 * height``; after a step that lowers the weighted squared error it is divided by 3
  (down to ``damping_min * height``, default ``1e-3 * height``), after a step that would
  raise it the step is rejected and lambda multiplied by 4 (up to 6 tries per iteration,
  up to ``1e3 * height``). So the error never grows from one iteration to the next, and near
  the target the method is close to Gauss-Newton (fast), while at a singularity (a fully
  stretched arm) lambda keeps the step bounded.
- ``damping=c``: fixed ``lambda = c * height``; a step that raises the error is halved
  instead (up to 6 times), so the error never grows either.

The system ``(J J^T + lambda^2 I)`` is 3g x 3g and solved with ``np.linalg.solve``.
``delta_e`` clamped per goal (Buss & Kim), weights, ``max_dtheta`` and limits as in
:mod:`.jacobian`.
"""

from __future__ import annotations

import numpy as np

from .base import clamp_residual, weighted_sse
from .jacobian import JacobianSolver
from .limits import limited_step


class DLSSolver(JacobianSolver):
    name = "dls"

    def start(self, problem, q):
        st = super().start(problem, q)
        s = problem.settings
        h = problem.height
        st["fixed"] = s.damping is not None
        st["lam"] = (s.damping if s.damping is not None else 0.05) * h
        st["lam_min"] = s.damping_min * h
        st["lam_max"] = 1e3 * h
        st["eye"] = np.eye(3 * problem.n_goals)
        return st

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
        f0 = weighted_sse(problem, E)
        eye = st["eye"]
        for _ in range(6):
            lam2 = st["lam"] ** 2

            def direction(Jm, rv):
                return Jm.T @ np.linalg.solve(Jm @ Jm.T + lam2 * eye, rv)

            dx = limited_step(direction, Jw, rw, x, problem.lower, problem.upper, enabled=s.limits) * s.step
            if s.max_dtheta is not None and len(dx):
                m = float(np.max(np.abs(dx)))
                if m > s.max_dtheta:
                    dx = dx * (s.max_dtheta / m)
            qn = q.copy()
            qn[unk] = np.clip(x + dx, problem.lower, problem.upper)
            En = problem.model.positions(qn)
            if weighted_sse(problem, En) <= f0:
                if not st["fixed"]:
                    st["lam"] = max(st["lam"] / 3.0, st["lam_min"])
                return qn, En
            if st["fixed"]:
                # halve the step instead of changing lambda
                for _ in range(5):
                    dx = dx * 0.5
                    qn[unk] = np.clip(x + dx, problem.lower, problem.upper)
                    En = problem.model.positions(qn)
                    if weighted_sse(problem, En) <= f0:
                        return qn, En
                return q, E
            st["lam"] = min(st["lam"] * 4.0, st["lam_max"])
        return q, E

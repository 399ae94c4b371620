"""Damped least squares (``dls``): ``delta_theta = J^T (J J^T + lambda^2 I)^-1 delta_e``.

Lambda (a length, since J's entries are lengths per radian):

- ``damping=None`` (default): adaptive, Levenberg-Marquardt style. It starts at
  ``0.05 * height``; after a step that lowers the weighted squared error it is divided by 3
  (down to ``damping_min * height``, default ``1e-3 * height``); a step that would raise it
  is rejected and lambda multiplied by 4 (up to 8 tries per iteration, at most
  ``1e3 * height``). So the error never grows from one iteration to the next; near the
  target the method is close to Gauss-Newton (fast), and at a singularity (a fully
  stretched arm) lambda keeps the step bounded.
- ``damping=c``: fixed ``lambda = c * height``; a step that raises the error is halved
  instead (up to 6 times), so the error never grows either.

The 3g x 3g system is solved directly (plain floats for one goal, ``np.linalg.solve``
otherwise). ``delta_e`` clamping (Buss & Kim), weights, ``max_dtheta`` and limits as in
:mod:`.jacobian`.
"""

from __future__ import annotations

from ikpose.solvers.jacobian import JacobianSolver, solve_spd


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
        return st

    def _direction(self, problem, J, r, st):
        A = J @ J.T
        A.flat[st["diag"]] += st["lam"] ** 2
        return J.T @ solve_spd(A, r)

    def _rejected(self, problem, st, tries):
        if st["fixed"]:
            st["scale"] = st.get("scale", 1.0) * 0.5
            return tries < 6
        st["lam"] = min(st["lam"] * 4.0, st["lam_max"])
        return tries < 8

    def _accepted(self, problem, st):
        st["scale"] = 1.0
        if not st["fixed"]:
            st["lam"] = max(st["lam"] / 3.0, st["lam_min"])

"""Jacobian pseudoinverse (``jacobian``): ``delta_theta = alpha J+ delta_e``.

- Jacobian: ``analytic`` (columns ``a_i x (e - r_i)`` from :mod:`.kinematics`) or ``numeric``
  (forward differences: each unknown perturbed by ``fd_delta``, all ``k + 1`` poses in one
  batched FK call of the problem's kinematics model).
- ``J+`` by truncated SVD, computed from the small symmetric ``J J^T (3g x 3g)``:
  ``J J^T = U diag(sigma^2) U^T`` and ``J+ e = J^T U diag(1/sigma^2) U^T e`` over the singular
  values ``sigma_i > svd_rcond * |J|_F`` (default ``1e-3``; the Frobenius norm of the
  iteration's full Jacobian, an upper bound of ``sigma_max`` that costs nothing); the rest
  are dropped. This is the SVD pseudoinverse with that cutoff, at a 3g x 3g cost. The same
  cutoff is kept when dofs at their limits are taken out and the step is solved again, so
  the reduced system cannot turn a weak column (a wrist twist about an almost straight
  hand) into a huge step.
- ``delta_e`` per goal clamped to ``max_delta`` (Buss & Kim; default a quarter of the
  skeleton height); weights scale rows by ``sqrt(w)``; the step is scaled so no dof moves
  more than ``max_dtheta``; if the weighted squared error grew, the step is halved (up to 5
  times) so one bad linearisation near a singularity cannot throw the chain around; if no
  length works, the steepest-descent (Cauchy) step is tried the same way before the
  iteration gives up.
- Limits: see :mod:`.limits`.

Per iteration the Jacobian at the new pose is evaluated together with its effector
positions (one kinematics call), and kept for the next iteration.
"""

from __future__ import annotations

import math

import numpy as np

from ikpose.solvers.base import Solver
from ikpose.solvers.problem import IKProblem, JacobianKind


def numeric_jacobian(problem: IKProblem, q: np.ndarray, delta: float):
    """``(E (g, 3), J (3g, n_unknowns))`` by forward differences, one batched FK call.
    Columns are per unit of ``unknowns / problem.unknown_scale`` (as the analytic one)."""
    unk = problem.unknowns
    n = len(unk)
    Q = np.repeat(q[None], n + 1, axis=0)
    Q[np.arange(1, n + 1), unk] += delta * problem.unknown_scale
    P = problem.model.positions(Q)  # (n+1, g, 3)
    J = (P[1:] - P[0]).reshape(n, -1).T / delta
    return P[0], J


def pinv_apply(J: np.ndarray, r: np.ndarray, rcond: float, *, sigma2_max: float | None = None) -> np.ndarray:
    """Truncated-SVD ``J+ r`` via eigh of ``J J^T``: singular values below ``rcond`` times
    the largest (``sqrt(sigma2_max)`` when given: the full Jacobian's, so that a reduced
    Jacobian, with the dofs at their limits taken out, does not blow up its weak columns)."""
    w, U = np.linalg.eigh(J @ J.T)
    cut = (rcond * rcond) * (w[-1] if sigma2_max is None else max(sigma2_max, w[-1]))
    inv = np.where(w > max(cut, 1e-300), 1.0 / np.where(w > 0, w, 1.0), 0.0)
    return J.T @ (U @ (inv * (U.T @ r)))


def solve_spd(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A^-1 b`` for a small symmetric positive definite ``A``; 3x3 in plain floats."""
    if A.shape[0] != 3:
        return np.linalg.solve(A, b)
    (a, b1, c), (_, d, e), (_, _, f) = A.tolist()
    x, y, z = b.tolist()
    # cofactors of the symmetric matrix [[a b1 c] [b1 d e] [c e f]]
    c00 = d * f - e * e
    c01 = c * e - b1 * f
    c02 = b1 * e - c * d
    det = a * c00 + b1 * c01 + c * c02
    if not det > 1e-300 * (abs(a) + abs(d) + abs(f)) ** 3:
        return np.linalg.lstsq(A, b, rcond=None)[0]
    c11 = a * f - c * c
    c12 = b1 * c - a * e
    c22 = a * d - b1 * b1
    inv = 1.0 / det
    return np.array([(c00 * x + c01 * y + c02 * z) * inv, (c01 * x + c11 * y + c12 * z) * inv,
                     (c02 * x + c12 * y + c22 * z) * inv])


def _cauchy(problem, J, r, st) -> np.ndarray:
    """Steepest descent ``g = J^T r`` with the step length that minimises the linearised
    error along it: ``|g|^2 / |J g|^2``."""
    g = J.T @ r
    Jg = J @ g
    den = float(Jg @ Jg)
    return g * (float(g @ g) / den) if den > 0 else g * 0.0


class JacobianSolver(Solver):
    """Truncated-SVD pseudoinverse with backtracking (see the module docstring)."""

    name = "jacobian"

    def start(self, problem, q):
        s = problem.settings
        g = problem.n_goals
        sw = np.repeat(np.sqrt(problem.weights), 3)
        return {
            "max_delta": s.max_delta if s.max_delta is not None else 0.25 * problem.height,
            "kind": JacobianKind(s.jacobian),
            "sw": None if np.all(problem.weights == 1.0) else sw,
            "ev": None,  # (q, E, J) at the current pose
            "diag": np.arange(3 * g) * (3 * g + 1),
        }

    def _evaluate(self, problem, q, st):
        if st["kind"] is JacobianKind.NUMERIC:
            return numeric_jacobian(problem, q, problem.settings.fd_delta)
        return problem.model.jacobian(q)

    # hooks --------------------------------------------------------------------------------
    def _direction(self, problem, J, r, st):
        # the cutoff is relative to this iteration's full Jacobian (see pinv_apply)
        if st.get("sigma2_max") is None:
            st["sigma2_max"] = float(np.sum(J * J))  # >= sigma_max^2, cheap
        return pinv_apply(J, r, problem.settings.svd_rcond, sigma2_max=st["sigma2_max"])

    def _rejected(self, problem, st, tries) -> bool:
        """A step raised the error: adjust and return True to try again (else keep q)."""
        st["scale"] = st.get("scale", 1.0) * 0.5
        return tries < 6

    def _accepted(self, problem, st) -> None:
        st["scale"] = 1.0

    # one iteration ----------------------------------------------------------------------
    def iterate(self, problem, q, st):
        s = problem.settings
        ev = st["ev"]
        if ev is None or ev[0] is not q:
            E, J = self._evaluate(problem, q, st)
        else:
            _, E, J = ev
        T = problem.targets
        W = problem.weights
        diff = T - E
        d2 = np.sum(diff * diff, axis=-1)
        f0 = float(W @ d2)
        md = st["max_delta"]
        big = d2 > md * md
        r = diff * np.where(big, md / np.sqrt(np.where(big, d2, 1.0)), 1.0)[:, None] if big.any() else diff
        r = r.reshape(-1)
        sw = st["sw"]
        if sw is not None:
            J = J * sw[:, None]
            r = r * sw
        unk = problem.unknowns
        x = q[unk]
        lo, hi = problem.lower, problem.upper
        tries = 0
        st["scale"] = 1.0
        st["sigma2_max"] = None
        direction = self._direction
        while True:
            tries += 1
            dx = direction(problem, J, r, st)
            if s.limits:
                # clamping loop: dofs the step would push past a limit are set to that limit,
                # taken out of the Jacobian, and the rest of the step is solved again for the
                # error that remains (at most 4 rounds)
                fixed = None
                for _ in range(4):
                    xn = x + dx
                    viol = (xn < lo) | (xn > hi)
                    if fixed is not None:
                        viol &= ~fixed
                    if not viol.any():
                        break
                    fixed = viol if fixed is None else fixed | viol
                    dfix = np.where(fixed, np.minimum(np.maximum(xn, lo), hi) - x, 0.0)
                    dx = direction(problem, J * ~fixed, r - J @ dfix, st)
                    dx = np.where(fixed, dfix, dx)
            dx = dx * (s.step * st.get("scale", 1.0))
            if problem.model.root_translation:
                dx = dx * problem.unknown_scale  # the step was in t / translation_scale
            if s.max_dtheta is not None and len(dx):
                m = float(np.max(np.abs(dx), where=problem.angle_mask, initial=0.0))
                if m > s.max_dtheta:
                    dx = dx * (s.max_dtheta / m)
            qn = q.copy()
            qn[unk] = np.minimum(np.maximum(x + dx, lo), hi)
            En, Jn = self._evaluate(problem, qn, st)
            dn = T - En
            f1 = float(W @ np.sum(dn * dn, axis=-1))
            if f1 <= f0 and math.isfinite(f1):
                self._accepted(problem, st)
                st["ev"] = (qn, En, Jn)
                return qn, En
            if not self._rejected(problem, st, tries):
                if direction is not _cauchy:
                    # near a singularity the Gauss-Newton direction can fail at every step
                    # length tried; the steepest-descent (Cauchy) step always decreases the
                    # linearised error, so try that before giving up on this iteration
                    direction, tries = _cauchy, 0
                    st["scale"] = 1.0
                    continue
                st["ev"] = (q, E, J if sw is None else J / sw[:, None])
                return q, E

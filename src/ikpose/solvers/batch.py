"""Solve many independent targets at once (offline use): arrays with a leading batch axis.

The same iteration as :mod:`.dls` (adaptive lambda, monotone error) or :mod:`.jacobian`
(truncated SVD pseudoinverse with backtracking), vectorised over the batch: one batched
kinematics evaluation, one batched ``np.linalg.solve`` / ``eigh`` per iteration. Converged
items leave the working set, so the cost follows the items still running.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from ikpose.core.skeleton import Pose
from ikpose.errors import IKInputError
from ikpose.solvers.base import clamp_residual
from ikpose.solvers.problem import IKProblem


class BatchResult(NamedTuple):
    """``poses`` batched ``Pose`` (``(B, 3)``, ``(B, n_dofs)``), ``converged (B,)``,
    ``iterations (B,)``, ``errors (B, g)``, ``error (B,)`` (max over goals), ``time_ms`` (all)."""

    poses: Pose
    converged: np.ndarray
    iterations: np.ndarray
    errors: np.ndarray
    error: np.ndarray
    time_ms: float


def solve_batch(problem: IKProblem, targets, start: Pose | None = None, *, method: str = "dls") -> BatchResult:
    """Solve ``targets (B, g, 3)`` (or ``(B, 3)`` for one goal) from ``start`` (one pose or a
    batch of B; default the skeleton's rest pose) with ``method`` ``"dls"`` or ``"jacobian"``
    (analytic Jacobian). Settings (tolerance, cap, limits, damping, clamping) from the problem."""
    t0 = time.perf_counter()
    if method not in ("dls", "jacobian"):
        raise IKInputError(f"solve_batch: method must be 'dls' or 'jacobian', not {method!r}")
    g = problem.n_goals
    T = np.asarray(targets, dtype=float)
    if T.ndim == 2 and g == 1:
        T = T[:, None, :]
    if T.ndim != 3 or T.shape[1:] != (g, 3):
        raise IKInputError(f"solve_batch: targets must be (B, {g}, 3), got {T.shape}")
    if not np.all(np.isfinite(T)):
        raise IKInputError("solve_batch: targets contain NaN or inf")
    B = T.shape[0]
    start = problem.skeleton.rest_pose() if start is None else start
    q0 = problem.state(start)
    q = np.array(np.broadcast_to(q0, (B, q0.shape[-1])))
    s = problem.settings
    h = problem.height
    model = problem.model
    unk = problem.unknowns
    lo, hi = problem.lower, problem.upper
    sw = np.repeat(np.sqrt(problem.weights), 3)
    wts = problem.weights
    max_delta = s.max_delta if s.max_delta is not None else 0.25 * h
    eye = np.eye(3 * g)
    fixed = s.damping is not None
    lam = np.full(B, (s.damping if fixed else 0.05) * h)
    lam_min, lam_max = s.damping_min * h, 1e3 * h
    iters = np.zeros(B, dtype=np.int64)
    errors = np.zeros((B, g))
    done = np.zeros(B, dtype=bool)
    idx = np.arange(B)
    tol = problem.tolerance
    rcond2 = s.svd_rcond ** 2

    def direction(Jw, rw, lam2, ref):
        JJ = Jw @ np.swapaxes(Jw, -1, -2)
        if method == "dls":
            y = np.linalg.solve(JJ + lam2[:, None, None] * eye, rw[..., None])
            return (np.swapaxes(Jw, -1, -2) @ y)[..., 0]
        w, U = np.linalg.eigh(JJ)
        cut = rcond2 * ref[:, None]  # relative to the full Jacobian (see jacobian.pinv_apply)
        inv = np.where(w > np.maximum(cut, 1e-300), 1.0 / np.where(w > 0, w, 1.0), 0.0)
        y = U @ (inv * (np.swapaxes(U, -1, -2) @ rw[..., None])[..., 0])[..., None]
        return (np.swapaxes(Jw, -1, -2) @ y)[..., 0]

    for it in range(s.max_iterations + 1):
        qa = q[idx]
        Ta = T[idx]
        E, J = model.jacobian(qa)
        diff = Ta - E
        d = np.sqrt(np.sum(diff * diff, axis=-1))
        errors[idx] = d
        fin = d.max(axis=-1) <= tol
        if fin.any():
            done[idx[fin]] = True
            keep = ~fin
            idx, qa, Ta, E, J, diff = idx[keep], qa[keep], Ta[keep], E[keep], J[keep], diff[keep]
        if len(idx) == 0 or it == s.max_iterations:
            break
        iters[idx] += 1
        r = clamp_residual(diff, max_delta)
        Jw = J * sw[:, None]
        rw = r.reshape(len(idx), -1) * sw
        x = qa[:, unk]
        lam2 = lam[idx] ** 2
        ref = np.sum(Jw * Jw, axis=(-2, -1))
        dx = direction(Jw, rw, lam2, ref)
        if s.limits:
            at = ((x <= lo) & (dx < 0)) | ((x >= hi) & (dx > 0))
            if at.any():
                dx = direction(Jw * ~at[:, None, :], rw, lam2, ref)
                dx[at] = 0.0
        dx *= s.step
        if model.root_translation:
            dx *= problem.unknown_scale  # the step was in t / translation_scale
        if s.max_dtheta is not None and dx.shape[-1]:
            m = np.max(np.abs(dx), axis=-1, keepdims=True, where=problem.angle_mask, initial=0.0)
            dx *= np.minimum(1.0, s.max_dtheta / np.maximum(m, 1e-300))
        f0 = np.sum(wts * np.sum(diff * diff, axis=-1), axis=-1)
        qn = qa.copy()
        for _ in range(4 if (method == "jacobian" or fixed) else 1):
            qn[:, unk] = np.clip(x + dx, lo, hi)
            En = model.positions(qn)
            dn = Ta - En
            ok = np.sum(wts * np.sum(dn * dn, axis=-1), axis=-1) <= f0
            if ok.all() or method == "dls" and not fixed:
                break
            dx = np.where(ok[:, None], dx, 0.5 * dx)
        q[idx[ok]] = qn[ok]
        if method == "dls" and not fixed:
            lam[idx] = np.where(ok, np.maximum(lam[idx] / 3.0, lam_min), np.minimum(lam[idx] * 4.0, lam_max))
    err = errors.max(axis=-1)
    nd = problem.skeleton.n_dofs
    return BatchResult(Pose(q[:, nd:].copy(), q[:, :nd].copy()), done, iters, errors, err, (time.perf_counter() - t0) * 1e3)

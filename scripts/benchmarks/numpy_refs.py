"""Plain numpy references for the solver benchmark (helpers of ``scripts/bench_solvers.py``):
what a careful numpy implementation of the same chain does, so the compiled kernels are
measured against more than the peers.

The chain is the peers' serial revolute chain (:func:`bench_peers.serial_chain`: each dof a
joint with its pivot and axis at the zero pose, root first), its FK checked against
ikpose's before anything is timed.

* :class:`NumpyBatchDLS`: damped least squares for a whole batch in lock-step: every
  iteration one batched FK of the items not yet converged (joint by joint, each joint one
  BLAS product over the batch), their Jacobians ``(b, n, 3)``, the ``(b, 3, 3)`` systems
  ``J J^T + lambda^2 I`` solved in closed form over the batch; the step clamped into the
  limits, the damping adapted per item (shrunk after a step that lowers the error, raised
  and the step dropped after one that does not); the same tolerance and iteration cap (100)
  as ikpose's solve.
* :class:`NumpyCCD`: cyclic coordinate descent on one target with the same limits: a sweep
  from the effector's joint to the root, each joint turned to bring the end toward the
  target (the angle in the plane normal to its axis), clamped into its range.

Success is the final distance by ikpose's FK <= the chain's tolerance, as for the peers.
"""

from __future__ import annotations

import math

import numpy as np

from benchmarks.cases import Chain, Outcome, clock
from benchmarks.peers import FK_AGREEMENT, PeerUnavailable, SerialChain, fk_check, ikpose_end, serial_chain

MAX_ITERATIONS = 100


def _rotations(axis: np.ndarray, angles: np.ndarray) -> np.ndarray:
    """Rodrigues ``(B, 3, 3)`` for one unit axis ``(3,)`` and angles ``(B,)``."""
    x, y, z = axis
    c, s = np.cos(angles), np.sin(angles)
    t = 1.0 - c
    R = np.empty(angles.shape + (3, 3))
    R[..., 0, 0] = c + t * x * x
    R[..., 0, 1] = t * x * y - s * z
    R[..., 0, 2] = t * x * z + s * y
    R[..., 1, 0] = t * x * y + s * z
    R[..., 1, 1] = c + t * y * y
    R[..., 1, 2] = t * y * z - s * x
    R[..., 2, 0] = t * x * z - s * y
    R[..., 2, 1] = t * y * z + s * x
    R[..., 2, 2] = c + t * z * z
    return R


def chain_fk(sc: SerialChain, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Batched FK of the serial chain at ``Q (B, n)``: the end ``(B, 3)``, each joint's world
    axis and pivot ``(B, n, 3)``."""
    B, n = Q.shape
    R = np.broadcast_to(np.eye(3), (B, 3, 3)).copy()
    t = np.zeros((B, 3))
    axes = np.empty((B, n, 3))
    pivots = np.empty((B, n, 3))
    previous = np.zeros(3)
    unit = sc.axes / np.linalg.norm(sc.axes, axis=1)[:, None]
    for j in range(n):
        t = t + R @ (sc.pivots[j] - previous)
        pivots[:, j] = t
        axes[:, j] = R @ unit[j]
        R = R @ _rotations(unit[j], Q[:, j])
        previous = sc.pivots[j]
    return t + R @ (sc.tip - previous), axes, pivots


class _Reference:
    def __init__(self, chain: Chain):
        self.chain = chain
        self.sc = serial_chain(chain)
        self.q0 = np.asarray(chain.start.dofs, dtype=float)[self.sc.order]
        self.fk_max_diff = fk_check(chain, self.sc, lambda q: chain_fk(self.sc, q[None])[0][0])
        if not self.fk_max_diff <= FK_AGREEMENT * chain.tolerance:
            raise PeerUnavailable(f"the numpy chain's FK differs from ikpose's by {self.fk_max_diff:.3g}")

    def error(self, i: int, q: np.ndarray) -> float:
        return float(np.linalg.norm(ikpose_end(self.chain, self.sc, q) - self.chain.targets[i]))


def _frames(sc: SerialChain) -> tuple[np.ndarray, np.ndarray]:
    """Per joint ``j`` the constant columns ``C (n, 3, 8)`` that one product ``R @ C[j]``
    turns into everything FK needs from the frame ``R`` before the joint: the step to its
    pivot ``d_j``, its world axis ``R u_j``, and ``R K_j``, ``R K_j^2`` (``K_j`` the cross
    matrix of the unit axis, so that ``R G_j = R + sin R K_j + (1 - cos) R K_j^2``); and the
    step from the last pivot to the tip ``(3,)``."""
    n = len(sc.order)
    unit = sc.axes / np.linalg.norm(sc.axes, axis=1)[:, None]
    C = np.zeros((n, 3, 8))
    previous = np.zeros(3)
    for j in range(n):
        x, y, z = unit[j]
        K = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
        C[j, :, 0] = sc.pivots[j] - previous
        C[j, :, 1] = unit[j]
        C[j, :, 2:5] = K
        C[j, :, 5:8] = K @ K
        previous = sc.pivots[j]
    return C, sc.tip - previous


def batch_fk(C: np.ndarray, tip: np.ndarray, Q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The serial chain's FK for a batch in lock-step, struct of arrays with the batch last
    (every operation runs over contiguous rows of the batch): ``Q (n, B)`` -> the end
    ``(3, B)``, each joint's world axis and pivot ``(n, 3, B)``. Joint by joint, one BLAS
    product ``C[j]^T (8, 3) @ R[i] (3, B)`` per row ``i`` of the frame gives what that joint
    needs (:func:`_frames`)."""
    n, B = Q.shape
    R = np.zeros((3, 3, B))
    R[0, 0] = R[1, 1] = R[2, 2] = 1.0
    t = np.zeros((3, B))
    axes = np.empty((n, 3, B))
    pivots = np.empty((n, 3, B))
    S, U = np.sin(Q), 1.0 - np.cos(Q)
    Ct = np.ascontiguousarray(C.transpose(0, 2, 1))  # (n, 8, 3)
    for j in range(n):
        X = np.matmul(Ct[j], R)  # (3, 8, B): row i of R times each column of C[j]
        t += X[:, 0]
        pivots[j] = t
        axes[j] = X[:, 1]
        R += S[j] * X[:, 2:5]
        R += U[j] * X[:, 5:8]
    return t + np.einsum("ikb,k->ib", R, tip), axes, pivots


def _solve3(A: np.ndarray, r: np.ndarray) -> np.ndarray:
    """``A^-1 r`` for symmetric positive definite ``A (3, 3, B)``, ``r (3, B)``, by the
    closed-form inverse (Cramer's rule) over the whole batch: measured faster than
    ``np.linalg.solve`` on the stacked 3 x 3 systems (a LAPACK call per item)."""
    a, b, c, d, e, f = A[0, 0], A[0, 1], A[0, 2], A[1, 1], A[1, 2], A[2, 2]
    m00, m01, m02 = d * f - e * e, c * e - b * f, b * e - c * d
    m11, m12, m22 = a * f - c * c, b * c - a * e, a * d - b * b
    det = a * m00 + b * m01 + c * m02
    return np.array([m00 * r[0] + m01 * r[1] + m02 * r[2], m01 * r[0] + m11 * r[1] + m12 * r[2],
                     m02 * r[0] + m12 * r[1] + m22 * r[2]]) / det


def _jacobian(e: np.ndarray, axes: np.ndarray, pivots: np.ndarray) -> np.ndarray:
    """``J (3, n, B)``: d end / d q_j = axis_j x (end - pivot_j), component by component."""
    d = e[None] - pivots  # (n, 3, B)
    a0, a1, a2, d0, d1, d2 = axes[:, 0], axes[:, 1], axes[:, 2], d[:, 0], d[:, 1], d[:, 2]
    return np.stack([a1 * d2 - a2 * d1, a2 * d0 - a0 * d2, a0 * d1 - a1 * d0])


class NumpyBatchDLS(_Reference):
    """Lock-step batched DLS in numpy, struct of arrays (see the module docstring)."""

    key = "numpy-dls-batch"
    label = "numpy lock-step batched DLS"

    def __init__(self, chain: Chain):
        super().__init__(chain)
        self.C, self.tip = _frames(self.sc)
        Q = np.random.default_rng(5).uniform(self.sc.lower, self.sc.upper, size=(3, len(self.q0)))
        ends = batch_fk(self.C, self.tip, Q.T.copy())[0].T
        worst = max(float(np.linalg.norm(ends[k] - ikpose_end(chain, self.sc, Q[k]))) for k in range(len(Q)))
        if not worst <= FK_AGREEMENT * chain.tolerance:
            raise PeerUnavailable(f"the batched numpy FK differs from ikpose's by {worst:.3g}")

    def solve(self, targets: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(Q (B, n), converged (B,), iterations (B,))`` for ``targets (B, 3)``."""
        sc, tol, C, tip = self.sc, self.chain.tolerance, self.C, self.tip
        T = np.ascontiguousarray(np.asarray(targets, dtype=float).T)  # (3, B)
        B = T.shape[1]
        lo, hi = sc.lower[:, None], sc.upper[:, None]
        Q = np.repeat(np.clip(self.q0, sc.lower, sc.upper)[:, None], B, axis=1)  # (n, B)
        lam = np.full(B, 0.05 * self.chain.length)
        iters = np.zeros(B, dtype=np.int64)
        E, axes, pivots = batch_fk(C, tip, Q)
        err = np.sqrt(((T - E) ** 2).sum(axis=0))
        active = np.flatnonzero(err > tol)
        for _ in range(MAX_ITERATIONS):
            if not len(active):
                break
            everyone = len(active) == B  # then no gathering
            e = E if everyone else E[:, active]
            tg = T if everyone else T[:, active]
            J = _jacobian(e, axes if everyone else axes[:, :, active], pivots if everyone else pivots[:, :, active])
            la2 = lam[active] ** 2
            A = np.empty((3, 3, len(active)))
            for i in range(3):
                for k in range(i, 3):
                    A[i, k] = A[k, i] = np.einsum("jb,jb->b", J[i], J[k])
                A[i, i] += la2
            y = _solve3(A, tg - e)
            qn = (Q if everyone else Q[:, active]) + J[0] * y[0] + J[1] * y[1] + J[2] * y[2]
            np.clip(qn, lo, hi, out=qn)
            En, an, pn = batch_fk(C, tip, qn)
            errn = np.sqrt(((tg - En) ** 2).sum(axis=0))
            better = errn < err[active]
            iters[active] += 1
            acc, rej = active[better], active[~better]
            Q[:, acc], E[:, acc], err[acc] = qn[:, better], En[:, better], errn[better]
            axes[:, :, acc], pivots[:, :, acc] = an[:, :, better], pn[:, :, better]
            lam[acc] = np.maximum(lam[acc] / 3.0, 1e-6 * self.chain.length)
            lam[rej] = np.minimum(lam[rej] * 4.0, 1e3 * self.chain.length)
            active = active[err[active] > tol]
        return Q.T.copy(), err <= tol, iters


class NumpyCCD(_Reference):
    """Cyclic coordinate descent with limits in numpy, one target at a time."""

    key = "numpy-ccd"
    label = "numpy CCD (limits)"

    def solve(self, i: int) -> Outcome:
        sc, tol, target = self.sc, self.chain.tolerance, self.chain.targets[i]
        t0 = clock()
        q = np.clip(self.q0, sc.lower, sc.upper)
        n = len(q)
        done = 0
        e, axes, pivots = chain_fk(sc, q[None])
        e, axes, pivots = e[0], axes[0], pivots[0]
        while done < MAX_ITERATIONS and np.linalg.norm(target - e) > tol:
            for j in range(n - 1, -1, -1):  # from the effector's joint to the root
                a, c = axes[j], pivots[j]
                w = e - c
                u, v = w - a * (w @ a), (target - c) - a * ((target - c) @ a)
                if u @ u < 1e-24 or v @ v < 1e-24:
                    continue
                angle = math.atan2(float(np.cross(u, v) @ a), float(u @ v))
                new = min(max(q[j] + angle, sc.lower[j]), sc.upper[j])
                turn = new - q[j]
                q[j] = new
                cs, sn = math.cos(turn), math.sin(turn)  # Rodrigues; the joints nearer the root stay
                e = c + w * cs + np.cross(a, w) * sn + a * ((a @ w) * (1.0 - cs))
            e, axes, pivots = chain_fk(sc, q[None])
            e, axes, pivots = e[0], axes[0], pivots[0]
            done += 1
        ms = (clock() - t0) * 1e3
        err = self.error(i, q)
        return Outcome(ms, err <= tol, float(done), err)


def run_references(chain: Chain, sizes: list[int], ccd_targets: int, repeats: int = 2) -> dict:
    """Both references against ikpose in the same run: ``{"ccd": {...}, "batch": {size: {...}}}``
    (or ``{"skipped": why}``). CCD: ikpose's and numpy's solves of the first ``ccd_targets``
    targets, interleaved; batches: ``solve_batch(method="dls")`` and the numpy lock-step DLS
    on the same targets, call by call in turn, ``repeats`` times, the best call of each."""
    import ikpose
    from benchmarks.cases import IkposeSolve, interleave, stats

    try:
        ccd, dls = NumpyCCD(chain), NumpyBatchDLS(chain)
    except PeerUnavailable as exc:
        return {"skipped": str(exc)}
    out: dict = {"fk_max_diff": ccd.fk_max_diff}
    mine = IkposeSolve("ccd", chain)
    n = max(1, min(ccd_targets, len(chain.targets)))
    got = interleave([mine, ccd], n)
    out["ccd"] = {k: stats(v) for k, v in got.items()}
    problem = chain.problem("dls")
    ikpose.solve_batch(problem, chain.targets[:2], chain.start, method="dls")  # warm
    out["batch"] = {}
    for size in sizes:
        targets = chain.targets[np.arange(size) % len(chain.targets)]
        best = {"ikpose": math.inf, "numpy": math.inf}
        ok = {}
        for _ in range(repeats):
            t0 = clock()
            r = ikpose.solve_batch(problem, targets, chain.start, method="dls")
            best["ikpose"] = min(best["ikpose"], clock() - t0)
            ok["ikpose"] = float(np.mean(r.converged))
            t0 = clock()
            _, conv, _ = dls.solve(targets)
            best["numpy"] = min(best["numpy"], clock() - t0)
            ok["numpy"] = float(np.mean(conv))
        out["batch"][size] = {k: {"solves_per_s": size / best[k], "success": ok[k]} for k in best}
    return out


def tables(ref: dict, fmt, markdown) -> str:
    """The references' table (markdown)."""
    if "skipped" in ref:
        return f"not run: {ref['skipped']}"
    rows = []
    c = ref["ccd"]
    rows.append(["CCD, one target at a time (median ms)", fmt(c["ccd"]["median_ms"]),
                 f"{100 * c['ccd']['success']:.1f}", fmt(c[NumpyCCD.key]["median_ms"]),
                 f"{100 * c[NumpyCCD.key]['success']:.1f}", fmt(c["ccd"]["median_ms"] / c[NumpyCCD.key]["median_ms"]),
                 f"{c['ccd']['n']} targets"])
    for size, b in ref["batch"].items():
        rows.append([f"DLS, batch {size:,} (solves/s)", f"{b['ikpose']['solves_per_s']:,.0f}",
                     f"{100 * b['ikpose']['success']:.1f}", f"{b['numpy']['solves_per_s']:,.0f}",
                     f"{100 * b['numpy']['success']:.1f}",
                     fmt(b["ikpose"]["solves_per_s"] / b["numpy"]["solves_per_s"]), "x = speed-up (solves/s ratio)"])
    return markdown(["what", "ikpose", "ikpose success %", "numpy", "numpy success %", "x (ikpose / numpy)", "note"],
                    rows)

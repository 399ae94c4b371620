"""The benchmark's problems and its timing loop (helpers of ``scripts/bench_solvers.py``).

Only ikpose's public face is used (``ikpose.load_skeleton``, ``Pose``, ``forward_kinematics``,
``Goal``, ``pin``, ``hold_orientation``, ``Posture``, ``IKProblem.build``, ``with_targets``,
``IKSettings``, ``get_method``, ``get_solver``), so the benchmark keeps working while the
solvers' insides change.

* :class:`Chain`: the effector's chain to the root (the root's rotation included), targets
  that are the effector's end in random in-limit poses of its dofs (fixed seed), tolerance
  ``1e-3 x`` the chain's length, the rest pose as the start.
* :class:`WholeBody`: the same effector with both feet and the head pinned at the rest pose,
  the root free; targets from random in-limit poses of the effector's dofs that move none of
  the pinned bones (so every target is reachable with the pins held).
* :func:`interleave`: every contender solves target 0, then target 1, ... (A B C A B C),
  the order rotated by one per target, so load changes on the shared machine touch all alike.
"""

from __future__ import annotations

import importlib
import math
import time
from dataclasses import dataclass, field

import numpy as np

import ikpose

#: every solve is timed on this clock
clock = time.perf_counter


def public(name: str):
    """``ikpose.<name>``, or ``ikpose.solvers.<name>`` where the package face lacks it (the
    issue asks for the new term kinds on ``ikpose``; the report says when they are not)."""
    try:
        return getattr(ikpose, name)
    except AttributeError:
        MISSING_EXPORTS.add(name)
        return getattr(importlib.import_module("ikpose.solvers"), name)


#: names the benchmark had to take from ikpose.solvers because ``ikpose`` does not export them
MISSING_EXPORTS: set[str] = set()


@dataclass
class Outcome:
    """One solve: wall time (ms), success, iterations (nan: the solver does not say) and
    the final error (the effector's distance, or the solver's own error measure)."""

    ms: float
    ok: bool
    iterations: float = math.nan
    error: float = math.nan


def stats(outcomes: list[Outcome]) -> dict:
    """Median / p95 / mean ms, success rate, median iterations and error of ``outcomes``."""
    t = np.array([o.ms for o in outcomes], dtype=float)
    it = np.array([o.iterations for o in outcomes], dtype=float)
    err = np.array([o.error for o in outcomes], dtype=float)
    return {"n": len(outcomes), "median_ms": float(np.median(t)), "p95_ms": float(np.percentile(t, 95)),
            "mean_ms": float(np.mean(t)), "success": float(np.mean([o.ok for o in outcomes])),
            "median_iterations": None if np.all(np.isnan(it)) else float(np.nanmedian(it)),
            "median_error": None if np.all(np.isnan(err)) else float(np.nanmedian(err))}


def interleave(contenders: list, n: int) -> dict[str, list[Outcome]]:
    """Each contender's outcomes on targets ``0..n-1``, solved A B C A B C (the order rotated
    by one per target). Every contender solves target 0 once first, untimed (compilation and
    caches warm)."""
    for c in contenders:
        c.solve(0)
    out: dict[str, list[Outcome]] = {c.key: [] for c in contenders}
    k = len(contenders)
    for i in range(n):
        for j in range(k):
            c = contenders[(i + j) % k]
            out[c.key].append(c.solve(i))
    return out


def random_dofs(skel, dofs: np.ndarray, n: int, rng: np.random.Generator, base: np.ndarray) -> np.ndarray:
    """``(n, n_dofs)``: ``base`` with ``dofs`` uniform within their limits (unlimited:
    -pi..pi)."""
    lim = np.asarray(skel.limits, dtype=float)[dofs]
    lo = np.where(np.isfinite(lim[:, 0]), lim[:, 0], -math.pi)
    hi = np.where(np.isfinite(lim[:, 1]), lim[:, 1], math.pi)
    q = np.tile(np.asarray(base, dtype=float), (n, 1))
    q[:, dofs] = rng.uniform(lo, hi, size=(n, len(dofs)))
    return q


def effector_ends(skel, bone: int, start, dofs: np.ndarray) -> np.ndarray:
    """``(n, 3)``: the end of ``bone`` in the poses ``dofs (n, n_dofs)`` (root where ``start`` has it)."""
    n = len(dofs)
    root = np.tile(np.asarray(start.root_translation, dtype=float), (n, 1))
    return np.asarray(ikpose.forward_kinematics(skel, ikpose.Pose(root, dofs)).ends[:, bone])


@dataclass
class Chain:
    """The effector's chain to the root: ``dofs`` the chain's dof indices (effector first, as
    ``Skeleton.chain_dofs`` gives them), ``length`` the sum of its bone lengths, ``targets
    (n, 3)`` and the poses that made them ``target_dofs (n, n_dofs)``."""

    skel: object
    effector: str
    bone: int
    dofs: np.ndarray
    length: float
    tolerance: float
    start: object
    targets: np.ndarray
    target_dofs: np.ndarray

    @property
    def settings(self):
        return ikpose.IKSettings(tolerance=self.tolerance, root_rotation=True)

    def goals(self, target) -> list:
        return [ikpose.Goal(self.effector, tuple(float(v) for v in target))]

    def problem(self, key: str):
        """The method's compiled problem (its settings overrides applied)."""
        m = ikpose.get_method(key)
        return ikpose.IKProblem.build(self.skel, self.goals(self.targets[0]), m.settings(self.settings))

    def target_rows(self, i: int) -> np.ndarray:
        """Every target point of problem ``i`` (``with_targets``' argument)."""
        return self.targets[i][None]


def make_chain(skel, effector: str, n: int, seed: int) -> Chain:
    """The chain benchmark: ``n`` reachable targets (fixed ``seed``)."""
    bone = skel.index(effector)
    start = skel.rest_pose()
    dofs = np.asarray(skel.chain_dofs(bone), dtype=np.int64)
    length = float(np.sum(np.asarray(skel.lengths)[skel.chain(bone)]))
    q = random_dofs(skel, dofs, n, np.random.default_rng(seed), start.dofs)
    return Chain(skel, effector, bone, dofs, length, 1e-3 * length, start, effector_ends(skel, bone, start, q), q)


@dataclass
class WholeBody(Chain):
    """The effector's goal plus ``pins`` (bone names) held where the rest pose has them, root
    free; ``orientation``: the feet (pins named ``*foot*``, else the first two) also keep
    their rest orientation, and a ``Posture`` term of ``posture_stiffness`` pulls toward the
    rest pose."""

    pins: tuple = ()
    orientation: bool = False
    pin_points: np.ndarray = field(default=None)
    posture_stiffness: float = 0.01

    @property
    def settings(self):
        return ikpose.IKSettings(tolerance=self.tolerance, root_rotation=True, root_translation=True)

    def goals(self, target) -> list:
        out = [ikpose.Goal(self.effector, tuple(float(v) for v in target))]
        out += [ikpose.pin(self.skel, self.start, p) for p in self.pins]
        if self.orientation:
            hold = public("hold_orientation")
            out += [hold(self.skel, self.start, p) for p in self.feet]
            out.append(public("Posture")(reference=self.start, stiffness=self.posture_stiffness))
        return out

    @property
    def feet(self) -> tuple:
        return tuple(p for p in self.pins if "foot" in p.lower()) or tuple(self.pins[:2])

    def target_rows(self, i: int) -> np.ndarray:
        return np.vstack([self.targets[i][None], self.pin_points])


def make_whole_body(chain: Chain, pins: tuple[str, ...], seed: int, *, orientation: bool = False,
                    posture_stiffness: float = 0.01) -> WholeBody:
    """Whole-body targets: the effector's dofs that move no pinned bone, random in limits."""
    skel = chain.skel
    pinned_chains = set()
    for p in pins:
        pinned_chains.update(int(b) for b in skel.chain(p))
    names = skel.dof_names()  # "bone.rx"
    free = np.array([d for d in chain.dofs if skel.index(names[d].rsplit(".", 1)[0]) not in pinned_chains],
                    dtype=np.int64)
    q = random_dofs(skel, free, len(chain.targets), np.random.default_rng(seed + 1), chain.start.dofs)
    fk = ikpose.forward_kinematics(skel, chain.start)
    pin_points = np.asarray([fk.ends[skel.index(p)] for p in pins], dtype=float).reshape(-1, 3)
    return WholeBody(skel, chain.effector, chain.bone, free, chain.length, chain.tolerance, chain.start,
                     effector_ends(skel, chain.bone, chain.start, q), q, tuple(pins), orientation, pin_points,
                     posture_stiffness)


class IkposeSolve:
    """An ikpose method on a case: ``solve(i)`` times ``get_solver(..).solve`` of target
    ``i`` (the problems are built with ``with_targets`` beforehand, untimed). ``unsupported``
    says why the method refuses the case's goal kinds (then it is not run)."""

    def __init__(self, key: str, case: Chain):
        self.key = key
        self.case = case
        self.unsupported = ""
        m = ikpose.get_method(key)
        self.solver = ikpose.get_solver(m.solver)
        base = case.problem(key)
        try:
            self.solver.check(base)
        except ikpose.IkposeError as exc:
            self.unsupported = str(exc)
            return
        self.base = base
        self.problems = [base.with_targets(case.target_rows(i)) for i in range(len(case.targets))]
        self.n_dofs = len(base.active)
        self.n_unknowns = len(base.unknowns)

    def solve(self, i: int) -> Outcome:
        problem = self.problems[i]
        t0 = clock()
        r = self.solver.solve(problem, self.case.start)
        ms = (clock() - t0) * 1e3
        return Outcome(ms, bool(r.converged), float(r.iterations), float(r.error))

    def solve_target(self, i: int) -> Outcome:
        """:meth:`solve` with the target set inside the timed call (``with_targets``, then
        ``solve``): what one more target costs a caller holding a built problem, the work a
        ``solve_batch`` call also does (it takes the targets, not built problems)."""
        t0 = clock()
        r = self.solver.solve(self.base.with_targets(self.case.target_rows(i)), self.case.start)
        ms = (clock() - t0) * 1e3
        return Outcome(ms, bool(r.converged), float(r.iterations), float(r.error))

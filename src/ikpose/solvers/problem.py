"""Goals, settings and the compiled :class:`IKProblem`.

A problem is compiled once per (skeleton, goals, settings); moving the targets during a drag
is :meth:`IKProblem.with_targets`, which reuses everything compiled.

Units: lengths are the skeleton file's raw units, angles radians.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import IKInputError, IkposeError
from ikpose.solvers.kinematics import make_model


class JacobianKind(str, Enum):
    """How the ``jacobian`` solver builds its Jacobian."""

    ANALYTIC = "analytic"  # columns a_i x (e - r_i)
    NUMERIC = "numeric"  # forward differences, one batched FK over k+1 perturbed poses


@dataclass(frozen=True, eq=False)
class Goal:
    """Bring the effector point of ``bone`` (its end; the root's: the root position) to
    ``target (3,)`` (raw units, world frame), with least-squares ``weight``. ``pinned``
    marks a goal that holds a bone where it is (see :func:`pin`)."""

    bone: str | int
    target: tuple[float, float, float]
    weight: float = 1.0
    pinned: bool = False

    def moved(self, target) -> "Goal":
        """The same goal with a new ``target (3,)``."""
        t = np.asarray(target, dtype=float).reshape(3)
        return replace(self, target=(float(t[0]), float(t[1]), float(t[2])))


def effector_positions(skel: Skeleton, pose: Pose, bones) -> np.ndarray:
    """World effector points ``(len(bones), 3)`` of ``bones`` in ``pose``."""
    ends = forward_kinematics(skel, pose).ends
    return ends[[skel.index(b) if isinstance(b, str) else int(b) for b in bones]]


#: default weight of a pin: 100 times an ordinary goal's, so when the goals conflict (a target
#: out of reach) the pins hold and the effector gives way
PIN_WEIGHT = 100.0


def pin(skel: Skeleton, pose: Pose, bone: str | int, *, weight: float = PIN_WEIGHT) -> Goal:
    """A goal that holds ``bone``'s effector point where it is in ``pose`` (weight
    :data:`PIN_WEIGHT` unless given)."""
    p = effector_positions(skel, pose, [bone])[0]
    return Goal(bone, (float(p[0]), float(p[1]), float(p[2])), weight, True)


@dataclass(frozen=True)
class IKSettings:
    """Settings of a solve. Each solver reads the options that concern it.

    Problem (all methods):
      ``max_iterations`` cap for :meth:`Solver.solve`; ``tolerance`` on the max goal
      distance (None: ``1e-4 *`` the skeleton's height, its rest-pose extent); ``chain_length``
      bones with dofs per goal, counted from the goal bone (None: to the root);
      ``root_rotation`` lets the root's own rotation dofs move (off by default: the root is
      the character's placement, and turning it to reach with a hand tips the whole body
      over); ``root_translation`` adds the root position as 3 unknowns (a goal on the root
      itself turns it on: nothing else moves the root's position); ``locked`` dofs that never
      move (dof indices, ``"bone.rx"`` names or bone names); ``limits`` keeps every dof in
      its ASF range; ``stall_window``/``stall_rtol``: stop as stalled when the error has not
      dropped by more than ``stall_rtol`` (relative) over that many iterations;
      ``restarts``: when a solve stalls short of a target that is within reach (a local
      minimum, usually joints pressed against limits), restart up to this many times from a
      deterministic perturbation of the pose (seeded by the restart number) within the same
      iteration cap; the best pose seen is returned (the history then shows the jump).
    Jacobian methods:
      ``step`` (alpha) scales each update; ``max_delta`` clamps the task-space error
      ``delta_e`` of each goal to this length (Buss & Kim; None: ``0.25 *`` height);
      ``max_dtheta`` caps the largest joint-angle change of one update (radians, None: off;
      translation unknowns are not counted).
    ``jacobian``: ``jacobian`` (analytic | numeric), ``fd_delta`` forward-difference step
      (radians / units), ``svd_rcond`` singular values below ``svd_rcond * |J|_F`` (>= ``sigma_max``) are
      dropped from the pseudoinverse.
    ``dls``: ``damping`` fixed lambda in units of the skeleton height (None: adaptive,
      Levenberg-Marquardt style between ``damping_min`` and ``1e3`` times height).
    ``ccd``: ``max_angle`` per hinge update (radians, None: off).
    """

    max_iterations: int = 100
    tolerance: float | None = None
    chain_length: int | None = None
    root_rotation: bool = False
    root_translation: bool = False
    locked: tuple = ()
    limits: bool = True
    stall_window: int = 8
    stall_rtol: float = 1e-3
    step: float = 1.0
    max_delta: float | None = None
    max_dtheta: float | None = 0.5
    restarts: int = 2
    jacobian: JacobianKind | str = JacobianKind.ANALYTIC
    fd_delta: float = 1e-6
    svd_rcond: float = 1e-3
    damping: float | None = None
    damping_min: float = 1e-3
    max_angle: float | None = None

    def validated(self) -> "IKSettings":
        """Check every value; IKInputError naming the bad one."""

        def bad(msg):
            raise IKInputError(f"solver settings: {msg}")

        if not isinstance(self.max_iterations, (int, np.integer)) or self.max_iterations < 1:
            bad(f"max_iterations must be an integer >= 1, not {self.max_iterations!r}")
        for name in ("tolerance", "max_delta", "max_dtheta", "damping", "max_angle"):
            v = getattr(self, name)
            if v is not None and not (math.isfinite(v) and v > 0):
                bad(f"{name} must be a positive finite number or None, not {v!r}")
        for name in ("fd_delta", "svd_rcond", "damping_min", "stall_rtol"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                bad(f"{name} must be a positive finite number, not {v!r}")
        if not (math.isfinite(self.step) and 0 < self.step <= 1):
            bad(f"step must be in (0, 1], not {self.step!r}")
        if self.chain_length is not None and (not isinstance(self.chain_length, (int, np.integer)) or self.chain_length < 1):
            bad(f"chain_length must be an integer >= 1 or None, not {self.chain_length!r}")
        if not isinstance(self.restarts, (int, np.integer)) or self.restarts < 0:
            bad(f"restarts must be an integer >= 0, not {self.restarts!r}")
        if not isinstance(self.stall_window, (int, np.integer)) or self.stall_window < 2:
            bad(f"stall_window must be an integer >= 2, not {self.stall_window!r}")
        try:
            kind = JacobianKind(self.jacobian)
        except ValueError:
            bad(f"jacobian must be one of {[k.value for k in JacobianKind]}, not {self.jacobian!r}")
        if kind is not self.jacobian:
            object.__setattr__(self, "jacobian", kind)
        return self


def _resolve_locked(skel: Skeleton, locked) -> np.ndarray:
    out: list[int] = []
    for item in locked:
        if isinstance(item, (int, np.integer)):
            if not 0 <= int(item) < skel.n_dofs:
                raise IKInputError(f"locked dof index {item} out of range 0..{skel.n_dofs - 1}")
            out.append(int(item))
        elif isinstance(item, str) and skel.dof_index(item) is not None:
            out.append(skel.dof_index(item))
        elif isinstance(item, str):
            try:
                b = skel.index(item)
            except IkposeError:
                raise IKInputError(f"locked: {item!r} is neither a dof name (bone.rx) nor a bone of the skeleton") from None
            sl = skel.dof_slice(b)
            out.extend(range(sl.start, sl.stop))
        else:
            raise IKInputError(f"locked: cannot read {item!r} as a dof")
    return np.asarray(sorted(set(out)), dtype=np.int64)


@dataclass(frozen=True, eq=False)
class IKProblem:
    """A compiled problem. Build with :meth:`IKProblem.build` (or :func:`make_problem`).

    ``bones (g,)`` goal bone indices, ``targets (g, 3)``, ``weights (g,)``, ``pinned (g,)``,
    ``active (k,)`` dof indices that move, ``unknowns (n,)`` indices into the state vector
    ``q = [dofs, root_translation]`` (``n = k`` or ``k + 3``), ``lower/upper (n,)`` limits of
    the unknowns (``+-inf`` when limits are off), ``tolerance``, ``height``, ``reach (g,)``
    (length of each goal's movable chain; inf with root translation) and ``model`` (the
    kinematics, see :mod:`ikpose.solvers.kinematics`).
    """

    skeleton: Skeleton
    goals: tuple[Goal, ...]
    settings: IKSettings
    bones: np.ndarray
    targets: np.ndarray
    weights: np.ndarray
    pinned: np.ndarray
    active: np.ndarray
    unknowns: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    tolerance: float
    height: float
    reach: np.ndarray
    top_bone: np.ndarray  # (g,) topmost bone whose dofs move goal j (its start is the pivot), -1 none
    model: object
    _cache: dict = field(default_factory=dict, repr=False)

    @classmethod
    def build(cls, skel: Skeleton, goals, settings: IKSettings | None = None) -> "IKProblem":
        settings = (settings or IKSettings()).validated()
        goals = tuple(goals)
        if not goals:
            raise IKInputError("an IK problem needs at least one goal")
        bones, targets, weights, pinned = [], [], [], []
        for n, g in enumerate(goals):
            if not isinstance(g, Goal):
                raise IKInputError(f"goal {n}: expected a Goal, not {type(g).__name__}")
            if isinstance(g.bone, str):
                try:
                    b = skel.index(g.bone)
                except IkposeError as exc:
                    raise IKInputError(f"goal {n}: {exc}") from None
            elif isinstance(g.bone, (int, np.integer)) and 0 <= int(g.bone) < skel.n_bones:
                b = int(g.bone)
            else:
                raise IKInputError(f"goal {n}: bad bone {g.bone!r}")
            t = np.asarray(g.target, dtype=float)
            if t.shape != (3,):
                raise IKInputError(f"goal {n} ({skel.names[b]}): target must be 3 numbers, got shape {t.shape}")
            if not np.all(np.isfinite(t)):
                raise IKInputError(f"goal {n} ({skel.names[b]}): target {t.tolist()} is not finite")
            w = float(g.weight)
            if not (math.isfinite(w) and w > 0):
                raise IKInputError(f"goal {n} ({skel.names[b]}): weight must be positive and finite, not {g.weight!r}")
            if b in bones:
                other = bones.index(b)
                raise IKInputError(f"goal {n} ({skel.names[b]}{', pinned' if g.pinned else ''}): the bone already "
                                   f"has goal {other}{' (pinned)' if goals[other].pinned else ''}; one goal per bone")
            bones.append(b)
            targets.append(t)
            weights.append(w)
            pinned.append(bool(g.pinned))
        chosen: set[int] = set()
        for b in bones:
            chosen.update(int(d) for d in skel.chain_dofs(b, length=settings.chain_length))
        locked = set(_resolve_locked(skel, settings.locked).tolist())
        if not settings.root_rotation:
            locked.update(range(skel.dof_slice(0).start, skel.dof_slice(0).stop))
        active = np.asarray(sorted(chosen - locked), dtype=np.int64)
        rt = bool(settings.root_translation) or any(b == 0 and not p for b, p in zip(bones, pinned))
        if len(active) == 0 and not rt:
            raise IKInputError(
                f"nothing can move: the chains of {[skel.names[b] for b in bones]} have no unlocked dofs"
            )
        dof_bone = skel.layout.bone
        reach, top = [], []
        for n, b in enumerate(bones):
            chain = skel.chain(b)
            moving = [int(x) for x in chain if np.any(dof_bone[active] == x)]
            if not moving and not rt and not pinned[n]:
                raise IKInputError(f"goal {n} ({skel.names[b]}): no unlocked dof moves this bone (empty chain)")
            t_b = max(moving, key=lambda x: list(chain).index(x)) if moving else -1
            top.append(t_b)
            if rt:
                reach.append(math.inf)
            elif t_b < 0:
                reach.append(0.0)
            else:
                upto = list(chain)[: list(chain).index(t_b) + 1]
                reach.append(float(np.sum(skel.lengths[upto])))
        # pairs (goal n, pinned goal m, the longest their effector points can be apart: the
        # lengths of the bones on the tree path between them, whatever the pose; pairs whose
        # path has a stretching (tx ty tz l) dof are not bounded)
        pin_reach = []
        stretchy = set(int(x) for x in dof_bone[skel.layout.kind > 2])
        for n, b in enumerate(bones):
            for m, bm in enumerate(bones):
                if m == n or not pinned[m]:
                    continue
                path = set(skel.chain(b).tolist()) ^ set(skel.chain(bm).tolist())
                if not path & stretchy:
                    pin_reach.append((n, m, float(np.sum(skel.lengths[sorted(path)]))))
        # inner radius of each goal's chain: 2 * longest bone - total (a folded chain)
        inner = []
        for n, b in enumerate(bones):
            if rt or top[n] < 0:
                inner.append(0.0)
                continue
            chain = list(skel.chain(b))
            lens = skel.lengths[chain[: chain.index(top[n]) + 1]]
            inner.append(max(0.0, 2.0 * float(lens.max(initial=0.0)) - float(lens.sum())))
        height = skel.height
        _check_targets(np.asarray(targets, dtype=float), height, [skel.names[b] for b in bones])
        model = make_model(skel, bones, active, root_translation=rt, translation_scale=0.5 * height)
        unknowns = model.unknowns
        lim = np.concatenate([skel.limits, np.full((3, 2), [-math.inf, math.inf])])[unknowns]
        if not settings.limits:
            lim = np.full_like(lim, math.inf) * np.array([-1.0, 1.0])
        tol = settings.tolerance if settings.tolerance is not None else 1e-4 * height
        for a in (lim,):
            a.setflags(write=False)
        return cls(
            skeleton=skel, goals=goals, settings=settings,
            bones=np.asarray(bones, dtype=np.int64), targets=np.asarray(targets, dtype=float),
            weights=np.asarray(weights, dtype=float), pinned=np.asarray(pinned, dtype=bool),
            active=active, unknowns=unknowns, lower=np.ascontiguousarray(lim[:, 0]), upper=np.ascontiguousarray(lim[:, 1]),
            tolerance=float(tol), height=height, reach=np.asarray(reach, dtype=float),
            top_bone=np.asarray(top, dtype=np.int64), model=model,
            _cache={"pin_reach": tuple(pin_reach), "inner": np.asarray(inner)},
        )

    # -- derived ---------------------------------------------------------------------------
    def memo(self, key: str, build):
        """What ``build()`` returns, computed once per compiled problem (shared by the
        :meth:`with_targets` copies of a drag): a method's precomputed plan."""
        value = self._cache.get(key)
        if value is None:
            value = self._cache[key] = build()
        return value

    @property
    def n_goals(self) -> int:
        return len(self.bones)

    @property
    def n_unknowns(self) -> int:
        return len(self.unknowns)

    @property
    def unknown_scale(self) -> np.ndarray:
        """``(n_unknowns,)``: the Jacobian methods step in ``unknowns / unknown_scale``: 1
        for dofs, half the skeleton height for the root translation (a radian of a joint
        moves the effector by its lever arm, so a length of that order makes the two kinds
        of unknowns equally cheap in the least-norm step)."""
        m = self._cache.get("unknown_scale")
        if m is None:
            m = np.where(self.unknowns < self.skeleton.n_dofs, 1.0, self.model.translation_scale)
            self._cache["unknown_scale"] = m
        return m

    @property
    def angle_mask(self) -> np.ndarray:
        """``(n_unknowns,)`` bool: which unknowns are rotations (``max_dtheta`` caps those;
        translations are bounded by the ``max_delta`` clamp of the task-space error)."""
        m = self._cache.get("angle_mask")
        if m is None:
            nd = self.skeleton.n_dofs
            kinds = self.skeleton.layout.kind[np.minimum(self.unknowns, nd - 1)]
            m = self._cache["angle_mask"] = (self.unknowns < nd) & (kinds <= 2)
        return m

    def with_targets(self, targets) -> "IKProblem":
        """The same compiled problem with new targets ``(g, 3)`` (e.g. every frame of a drag)."""
        t = np.array(targets, dtype=float).reshape(self.n_goals, 3)
        _check_targets(t, self.height, [self.skeleton.names[b] for b in self.bones])
        goals = tuple(Goal(g.bone, tuple(float(v) for v in tt), g.weight, g.pinned) for g, tt in zip(self.goals, t))
        return IKProblem(
            self.skeleton, goals, self.settings, self.bones, t, self.weights, self.pinned, self.active,
            self.unknowns, self.lower, self.upper, self.tolerance, self.height, self.reach, self.top_bone,
            self.model, self._cache,
        )

    def state(self, pose: Pose) -> np.ndarray:
        """State vector ``q (n_dofs + 3,)`` (or batched) of a pose; unknowns clamped into limits."""
        dofs = np.asarray(pose.dofs, dtype=float)
        root = np.asarray(pose.root_translation, dtype=float)
        skel = self.skeleton
        if dofs.shape[-1:] != (skel.n_dofs,) or root.shape != dofs.shape[:-1] + (3,):
            raise IKInputError(f"pose shapes {root.shape}, {dofs.shape} do not fit a skeleton with {skel.n_dofs} dofs")
        q = np.concatenate([dofs, root], axis=-1)
        if not np.all(np.isfinite(q)):
            raise IKInputError("the start pose has NaN or infinite values")
        q[..., self.unknowns] = np.clip(q[..., self.unknowns], self.lower, self.upper)
        return q

    def perturbed(self, q: np.ndarray, seed: int) -> np.ndarray:
        """A deterministic restart point: each unknown moved halfway toward a random value in
        its range (+-0.5 rad / 0.05 height where unlimited)."""
        rng = np.random.default_rng(seed)
        x = q[self.unknowns]
        fin = np.isfinite(self.lower) & np.isfinite(self.upper)
        u = rng.uniform(0.0, 1.0, len(x))
        lo = np.where(fin, self.lower, 0.0)
        hi = np.where(fin, self.upper, 0.0)
        free = np.where(self.unknowns >= self.skeleton.n_dofs, 0.05 * self.height, 0.5) * (2 * u - 1)
        xn = np.where(fin, x + 0.5 * (lo + u * (hi - lo) - x), x + free)
        qn = q.copy()
        qn[self.unknowns] = np.clip(xn, self.lower, self.upper)
        return qn

    def nudged(self, q: np.ndarray, seed: int, *, angle: float = 0.1) -> np.ndarray:
        """A small deterministic move off a singular pose: every rotation unknown turns by
        ``angle * u`` (``u`` in [0.5, 1], seeded) toward the middle of its range (random
        sign where unlimited), at most a quarter of its range; translations stay."""
        rng = np.random.default_rng(10_000 + seed)
        x = q[self.unknowns]
        u = rng.uniform(0.5, 1.0, len(x))
        sign = rng.choice([-1.0, 1.0], len(x))
        fin = np.isfinite(self.lower) & np.isfinite(self.upper)
        lo, hi = np.where(fin, self.lower, 0.0), np.where(fin, self.upper, 0.0)
        mid = np.where(fin, 0.5 * (lo + hi), x)
        sign = np.where(fin & (np.abs(mid - x) > 1e-9), np.sign(mid - x), sign)
        amount = np.where(fin, np.minimum(angle, 0.25 * (hi - lo)), angle)
        qn = q.copy()
        qn[self.unknowns] = np.clip(x + np.where(self.angle_mask, sign * amount * u, 0.0), self.lower, self.upper)
        return qn

    def pose(self, q: np.ndarray) -> Pose:
        nd = self.skeleton.n_dofs
        return Pose(np.array(q[..., nd:]), np.array(q[..., :nd]))

    def distances(self, q: np.ndarray, E: np.ndarray | None = None) -> np.ndarray:
        """Distance of each effector to its target ``(..., g)``."""
        if E is None:
            E = self.model.positions(q)
        d = self.targets - E
        return np.sqrt(np.sum(d * d, axis=-1))

    def pivots(self, q: np.ndarray) -> np.ndarray:
        """Start of each goal's topmost moving bone ``(g, 3)`` (the chain's root joint)."""
        fk = forward_kinematics(self.skeleton, self.pose(q))
        tb = np.where(self.top_bone >= 0, self.top_bone, 0)
        return fk.starts[tb]

    def out_of_reach(self, q: np.ndarray) -> np.ndarray:
        """``(g,)`` bool: goals that cannot be met whatever the joints do: the target is
        farther from the chain's root joint than the chain is long, nearer to it than the
        folded chain allows, or farther from a pinned bone up its chain than the bones
        between them reach (the pin's target is used: the goals cannot all hold)."""
        out = np.zeros(self.n_goals, dtype=bool)
        tol = self.tolerance
        if not self.model.root_translation:  # else the chain's root joint moves too
            d = np.linalg.norm(self.targets - self.pivots(q), axis=-1)
            out |= (d > self.reach + tol) | (d < self._cache["inner"] - tol)
        for n, m, r in self._cache["pin_reach"]:
            if np.linalg.norm(self.targets[n] - self.targets[m]) > r + tol:
                out[n] = True
        return out

    def stationary(self, q: np.ndarray, *, rtol: float = 1e-2) -> bool:
        """True when no small move of the free unknowns reduces the weighted squared error:
        the projected gradient ``J^T W r`` (dofs at a limit that push outwards removed) is
        below ``rtol * |J|_F * |W^(1/2) r|``. A local minimum: the targets cannot be reached
        from here."""
        E, J = self.model.jacobian(q)
        sw = np.repeat(np.sqrt(self.weights), 3)
        r = (self.targets - E).reshape(-1) * sw
        Jw = J * sw[:, None]
        grad = Jw.T @ r
        x = q[self.unknowns]
        span = self.upper - self.lower
        eps = 1e-9 * np.where(np.isfinite(span), span, 1.0)
        grad = np.where((x <= self.lower + eps) & (grad < 0), 0.0, grad)
        grad = np.where((x >= self.upper - eps) & (grad > 0), 0.0, grad)
        scale = np.linalg.norm(Jw) * np.linalg.norm(r)
        return bool(np.linalg.norm(grad) <= rtol * scale)


#: targets farther than this many skeleton heights from the origin are refused (they are
#: typing errors, and squaring their distances overflows)
MAX_TARGET_HEIGHTS = 1e6


def _check_targets(targets: np.ndarray, height: float, names) -> None:
    for t, name in zip(targets, names):
        if not np.all(np.isfinite(t)):
            raise IKInputError(f"target of {name} {t.tolist()} is not finite")
        if float(np.max(np.abs(t))) > MAX_TARGET_HEIGHTS * height:
            raise IKInputError(f"target of {name} {t.tolist()} is absurdly far: more than "
                               f"{MAX_TARGET_HEIGHTS:g} x the skeleton height ({height:.4g}) from the origin")


def make_problem(skel: Skeleton, goals, settings: IKSettings | None = None, **overrides) -> IKProblem:
    """``IKProblem.build(skel, goals, IKSettings(**overrides))`` (or ``settings`` with overrides)."""
    if overrides:
        from dataclasses import replace

        settings = replace(settings or IKSettings(), **overrides)
    return IKProblem.build(skel, goals, settings)

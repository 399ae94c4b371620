"""Settings and the compiled :class:`IKProblem`.

A problem stacks goal terms (:mod:`ikpose.solvers.goals`) and is compiled once per
(skeleton, goals, settings) into the arrays the kernels read
(:class:`~ikpose.solvers.model.ChainModel`); moving the targets during a drag is
:meth:`IKProblem.with_targets`, which reuses everything compiled.

Units: lengths are the skeleton file's raw units, angles radians.

(Longer than most modules: the settings with their validation, and the one compile step from
terms to the kernels' arrays, which must agree field by field, side by side.)
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import check_chain_spec
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import IKInputError, IkposeError
from ikpose.solvers.goals import PIN_WEIGHT, Goal, GoalTerm, Position, Posture, pin  # noqa: F401  (re-exported)
from ikpose.solvers.goals.posture import POSTURE_SCALE
from ikpose.solvers.kernels import layout as L
from ikpose.solvers.model import ChainModel


class JacobianKind(str, Enum):
    """How the Jacobian methods build their Jacobian."""

    ANALYTIC = "analytic"  # columns a_i x (e - r_i) (and the other terms' exact derivatives)
    NUMERIC = "numeric"  # forward differences, FK evaluated again per unknown


#: the most iterations one solve (or one step of a render's frame) may be given: a run's history
#: is kept per iteration, so a count near 10**12 must be refused before anything is allocated
MAX_ITERATIONS = 1_000_000


@dataclass(frozen=True)
class IKSettings:
    """Settings of a solve. Each solver reads the options that concern it.

    Problem (all methods):
      ``max_iterations`` cap for :meth:`Solver.solve`; ``tolerance`` on the distance of every
      position goal (None: ``1e-4 *`` the skeleton's height); ``angle_tolerance`` on every
      orientation and aim goal (radians); ``chain_length`` the bones each goal moves unless
      the goal names its own ``chain``: a count of bones with dofs from the goal bone up,
      ``"limb"`` (up to the nearest junction: :func:`ikpose.core.limbs.limb_chain`) or
      ``"root"``/None (to the root); ``root_rotation`` lets the root's own rotation
      dofs move, for every goal whatever its chain (off by default: the root is the
      character's placement); ``root_translation``
      adds the root position as 3 unknowns (a goal on the root itself turns it on);
      ``locked`` dofs that never move (dof indices, ``"bone.rx"`` names or bone names);
      ``limits`` keeps every dof in its ASF range; ``stall_window``/``stall_rtol``: stop as
      stalled when the objective has not dropped by more than ``stall_rtol`` (relative) over
      that many iterations; ``restarts``: when a solve stalls short of a target within reach,
      restart up to this many times from a seeded perturbation (the best pose is returned);
      ``priority``: pins first, the other goals in their null space (Jacobian methods);
      ``bounds`` ``((dof, low, high), ...)`` narrower ranges for some dofs (index or
      ``"bone.rx"``, radians), inside the ASF limits (posing keeps knees from hyperextending).
    Jacobian methods:
      ``step`` (alpha) scales each update; ``max_delta`` clamps each goal's error to this
      length (Buss & Kim; None: ``0.25 *`` height); ``max_dtheta`` caps the largest
      joint-angle change of one update (radians, None: off).
    ``jacobian``: ``jacobian`` (analytic | numeric), ``fd_delta`` forward-difference step,
      ``svd_rcond`` singular values below ``svd_rcond * |J|_F`` are dropped.
    ``dls``: ``damping`` fixed lambda in units of the skeleton height (None: adaptive,
      Levenberg-Marquardt style between ``damping_min`` and ``1e3`` times height).
    ``ccd``: ``max_angle`` per hinge update (radians, None: off).
    """

    max_iterations: int = 100
    tolerance: float | None = None
    chain_length: int | str | None = None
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
    angle_tolerance: float = 1e-3
    priority: bool = False
    bounds: tuple = ()

    def validated(self) -> IKSettings:
        """Check every value; IKInputError naming the bad one."""

        def bad(msg):
            raise IKInputError(f"solver settings: {msg}")

        if (not isinstance(self.max_iterations, (int, np.integer)) or isinstance(self.max_iterations, bool)
                or not 1 <= self.max_iterations <= MAX_ITERATIONS):
            bad(f"max_iterations must be an integer in 1..{MAX_ITERATIONS}, not {self.max_iterations!r}")
        for name in ("tolerance", "max_delta", "max_dtheta", "damping", "max_angle"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float, np.number)) and math.isfinite(v) and v > 0):
                bad(f"{name} must be a positive finite number or None, not {v!r}")
        for name in ("fd_delta", "svd_rcond", "damping_min", "stall_rtol", "angle_tolerance"):
            v = getattr(self, name)
            if not (isinstance(v, (int, float, np.number)) and math.isfinite(v) and v > 0):
                bad(f"{name} must be a positive finite number, not {v!r}")
        if not (math.isfinite(self.step) and 0 < self.step <= 1):
            bad(f"step must be in (0, 1], not {self.step!r}")
        try:
            check_chain_spec(self.chain_length, "chain_length")
        except ValueError as exc:
            bad(str(exc))
        if not isinstance(self.restarts, (int, np.integer)) or self.restarts < 0:
            bad(f"restarts must be an integer >= 0, not {self.restarts!r}")
        if not isinstance(self.stall_window, (int, np.integer)) or not 2 <= self.stall_window <= L.OBJ_RING - 2:
            bad(f"stall_window must be an integer in 2..{L.OBJ_RING - 2}, not {self.stall_window!r}")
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
        elif isinstance(item, str) and (j := skel.dof_index(item)) is not None:
            out.append(j)
        elif isinstance(item, str):
            try:
                b = skel.index(item)
            except IkposeError:
                raise IKInputError(
                    f"locked: {item!r} is neither a dof name (bone.rx) nor a bone of the skeleton"
                ) from None
            sl = skel.dof_slice(b)
            out.extend(range(sl.start, sl.stop))
        else:
            raise IKInputError(f"locked: cannot read {item!r} as a dof")
    return np.asarray(sorted(set(out)), dtype=np.int64)


def _narrow(skel: Skeleton, lim: np.ndarray, unknowns: np.ndarray, bounds) -> None:
    """Intersect the ``(n, 2)`` limits of ``unknowns`` with ``bounds`` (see IKSettings)."""
    where = {int(u): j for j, u in enumerate(unknowns)}
    for item in bounds:
        try:
            dof, lo, hi = item
            lo, hi = float(lo), float(hi)
        except (TypeError, ValueError):
            raise IKInputError(f"bounds: expected (dof, low, high), not {item!r}") from None
        d = dof if isinstance(dof, (int, np.integer)) else skel.dof_index(str(dof))
        if d is None or not 0 <= int(d) < skel.n_dofs:
            raise IKInputError(f"bounds: {dof!r} is not a dof of the skeleton")
        if not lo <= hi:
            raise IKInputError(f"bounds of {dof}: low {lo} is above high {hi}")
        j = where.get(int(d))
        if j is None:
            continue
        a, b = max(lim[j, 0], lo), min(lim[j, 1], hi)
        if a > b:  # outside the file's range: keep the nearest end of it
            a = b = lim[j, 0] if lo < lim[j, 0] else lim[j, 1]
        lim[j] = (a, b)


def _bone_index(skel: Skeleton, bone, n: int, what: str) -> int:
    if isinstance(bone, str):
        try:
            return skel.index(bone)
        except IkposeError as exc:
            raise IKInputError(f"goal {n}: {exc}") from None
    if isinstance(bone, (int, np.integer)) and 0 <= int(bone) < skel.n_bones:
        return int(bone)
    raise IKInputError(f"goal {n}: bad {what} {bone!r}")


#: targets farther than this many skeleton heights from the origin are refused (they are
#: typing errors, and squaring their distances overflows)
MAX_TARGET_HEIGHTS = 1e6


def check_point(p, height: float, what: str) -> None:
    """IKInputError if point ``p (3,)`` is not finite or absurdly far (see :data:`MAX_TARGET_HEIGHTS`)."""
    t = np.asarray(p, dtype=float)
    if not np.all(np.isfinite(t)):
        raise IKInputError(f"{what} {t.tolist()} is not finite")
    if float(np.max(np.abs(t))) > MAX_TARGET_HEIGHTS * height:
        raise IKInputError(f"{what} {t.tolist()} is absurdly far: more than "
                           f"{MAX_TARGET_HEIGHTS:g} x the skeleton height ({height:.4g}) from the origin")


@dataclass(frozen=True, eq=False)
class IKProblem:
    """A compiled problem. Build with :meth:`IKProblem.build` (or :func:`make_problem`).

    ``terms`` the goal terms (posture excluded, it is not a row block), ``posture`` the
    posture term or None; for the position goals among the terms (in order): ``bones (g,)``,
    ``targets (g, 3)``, ``weights (g,)``, ``pinned (g,)``, ``reach (g,)`` (length of each
    goal's movable chain; inf with root translation), ``top_bone (g,)``. ``active (k,)`` dof
    indices that move, ``unknowns (n,)`` indices into the state ``q = [dofs, root
    translation]`` (``n = k`` or ``k + 3``), ``lower/upper (n,)`` their limits (``+-inf``
    when limits are off), ``tolerance``, ``height`` and ``model`` (the compiled arrays).
    """

    skeleton: Skeleton
    goals: tuple
    settings: IKSettings
    terms: tuple
    posture: Posture | None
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
    top_bone: np.ndarray
    model: ChainModel
    position_terms: np.ndarray  # (g,) row index of each position goal among the terms
    cfg: np.ndarray  # the kernels' settings vector
    _cache: dict = field(default_factory=dict, repr=False)

    @classmethod
    def build(cls, skel: Skeleton, goals, settings: IKSettings | None = None) -> IKProblem:
        settings = (settings or IKSettings()).validated()
        goals = tuple(goals)
        if not goals:
            raise IKInputError("an IK problem needs at least one goal")
        height = skel.height
        terms, term_bones, posture = [], [], None
        for n, g in enumerate(goals):
            if isinstance(g, Posture):
                if posture is not None:
                    raise IKInputError(f"goal {n}: one posture term per problem")
                g.check_weight(f"goal {n} (posture)")
                posture = g
                continue
            if not isinstance(g, GoalTerm):
                raise IKInputError(f"goal {n}: expected a goal term (Goal, Orientation, Aim, Pole, Posture), "
                                   f"not {type(g).__name__}")
            bones = tuple(_bone_index(skel, b, n, "bone") for b in g.bones())
            name = skel.names[bones[0]]
            g.check_weight(f"goal {n} ({name})")
            g.check_chain(f"goal {n} ({name})")
            if g.target_point() is not None:
                check_point(g.target_point(), height, f"target of {name}")
            terms.append(g)
            term_bones.append(bones)
        if not terms:
            raise IKInputError("an IK problem needs a goal besides the posture")
        pos_idx = [t for t, g in enumerate(terms) if isinstance(g, Position)]
        seen: dict[tuple, int] = {}
        for t, g in enumerate(terms):  # one goal of a kind per bone
            key = (type(g).__name__, term_bones[t][0])
            if key in seen:
                other = seen[key]
                raise IKInputError(f"goal {t} ({skel.names[key[1]]}{', pinned' if g.pinned else ''}): the bone already "
                                   f"has goal {other}{' (pinned)' if terms[other].pinned else ''}; one goal per bone")
            seen[key] = t
        # the unknowns: every term's chain, minus the locked dofs
        chosen: set[int] = set()
        for g, bones in zip(terms, term_bones, strict=False):
            for b in g.moving_bones(skel, bones, settings.chain_length):
                sl = skel.dof_slice(int(b))
                chosen.update(range(sl.start, sl.stop))
        locked = set(_resolve_locked(skel, settings.locked).tolist())
        root_dofs = range(skel.dof_slice(0).start, skel.dof_slice(0).stop)
        if not settings.root_rotation:
            locked.update(root_dofs)
        else:  # the root's rotation turns everything: it helps every goal, whatever their chains
            chosen.update(d for d in root_dofs if skel.layout.kind[d] <= 2)
        active = np.asarray(sorted(chosen - locked), dtype=np.int64)
        rt = bool(settings.root_translation) or any(term_bones[t][0] == 0 and not terms[t].pinned for t in pos_idx)
        if len(active) == 0 and not rt:
            raise IKInputError(f"nothing can move: the chains of {[skel.names[b[0]] for b in term_bones]} "
                               "have no unlocked dofs")
        dof_bone = skel.layout.bone
        moving = set(int(x) for x in dof_bone[active])
        reach, top, inner = [], [], []
        for t, (g, bones) in enumerate(zip(terms, term_bones, strict=False)):
            chain = [int(x) for x in skel.chain(bones[0])]
            movers = [x for x in chain if x in moving]
            if not movers and not rt and not g.pinned and not g.reads_dofs:
                raise IKInputError(f"goal {t} ({skel.names[bones[0]]}): no unlocked dof moves this bone (empty chain)")
            t_b = movers[-1] if movers else -1  # the topmost moving bone
            top.append(t_b)
            if rt or not isinstance(g, Position):
                reach.append(math.inf)
                inner.append(0.0)
            elif t_b < 0:
                reach.append(0.0)
                inner.append(0.0)
            else:
                upto = chain[: chain.index(t_b) + 1]
                lens = skel.lengths[upto]
                reach.append(float(np.sum(lens)))
                inner.append(max(0.0, 2.0 * float(lens.max(initial=0.0)) - float(lens.sum())))
        # pairs (goal n, pinned goal m, the longest their effector points can be apart: the
        # lengths of the bones on the tree path between them, whatever the pose; pairs whose
        # path has a stretching (tx ty tz l) dof are not bounded)
        pairs, pair_len = [], []
        stretchy = set(int(x) for x in dof_bone[skel.layout.kind > 2])
        for a in pos_idx:
            for b in pos_idx:
                if a == b or not terms[b].pinned:
                    continue
                path = set(skel.chain(term_bones[a][0]).tolist()) ^ set(skel.chain(term_bones[b][0]).tolist())
                if not path & stretchy:
                    pairs.append((a, b))
                    pair_len.append(float(np.sum(skel.lengths[sorted(path)])))
        nd = skel.n_dofs
        unknowns = np.concatenate([active, np.arange(nd, nd + 3) if rt else np.zeros(0, np.int64)]).astype(np.int64)
        lim = np.concatenate([skel.limits, np.full((3, 2), [-math.inf, math.inf])])[unknowns]
        if not settings.limits:
            lim = np.full_like(lim, math.inf) * np.array([-1.0, 1.0])
        else:
            _narrow(skel, lim, unknowns, settings.bounds)
        tol = settings.tolerance if settings.tolerance is not None else 1e-4 * height
        t_tol = [settings.angle_tolerance if g.angular else tol for g in terms]
        rows = []
        for g, bones in zip(terms, term_bones, strict=False):
            ti, tf = g.pack(skel, bones, height)
            rows.append((ti, tf, float(g.weight)))
        readers = [t for t, g in enumerate(terms) if g.reads_dofs]  # the learned prior: its own tables
        if len(readers) > 1:
            raise IKInputError(f"goal {readers[1]}: one prior term per problem")
        prior = terms[readers[0]].kernel_data(skel, readers[0], unknowns, height) if readers else None
        tscale = 0.5 * height
        p_w, p_ref = np.zeros(len(unknowns)), np.zeros(len(unknowns))
        if posture is not None:
            stiff = posture.stiffness_per_dof(skel)
            pscale = posture.scale if posture.scale is not None else POSTURE_SCALE * height
            for j, u in enumerate(unknowns):
                if u < nd:
                    p_w[j] = posture.weight * stiff[u] * pscale * pscale
                else:  # the root translation, in units of tscale
                    p_w[j] = posture.weight * float(posture.translation) * tscale * tscale
        model = ChainModel(skel, rows, term_bones, unknowns, lim[:, 0], lim[:, 1], translation_scale=tscale,
                           hard=[g.hard for g in terms], tol=t_tol, pinned=[g.pinned for g in terms],
                           posture_w=p_w, posture_ref=p_ref, reach=reach, inner=inner, top=top, pairs=pairs,
                           pair_len=pair_len, dims=[g.row_count() for g in terms], prior=prior)
        model.terms = tuple(terms)
        if posture is not None and posture.reference is not None:
            ref = posture.reference
            model.p_ref = model.posture_ref(np.concatenate([np.asarray(ref.dofs, float).reshape(nd),
                                                            np.asarray(ref.root_translation, float).reshape(3)]))
        cfg = _cfg(settings, tol, height, rt, soft=posture is not None or any(not g.hard for g in terms),
                   lean=lean_eligible(model, settings))
        for a in (lim,):
            a.setflags(write=False)
        pos = np.asarray(pos_idx, dtype=np.int64)
        return cls(
            skeleton=skel, goals=goals, settings=settings, terms=tuple(terms), posture=posture,
            bones=np.asarray([term_bones[t][0] for t in pos_idx], dtype=np.int64),
            targets=np.asarray([terms[t].target for t in pos_idx], dtype=float).reshape(-1, 3),
            weights=np.asarray([float(terms[t].weight) for t in pos_idx], dtype=float),
            pinned=np.asarray([bool(terms[t].pinned) for t in pos_idx], dtype=bool),
            active=active, unknowns=unknowns, lower=np.ascontiguousarray(lim[:, 0]),
            upper=np.ascontiguousarray(lim[:, 1]), tolerance=float(tol), height=height,
            reach=np.asarray([reach[t] for t in pos_idx], dtype=float),
            top_bone=np.asarray([top[t] for t in pos_idx], dtype=np.int64), model=model, position_terms=pos, cfg=cfg,
        )

    # -- derived ---------------------------------------------------------------------------
    @property
    def posture_follows_start(self) -> bool:
        """Whether the posture term pulls toward each solve's start pose (its reference is None)."""
        return self.posture is not None and self.posture.reference is None

    def memo(self, key: str, build):
        """What ``build()`` returns, computed once per compiled problem (shared by the
        :meth:`with_targets` copies of a drag): a method's precomputed plan."""
        value = self._cache.get(key)
        if value is None:
            value = self._cache[key] = build()
        return value

    @property
    def n_goals(self) -> int:
        """Position goals (the ones with a target point and a distance)."""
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
        return self.model.uscale

    def with_targets(self, targets) -> IKProblem:
        """The same compiled problem with new target points ``(k, 3)``, one per term that
        has one (position targets, aim and pole points), in goal order: every frame of a drag."""
        idx = [t for t, g in enumerate(self.terms) if g.target_point() is not None]
        tt = np.array(targets, dtype=float).reshape(len(idx), 3)
        names = [self.skeleton.names[int(self.model.t_i[t, 1])] for t in idx]
        for p, name in zip(tt, names, strict=False):
            check_point(p, self.height, f"target of {name}")
        terms = list(self.terms)
        t_f = self.model.t_f.copy()
        for k, t in enumerate(idx):
            terms[t] = terms[t].with_target_point(tt[k])
            t_f[t, 0:3] = tt[k]
        return self._with_terms(tuple(terms), t_f)

    def with_goals(self, goals) -> IKProblem:
        """The same compiled problem with new goal data (targets, rotations, points) for the
        same kinds of goals on the same bones, in the same order."""
        goals = tuple(goals)
        new = [g for g in goals if not isinstance(g, Posture)]
        if len(new) != len(self.terms) or any(type(a) is not type(b) for a, b in zip(new, self.terms, strict=False)):
            raise IKInputError("with_goals: the goals must be the same kinds, in the same order")
        t_f = self.model.t_f.copy()
        for t, (g, bones) in enumerate(zip(new, self.model.term_bones, strict=False)):
            if g.target_point() is not None:
                check_point(g.target_point(), self.height, f"target of {self.skeleton.names[bones[0]]}")
            t_f[t] = g.pack(self.skeleton, bones, self.height)[1]
        return self._with_terms(tuple(new), t_f)

    def _with_terms(self, terms: tuple, t_f: np.ndarray) -> IKProblem:
        pos = self.position_terms
        targets = t_f[pos, 0:3].copy()
        model = self.model.with_terms(terms, t_f)
        goals = terms if self.posture is None else terms + (self.posture,)
        # what dataclasses.replace gives (every other field shared), without re-running __init__
        # over two dozen fields: this runs on every frame of a drag and per target of a batch
        new = copy.copy(self)
        for name, value in (("goals", goals), ("terms", terms), ("targets", targets), ("model", model)):
            object.__setattr__(new, name, value)
        return new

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

    def pose(self, q: np.ndarray) -> Pose:
        nd = self.skeleton.n_dofs
        return Pose(np.array(q[..., nd:]), np.array(q[..., :nd]))

    def distances(self, q: np.ndarray) -> np.ndarray:
        """Distance of each position goal's effector to its target ``(g,)``."""
        return self.model.errors(q)[self.position_terms]

    def pivots(self, q: np.ndarray) -> np.ndarray:
        """Start of each position goal's topmost moving bone ``(g, 3)`` (the chain's root joint)."""
        fk = forward_kinematics(self.skeleton, self.pose(q))
        tb = np.where(self.top_bone >= 0, self.top_bone, 0)
        return fk.starts[tb]


def lean_eligible(model: ChainModel, s: IKSettings) -> bool:
    """Whether a problem takes the lean DLS path (:mod:`ikpose.solvers.kernels.lean_dls`),
    from its tables: hard position terms only, no posture weight, no learned prior, no pins
    first, and rows no more than unknowns."""
    ti = model.table("t_i").reshape(-1, L.N_TI)
    n = model.table("unk").size
    return bool(ti.shape[0] > 0 and np.all(ti[:, L.TI_KIND] == L.POSITION) and np.all(model.table("t_hard") != 0)
                and not np.any(model.table("p_w") > 0) and model.table("pr_i").size == 0 and not s.priority
                and 3 * ti.shape[0] <= n)


def _cfg(s: IKSettings, tol: float, height: float, root_translation: bool, *, soft: bool,
         lean: bool = False) -> np.ndarray:
    c = np.zeros(L.N_CFG)
    c[L.C_MAX_ITER] = s.max_iterations
    c[L.C_TOL] = tol
    c[L.C_STALL_WINDOW] = s.stall_window
    c[L.C_STALL_RTOL] = s.stall_rtol
    c[L.C_STEP] = s.step
    c[L.C_MAX_DELTA] = s.max_delta if s.max_delta is not None else 0.25 * height
    c[L.C_MAX_DTHETA] = s.max_dtheta if s.max_dtheta is not None else -1.0
    c[L.C_RESTARTS] = s.restarts
    c[L.C_FD_DELTA] = s.fd_delta
    c[L.C_SVD_RCOND] = s.svd_rcond
    c[L.C_DAMPING] = s.damping if s.damping is not None else -1.0
    c[L.C_DAMPING_MIN] = s.damping_min
    c[L.C_MAX_ANGLE] = s.max_angle if s.max_angle is not None else -1.0
    c[L.C_HEIGHT] = height
    c[L.C_LIMITS] = 1.0 if s.limits else 0.0
    c[L.C_ROOT_TRANS] = 1.0 if root_translation else 0.0
    c[L.C_NUDGE] = 3
    c[L.C_SETTLE] = 1.0 if soft else 0.0
    c[L.C_PRIORITY] = 1.0 if s.priority else 0.0
    c[L.C_LEAN] = 1.0 if lean else 0.0
    c[L.C_NUMERIC] = 1.0 if JacobianKind(s.jacobian) is JacobianKind.NUMERIC else 0.0
    c.setflags(write=False)
    return c


def make_problem(skel: Skeleton, goals, settings: IKSettings | None = None, **overrides) -> IKProblem:
    """``IKProblem.build(skel, goals, IKSettings(**overrides))`` (or ``settings`` with overrides)."""
    if overrides:
        settings = replace(settings or IKSettings(), **overrides)
    return IKProblem.build(skel, goals, settings)

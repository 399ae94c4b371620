"""Constraints over frame ranges, solved frame by frame through the posing layer, batched.

For each constraint its **anchor** is its range's first frame: a plant's target is where its
bone's end is there (before constraints), and a planted foot keeps its world orientation
from there (posing's pinned foot handle: it stays flat); a goal's target is its point. Its
pole is placed once, at the anchor (:func:`ikpose.posing.auto_pole`), as the GUI places a
handle's pole, so the knee's plane does not swing from frame to frame.

Its **weight** is 1 over its range, eases from 0 to 1 over the ``blend`` frames before it
and back to 0 over the ``blend`` frames after (smoothstep). Frames are grouped by which
constraints weigh on them; each group is one posing task (pinned handles with poles, limb
chains, no hyperextension, hard ASF limits, no posture pull) solved for all its frames at
once by :func:`ikpose.solvers.batch.solve_batch`, each frame starting from its own pose
before constraints. The result is blended with that pose, per dof, by the weight of the
constraint whose limb holds the dof: a fading constraint eases in without a jump, and the
blend of two in-limit poses stays in the limits.
"""

from __future__ import annotations

import collections
import time
from dataclasses import dataclass, replace

import numpy as np

from ikpose.anim.curves import ease
from ikpose.anim.model import Animation, Constraint, ConstraintKind
from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import chain_bones
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.posing.build import build_task, is_foot
from ikpose.posing.handles import Handle, RootMotion, Task
from ikpose.posing.poles import auto_pole
from ikpose.posing.preferred import bends
from ikpose.solvers.batch import solve_batch
from ikpose.solvers.goals import Orientation, Pole
from ikpose.solvers.problem import IKProblem, IKSettings

#: the method that solves the constraints (a kernel method: batched over frames)
METHOD = "dls"
#: position tolerance of the per-frame solves, times the skeleton height (the tests hold
#: plants to 1e-4 of it)
TOLERANCE = 1e-5
#: a frame's moving dofs may change this much (radians) more than its pose before constraints
#: does before it counts as a pop and is solved again from the frame before it
POP = np.radians(2.0)
#: iteration cap of a frame's solve (no restarts: each frame starts from its own pose)
MAX_ITERATIONS = 60
#: a knee or elbow straighter than this starts the solve bent this far (radians) toward its
#: preferred side, so a solve that must fold it can (a continuous function of the pose)
SEED = np.radians(5.0)


@dataclass(frozen=True, eq=False)
class Anchor:
    """What a constraint holds: ``target (3,)``, ``orientation (3, 3)`` or None, ``pole (3,)``
    or None, ``dofs`` the state entries its limb moves."""

    target: np.ndarray
    orientation: np.ndarray | None
    pole: np.ndarray | None
    dofs: np.ndarray


def state_pose(Q: np.ndarray) -> Pose:
    """The pose (batched or not) of states ``(..., n_dofs + 3)``."""
    return Pose(Q[..., -3:], Q[..., :-3])


def anchor(skel: Skeleton, c: Constraint, q: np.ndarray) -> Anchor:
    """The anchor of ``c`` from ``q (n_dofs + 3,)`` the state of its first frame before constraints."""
    b = skel.index(c.bone)
    pose = state_pose(q)
    fk = forward_kinematics(skel, pose)
    target = np.asarray(c.target, float) if c.target is not None else fk.ends[b].copy()
    orient = np.asarray(fk.R_world[b]).copy() if c.kind is ConstraintKind.PLANT and is_foot(skel, b) else None
    pole = auto_pole(skel, pose, b)
    dofs = np.concatenate([np.arange(skel.dof_slice(int(x)).start, skel.dof_slice(int(x)).stop)
                           for x in chain_bones(skel, b, "limb")]).astype(np.int64)
    return Anchor(target, orient, pole, dofs)


def weights(c: Constraint, frames: np.ndarray) -> np.ndarray:
    """``(F,)`` the constraint's weight at ``frames``: 1 over its range, smoothstep fades."""
    a, b = c.frames
    f = np.asarray(frames, dtype=float)
    w = ((f >= a) & (f <= b)).astype(float)
    if c.blend > 0:
        w = np.where(f < a, ease((f - (a - c.blend)) / c.blend), w)
        w = np.where(f > b, ease(((b + c.blend) - f) / c.blend), w)
    return w


def _handle(skel: Skeleton, c: Constraint, an: Anchor) -> Handle:
    return Handle(c.bone, tuple(an.target.tolist()), pinned=True,
                  orientation=None if an.orientation is None else an.orientation.tolist(),
                  pole=None if an.pole is None else tuple(an.pole.tolist()), chain="limb")


def _seeded(skel: Skeleton, Q: np.ndarray, moving: set) -> np.ndarray:
    """``Q`` with every nearly straight knee or elbow whose dofs move bent :data:`SEED` toward
    its preferred side (``max(side * value, SEED)``: continuous in the pose)."""
    out = Q
    for bd in bends(skel):
        for d, pref in zip(bd.dofs, bd.preferred, strict=True):
            if d in moving and pref != 0.0:
                s = float(np.sign(pref))
                lo, hi = skel.limits[d]
                seed = min(SEED, abs(hi if s > 0 else lo))
                if out is Q:
                    out = Q.copy()
                out[:, d] = s * np.maximum(s * out[:, d], seed)
    return out


def _soft_orientation(problem: IKProblem) -> IKProblem:
    """The first pass: the pins first and the orientation holds soft in their null space
    (``priority``): where a flat foot cannot be kept (the hips have moved on past it) the
    foot stays put and tilts as little as it must, as a real foot rolls onto its ball, and
    the pose stays a continuous function of the frame. No pole where an orientation is held
    (the foot's frame and the no-hyperextension bounds already fix the knee: three rows less)."""
    if not any(isinstance(t, Orientation) for t in problem.terms):
        return problem
    goals = [replace(t, pinned=False, weight=1.0) if isinstance(t, Orientation) else t
             for t in problem.terms if not isinstance(t, Pole)]
    return IKProblem.build(problem.skeleton, goals, replace(problem.settings, priority=True))


def _position_only(problem: IKProblem) -> IKProblem | None:
    """The second pass, for the few frames whose first pass stopped short of the position
    (stalled on the orientation): the position alone, with the pole, from the first pass's
    pose (a small correction). None if there is no orientation."""
    if not any(isinstance(t, Orientation) for t in problem.terms):
        return None
    goals = [t for t in problem.terms if not isinstance(t, Orientation)]
    return IKProblem.build(problem.skeleton, goals, problem.settings)


def clusters(anchors: list) -> list[list[int]]:
    """Groups (indices into ``anchors``) of constraints whose limbs share dofs: each group is
    one solve (limb chains stop at the trunk and the root stays, so groups are independent)."""
    out: list[tuple[set, list]] = []
    for k, an in enumerate(anchors):
        d = set(int(x) for x in an.dofs)
        hit = [c for c in out if c[0] & d]
        for c in hit:
            d |= c[0]
            out.remove(c)
        out.append((d, sorted([k] + [m for c in hit for m in c[1]])))
    return [c[1] for c in out]


def _batch(problem: IKProblem, starts: np.ndarray):
    targets = problem.model.t_f[problem.position_terms, 0:3]
    T = np.broadcast_to(targets, (len(starts),) + targets.shape)
    res = solve_batch(problem, T, Pose(starts[:, -3:], starts[:, :-3]), method=METHOD)
    return T, res, np.concatenate([res.poses.dofs, res.poses.root_translation], axis=1)


@dataclass(frozen=True, eq=False)
class ClusterSolve:
    """One cluster's problems: ``first`` (soft orientation, no pole), ``second`` (position
    and pole, for frames where the first falls short; None without an orientation)."""

    first: IKProblem
    second: IKProblem | None


#: clusters' problems kept between bakes (the timeline re-bakes after every edit; most edits
#: leave the plants' anchors where they were): {key: (skeleton, ClusterSolve)}
_BUILT: collections.OrderedDict = collections.OrderedDict()
_BUILT_KEPT = 64


def cluster_solve(skel: Skeleton, task: Task, q: np.ndarray, settings: IKSettings) -> ClusterSolve:
    """The problems of ``task`` (one cluster's pinned handles), built from state ``q`` (its
    seeding is not used: each frame starts from its own pose), or the ones built before for
    the same handles on the same skeleton."""
    key = (id(skel), task.handles, settings)
    hit = _BUILT.get(key)
    if hit is not None and hit[0] is skel:
        _BUILT.move_to_end(key)
        return hit[1]
    built = build_task(skel, state_pose(q), task, METHOD, aids=True, base=settings)
    out = ClusterSolve(_soft_orientation(built.problem), _position_only(built.problem))
    _BUILT[key] = (skel, out)
    while len(_BUILT) > _BUILT_KEPT:
        _BUILT.popitem(last=False)
    return out


def solve_cluster(cs: ClusterSolve, Q: np.ndarray, frames: np.ndarray) -> tuple[np.ndarray, float]:
    """``cs`` solved on every frame of ``Q (R, n_dofs + 3)`` (each from its own pose;
    ``frames (R,)`` their numbers): ``(states (R, n_dofs + 3), ms in solve_batch)``."""
    first = cs.first
    starts = _seeded(first.skeleton, Q, set(int(d) for d in first.active))
    t0 = time.perf_counter()
    T, res, ik = _batch(first, starts)
    ik, res = _follow(first, T, starts, ik, res, frames)  # no frame pops
    bad = np.flatnonzero(res.error > first.tolerance)
    if len(bad) and cs.second is not None:
        _, res2, q2 = _batch(cs.second, ik[bad])
        better = res2.error < res.error[bad]
        ik[bad[better]] = q2[better]
        err = res.error.copy()
        err[bad[better]] = res2.error[better]
        res = res._replace(error=err, converged=err <= first.tolerance)
        first = cs.second
    ik = _retry(first, T, starts, ik, res, frames)
    return ik, (time.perf_counter() - t0) * 1e3


def _follow(problem: IKProblem, T: np.ndarray, starts: np.ndarray, ik: np.ndarray, res, frames: np.ndarray):
    """Frames that pop, solved again one after another, each from the solution of the frame
    before it, so they follow one continuous path. A frame pops when its moving dofs jump
    from the frame before by :data:`POP` more than its own pose does: where the foot cannot
    stay flat the pose is a compromise, and a solve from each frame's own pose may land on
    another compromise than its neighbour's. A re-solved
    frame is kept if it converged, or if, not converged either way, it is nearer the frame
    before; the following frame is then looked at again. Returns ``(ik, res)`` with the new
    errors."""
    n = len(frames)
    if n < 2:
        return ik, res
    moving = np.asarray(problem.active, dtype=np.int64)
    ik, err, conv = ik.copy(), res.error.copy(), np.asarray(res.converged, bool).copy()
    adjacent = np.r_[False, np.diff(frames) == 1]
    own = np.r_[0.0, np.abs(np.diff(starts[:, moving], axis=0)).max(axis=1)]

    def pops(r: int) -> bool:
        return bool(adjacent[r] and np.abs(ik[r, moving] - ik[r - 1, moving]).max() > own[r] + POP)

    jump = np.r_[0.0, np.abs(np.diff(ik[:, moving], axis=0)).max(axis=1)]
    todo = np.flatnonzero(adjacent & (jump > own + POP))
    r, k = 0, 0
    while k < len(todo):
        r = max(r, int(todo[k]))
        k += 1
        while r < n and pops(r):
            start = starts[r:r + 1].copy()
            start[:, moving] = ik[r - 1, moving]
            one = solve_batch(problem, T[r:r + 1], Pose(start[:, -3:], start[:, :-3]), method=METHOD)
            q = np.concatenate([one.poses.dofs[0], one.poses.root_translation[0]])
            before = np.abs(ik[r, moving] - ik[r - 1, moving]).max()
            if one.converged[0] or (not conv[r] and np.abs(q[moving] - ik[r - 1, moving]).max() < before):
                ik[r] = q  # (a position it left short, the position-only pass finishes from here)
                err[r], conv[r] = one.error[0], bool(one.converged[0])
            r += 1
            if r < n and not pops(r):
                break
        while k < len(todo) and todo[k] < r:
            k += 1
    return ik, res._replace(error=err, converged=conv)


def _retry(problem: IKProblem, T: np.ndarray, starts: np.ndarray, ik: np.ndarray, res,
           frames: np.ndarray) -> np.ndarray:
    """Frames whose solve fell short solved again from their own pose with the moving dofs
    of the solution of the frame next to them (the one before, else after: the motion is
    coherent); the better of the two kept."""
    bad = np.flatnonzero(res.error > problem.tolerance)
    if not len(bad) or len(ik) < 2:
        return ik
    good = res.error <= problem.tolerance
    src = np.where(bad > 0, bad - 1, bad + 1)
    ok = good[src] & (np.abs(frames[src] - frames[bad]) == 1)
    bad, src = bad[ok], src[ok]
    if not len(bad):
        return ik
    moving = np.asarray(problem.active, dtype=np.int64)
    start = starts[bad].copy()
    start[:, moving] = ik[src][:, moving]
    again = solve_batch(problem, T[bad], Pose(start[:, -3:], start[:, :-3]), method=METHOD)
    better = again.error < res.error[bad]
    out = ik.copy()
    q = np.concatenate([again.poses.dofs, again.poses.root_translation], axis=1)
    out[bad[better]] = q[better]
    return out


@dataclass(frozen=True)
class SolveStats:
    """``frames_solved`` (frames with a constraint on them), ``solve_ms`` (the solves, in
    solve_batch), ``groups`` (solves: one per set of active constraints and limb cluster)."""

    frames_solved: int
    solve_ms: float
    groups: int


def _active_span(c: Constraint, frames: np.ndarray) -> tuple[int, int]:
    """Rows ``[lo, hi)`` of sorted ``frames`` where ``c`` weighs (its range and the inside of its fades)."""
    first, last = (c.frames[0] - c.blend + 1, c.frames[1] + c.blend - 1) if c.blend else c.frames
    return int(np.searchsorted(frames, first, "left")), int(np.searchsorted(frames, last, "right"))


def _segments(spans: list[tuple[int, int]]) -> dict[tuple, list[tuple[int, int]]]:
    """``{members on (indices into spans): [(lo, hi) rows]}``: the rows cut where any span
    starts or ends, grouped by the spans that cover them."""
    cuts = sorted({x for lo, hi in spans if hi > lo for x in (lo, hi)})
    out: dict[tuple, list] = {}
    for lo, hi in zip(cuts[:-1], cuts[1:], strict=True):
        on = tuple(j for j, (a, b) in enumerate(spans) if a <= lo and hi <= b)
        if on:
            out.setdefault(on, []).append((lo, hi))
    return out


def constrain(anim: Animation, frames: np.ndarray, Q: np.ndarray, anchors: dict) -> tuple[np.ndarray, SolveStats]:
    """``Q (F, n_dofs + 3)`` the states at ``frames`` before constraints -> after them, with
    ``anchors`` ``{constraint index: Anchor}`` of every constraint that reaches them.

    Constraints whose limbs share no dofs are solved apart (limb chains stop at the trunk and
    the root stays), each over every frame it reaches in one batch, so another constraint
    starting or ending elsewhere never splits its frames (and its path stays continuous);
    constraints on one limb are solved together, a batch per set of them that is on. Only
    the frames a constraint reaches are looked at (a long clip with a thousand plants)."""
    skel = anim.skeleton
    frames = np.asarray(frames, dtype=np.int64)
    order = np.argsort(frames, kind="stable")
    if np.any(order != np.arange(len(frames))):  # work on sorted frames, hand back in the caller's order
        out, stats = constrain(anim, frames[order], Q[order], anchors)
        back = np.empty_like(order)
        back[order] = np.arange(len(order))
        return out[back], stats
    idx = list(anchors)
    spans = [_active_span(anim.constraints[i], frames) for i in idx]
    if not any(hi > lo for lo, hi in spans):
        return Q.copy(), SolveStats(0, 0.0, 0)
    settings = IKSettings(tolerance=TOLERANCE * skel.height, max_iterations=MAX_ITERATIONS, restarts=0)
    ik = Q.copy()
    w = np.zeros_like(Q)
    touched = np.zeros(len(frames), dtype=bool)
    solve_ms, groups = 0.0, 0
    for cl in clusters([anchors[i] for i in idx]):
        for on, parts in _segments([spans[j] for j in cl]).items():
            rows = np.concatenate([np.arange(lo, hi) for lo, hi in parts])
            members = [idx[cl[j]] for j in on]
            cs = _cluster_solve(skel, anim, anchors, members, Q[rows[0]], settings)
            q, ms = solve_cluster(cs, Q[rows], frames[rows])
            solve_ms += ms
            d = np.unique(np.concatenate([anchors[i].dofs for i in members]))
            ik[np.ix_(rows, d)] = q[:, d]
            touched[rows] = True
            groups += 1
        for j in cl:
            lo, hi = spans[j]
            if hi > lo:
                d = anchors[idx[j]].dofs
                wj = weights(anim.constraints[idx[j]], frames[lo:hi])
                w[lo:hi, d] = np.maximum(w[lo:hi, d], wj[:, None])
    out = np.where(w >= 1.0, ik, np.where(w <= 0.0, Q, Q + w * (ik - Q)))
    return out, SolveStats(int(touched.sum()), solve_ms, groups)


def _cluster_solve(skel: Skeleton, anim: Animation, anchors: dict, members: list, q: np.ndarray,
                   settings: IKSettings) -> ClusterSolve:
    task = Task(tuple(_handle(skel, anim.constraints[i], anchors[i]) for i in members), RootMotion.NONE, "limb",
                posture=0.0)
    return cluster_solve(skel, task, q, settings)

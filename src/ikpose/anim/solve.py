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


def cluster_solve(skel: Skeleton, task: Task, q: np.ndarray, settings: IKSettings) -> ClusterSolve:
    """The problems of ``task`` (one cluster's pinned handles), built from state ``q``."""
    built = build_task(skel, state_pose(q), task, METHOD, aids=True, base=settings)
    return ClusterSolve(_soft_orientation(built.problem), _position_only(built.problem))


def solve_cluster(cs: ClusterSolve, Q: np.ndarray, frames: np.ndarray) -> tuple[np.ndarray, float]:
    """``cs`` solved on every frame of ``Q (R, n_dofs + 3)`` (each from its own pose;
    ``frames (R,)`` their numbers): ``(states (R, n_dofs + 3), ms in solve_batch)``."""
    first = cs.first
    starts = _seeded(first.skeleton, Q, set(int(d) for d in first.active))
    t0 = time.perf_counter()
    T, res, ik = _batch(first, starts)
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


def constrain(anim: Animation, frames: np.ndarray, Q: np.ndarray, anchors: dict) -> tuple[np.ndarray, SolveStats]:
    """``Q (F, n_dofs + 3)`` the states at ``frames`` before constraints -> after them, with
    ``anchors`` ``{constraint index: Anchor}`` of every constraint that reaches them."""
    skel = anim.skeleton
    out = Q.copy()
    idx = [i for i in anchors]
    if not idx:
        return out, SolveStats(0, 0.0, 0)
    W = np.array([weights(anim.constraints[i], frames) for i in idx])  # (C, F)
    active = W > 0
    if not active.any():
        return out, SolveStats(0, 0.0, 0)
    code = np.packbits(active, axis=0).T.copy()  # (F, bytes): one row per frame's active set
    keys, inverse = np.unique(code.view([("", code.dtype)] * code.shape[1]).ravel(), return_inverse=True)
    settings = IKSettings(tolerance=TOLERANCE * skel.height, max_iterations=MAX_ITERATIONS, restarts=0)
    solved, solve_ms, groups = 0, 0.0, 0
    built: dict[tuple, ClusterSolve] = {}  # a cluster's problems serve every group it is in
    for g in range(len(keys)):
        rows = np.flatnonzero(inverse == g)
        on = [k for k in range(len(idx)) if active[k, rows[0]]]
        if not on:
            continue
        ik = Q[rows].copy()
        for cl in clusters([anchors[idx[k]] for k in on]):
            ks = [on[j] for j in cl]
            key = tuple(idx[k] for k in ks)
            if key not in built:
                task = Task(tuple(_handle(skel, anim.constraints[i], anchors[i]) for i in key),
                            RootMotion.NONE, "limb", posture=0.0)
                built[key] = cluster_solve(skel, task, Q[rows[0]], settings)
            q, ms = solve_cluster(built[key], Q[rows], frames[rows])
            solve_ms += ms
            d = np.unique(np.concatenate([anchors[idx[k]].dofs for k in ks]))
            ik[:, d] = q[:, d]
            groups += 1
        w = np.zeros((len(rows), Q.shape[1]))
        for k in on:
            d = anchors[idx[k]].dofs
            w[:, d] = np.maximum(w[:, d], W[k, rows][:, None])
        q0 = Q[rows]
        out[rows] = np.where(w >= 1.0, ik, np.where(w <= 0.0, q0, q0 + w * (ik - q0)))
        solved += len(rows)
    return out, SolveStats(solved, solve_ms, groups)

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
from ikpose.solvers.goals import Orientation
from ikpose.solvers.problem import IKProblem, IKSettings

#: the method that solves the constraints (a kernel method: batched over frames)
METHOD = "dls"
#: position tolerance of the per-frame solves, times the skeleton height
TOLERANCE = 1e-6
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


def _position_first(problem: IKProblem) -> IKProblem:
    """``problem`` with its orientation holds soft and the pins first (``priority``): where
    a flat foot cannot be kept (the hips have moved on past it) the foot stays put and
    tilts, as a real foot rolls onto its ball, rather than both giving way."""
    if not any(isinstance(t, Orientation) for t in problem.terms):
        return problem
    goals = [replace(t, pinned=False, weight=1.0) if isinstance(t, Orientation) else t for t in problem.terms]
    return IKProblem.build(problem.skeleton, goals, replace(problem.settings, priority=True))


def _retry(problem: IKProblem, T: np.ndarray, starts: np.ndarray, ik: np.ndarray, res,
           rows: np.ndarray) -> tuple[np.ndarray, float]:
    """Frames whose solve fell short solved again from their own pose with the moving dofs
    of the solution of the frame next to them (the one before, else after: the motion is
    coherent); the better of the two kept."""
    bad = np.flatnonzero(~res.converged)
    if not len(bad) or len(rows) < 2:
        return ik, 0.0
    good = res.converged
    src = np.where(bad > 0, bad - 1, bad + 1)
    ok = good[src] & (np.abs(rows[src] - rows[bad]) == 1)
    bad, src = bad[ok], src[ok]
    if not len(bad):
        return ik, 0.0
    t0 = time.perf_counter()
    moving = np.asarray(problem.active, dtype=np.int64)
    start = starts[bad].copy()
    start[:, moving] = ik[src][:, moving]
    again = solve_batch(problem, T[bad], Pose(start[:, -3:], start[:, :-3]), method=METHOD)
    better = again.error < res.error[bad]
    out = ik.copy()
    q = np.concatenate([again.poses.dofs, again.poses.root_translation], axis=1)
    out[bad[better]] = q[better]
    return out, (time.perf_counter() - t0) * 1e3


@dataclass(frozen=True)
class SolveStats:
    """``frames_solved`` (frames with a constraint on them), ``solve_ms`` (in solve_batch),
    ``groups`` (one task each)."""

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
    settings = IKSettings(tolerance=TOLERANCE * skel.height, max_iterations=100)
    solved, solve_ms, groups = 0, 0.0, 0
    for g in range(len(keys)):
        rows = np.flatnonzero(inverse == g)
        on = [k for k in range(len(idx)) if active[k, rows[0]]]
        if not on:
            continue
        cons = [anim.constraints[idx[k]] for k in on]
        task = Task(tuple(_handle(skel, c, anchors[idx[k]]) for c, k in zip(cons, on, strict=True)), RootMotion.NONE,
                    "limb", posture=0.0)
        built = build_task(skel, state_pose(Q[rows[0]]), task, METHOD, aids=True, base=settings)
        problem = _position_first(built.problem)
        moving = set(int(d) for d in problem.active)
        starts = _seeded(skel, Q[rows], moving)
        targets = problem.model.t_f[problem.position_terms, 0:3]
        T = np.broadcast_to(targets, (len(rows),) + targets.shape)
        t0 = time.perf_counter()
        res = solve_batch(problem, T, Pose(starts[:, -3:], starts[:, :-3]), method=METHOD)
        solve_ms += (time.perf_counter() - t0) * 1e3
        ik = np.concatenate([res.poses.dofs, res.poses.root_translation], axis=1)
        ik, t_ms = _retry(problem, T, starts, ik, res, rows)
        solve_ms += t_ms
        w = np.zeros((len(rows), Q.shape[1]))
        for k in on:
            d = anchors[idx[k]].dofs
            w[:, d] = np.maximum(w[:, d], W[k, rows][:, None])
        q0 = Q[rows]
        out[rows] = np.where(w >= 1.0, ik, np.where(w <= 0.0, q0, q0 + w * (ik - q0)))
        solved += len(rows)
        groups += 1
    return out, SolveStats(solved, solve_ms, groups)

"""The per-frame foot-lock solve of a clean-up (Kovar, Schreiner and Gleicher 2002).

Each contact of a foot point is locked at its mean position over the contact. Inside a
contact the point's correction is the lock less where the clip has it; for ``blend`` frames
before and after, the correction at the contact's first (last) frame fades in (out) with a
smooth ease; between two contacts closer than two blends the correction eases from one to
the next. A point outside its own contact rides with its partner (the heel with a planted
toe), and the two are kept as far apart as the foot is long (:func:`lock_targets`).

Where a leg cannot reach its corrected ankle, and then by what the feet still miss after a
solve, the hips move by at most ``max_hips`` (a fraction of the skeleton's height), smoothed
over the blend (:mod:`ikpose.anim.reach`); the solve moves each leg's limb chain (a posing
task of pinned handles, :func:`plant_problem`, solved by the damped least-squares kernel
through :func:`~ikpose.solvers.batch.solve_batch`, each frame from its own pose) on the
frames where its targets differ from the clip. A clip already outside its ASF limits on a
leg dof may stay as far out as it was on each frame, no further (clamping it in would snap).
Around a frame the solve fell short on, or a pop (the knee found another way), the leg's
change from the clip is eased over a few frames.

The animation layer's plant bake (:func:`ikpose.anim.bake`) can solve the same locks as
plants (``CleanSettings(solver="bake")``): it removes more sliding but bends the legs much
further from the clip, jumps on about half the shared clips and is about five times slower
(docs/cleanup.md has the numbers). This solve takes the per-frame targets
(:func:`lock_targets`) and gives a batch of poses; either stands behind
:func:`ikpose.anim.cleanup.clean_clip`.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ikpose.anim.reach import HipsMove, leg_reach, reach_need, smooth_offsets, within_reach
from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import limbs
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.posing.build import build_task
from ikpose.posing.handles import Handle, RootMotion, Task
from ikpose.solvers.batch import solve_batch
from ikpose.solvers.problem import IKProblem, IKSettings


def ease(s: np.ndarray) -> np.ndarray:
    """Smoothstep ``3s^2 - 2s^3`` of ``s`` clipped to [0, 1]: no velocity jump at either end."""
    s = np.clip(s, 0.0, 1.0)
    return s * s * (3.0 - 2.0 * s)


@dataclass(frozen=True)
class Lock:
    """One contact of foot point ``point`` (an index into the clip's foot points) locked at
    ``target (3,)`` (x and z used; the height follows the clip) on frames ``first..last``
    (0-based, inclusive), fading over ``blend`` frames either side."""

    point: int
    first: int
    last: int
    target: tuple
    blend: int


def locks_from_contacts(contacts, positions: np.ndarray, blend: int) -> list[Lock]:
    """A :class:`Lock` at each contact's mean position (``positions (F, P, 3)``)."""
    out = []
    for k, intervals in enumerate(contacts.intervals):
        for a, b in intervals:
            mean = positions[a:b + 1, k].mean(axis=0)
            out.append(Lock(k, int(a), int(b), tuple(float(x) for x in mean), int(blend)))
    return out


def rigid_locks(points, positions: np.ndarray, locks: list[Lock], sweeps: int = 4) -> list[Lock]:
    """``locks`` with each pair of one leg's locks that overlap in time (the ankle and the toes
    down together: a flat foot) moved apart or together along their line, half each, until
    they are as far apart as the foot is long (``positions (F, P, 3)``): each point's mean
    over its own contact is a little off the rigid foot, and the solve cannot meet both."""
    out = list(locks)
    for leg in dict.fromkeys(p.leg for p in points):
        mine = [k for k, p in enumerate(points) if p.leg == leg]
        if len(mine) != 2:
            continue
        a, b = mine
        length = float(np.median(np.linalg.norm(positions[:, b] - positions[:, a], axis=-1)))
        pairs = [(i, j) for i, la in enumerate(out) if la.point == a for j, lb in enumerate(out)
                 if lb.point == b and la.first <= lb.last and lb.first <= la.last]
        for _ in range(sweeps if pairs else 0):
            for i, j in pairs:
                ta, tb = np.array(out[i].target, float), np.array(out[j].target, float)
                v = tb - ta
                d = float(np.linalg.norm(v))
                half = 0.5 * (length - d) * v / max(d, 1e-12)
                out[i] = replace(out[i], target=tuple(float(x) for x in ta - half))
                out[j] = replace(out[j], target=tuple(float(x) for x in tb + half))
    return out


def held_frames(locks: list[Lock], F: int, P: int) -> np.ndarray:
    """``(F, P)`` bool: the frames of each point's own contacts (not their blends)."""
    out = np.zeros((F, P), bool)
    for lk in locks:
        out[lk.first:lk.last + 1, lk.point] = True
    return out


def point_corrections(positions: np.ndarray, locks: list[Lock], catch_up: float | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """``(raw (F, P, 3), weight (F, P))``: each point's horizontal correction toward its locks
    and how much of it applies (1 in a contact and between close ones, eased in the blends).
    Between two contacts of a point closer than two blends the correction eases from one lock
    to the next over the gap; ``catch_up`` (raw units per frame, None: no bound) bounds how
    fast: where the gap is too short for the change (a clip that drifts on a long contact, a
    glitch that splits one), the ease reaches into both contacts, a little slide there
    rather than a snap in the gap."""
    F, P, _ = positions.shape
    raw = np.zeros((F, P, 3))
    w = np.zeros((F, P))
    t = np.arange(F)

    def corr(lk: Lock, f) -> np.ndarray:
        return np.array(lk.target, float) - positions[f, lk.point]

    for k in range(P):
        mine = sorted((lk for lk in locks if lk.point == k), key=lambda lk: lk.first)
        for lk in mine:
            raw[lk.first:lk.last + 1, k], w[lk.first:lk.last + 1, k] = corr(lk, np.arange(lk.first, lk.last + 1)), 1.0
        for i, lk in enumerate(mine):
            a, b = lk.first, lk.last
            nxt = mine[i + 1] if i + 1 < len(mine) else None
            if nxt is not None and nxt.first - b - 1 <= lk.blend + nxt.blend:  # ease from this lock to the next
                s0, e0 = b, nxt.first
                if catch_up:
                    need = int(np.ceil(np.linalg.norm(corr(nxt, e0) - corr(lk, s0)) / catch_up))
                    ext = min(max(0, -(-(need - (e0 - s0)) // 2)), (b - a) // 2, (nxt.last - nxt.first) // 2)
                    s0, e0 = s0 - ext, e0 + ext
                gap = np.arange(s0 + 1, e0)
                s = ease((gap - s0) / (e0 - s0))[:, None]
                raw[gap, k], w[gap, k] = corr(lk, s0) * (1 - s) + corr(nxt, e0) * s, 1.0
                continue
            if lk.blend > 0:
                after = t[b + 1:b + 1 + lk.blend]
                fade = ease(1.0 - (after - b) / (lk.blend + 1))
                raw[after, k], w[after, k] = corr(lk, b), np.maximum(w[after, k], fade)
            if nxt is not None and nxt.blend > 0:
                before = t[max(0, nxt.first - nxt.blend):nxt.first]
                fade = ease(1.0 - (nxt.first - before) / (nxt.blend + 1))
                raw[before, k], w[before, k] = corr(nxt, nxt.first), fade
        if mine and mine[0].blend > 0:
            first = mine[0]
            before = t[max(0, first.first - first.blend):first.first]
            fade = ease(1.0 - (first.first - before) / (first.blend + 1))
            raw[before, k], w[before, k] = corr(first, first.first), fade
    return raw, w


def lock_targets(points, positions: np.ndarray, locks: list[Lock], catch_up: float | None = None
                 ) -> tuple[np.ndarray, np.ndarray]:
    """``(targets (F, P, 3), moved (F, P) bool)``: where each foot point goes on each frame,
    and whether that differs from the clip. A point outside its own locks rides with its leg
    partner's correction (the heel with a planted toe); then the two points of a leg are
    moved along the line between them, the one held less the more, until they are as far
    apart as on the clip's frame (the foot is rigid: two locks at means of different frames
    would stretch or squash it). A point in its own contact is held before one that is only
    fading in or out (the toes stay while the heel lifts: the ankle rolls about them)."""
    raw, w = point_corrections(positions, locks, catch_up)
    held = held_frames(locks, *w.shape)
    own = raw * w[..., None]
    corr = own.copy()
    for k, p in enumerate(points):
        for j, q in enumerate(points):
            if j != k and q.leg == p.leg:
                corr[:, k] += (1.0 - w[:, k])[:, None] * own[:, j]
    targets = positions + corr
    for leg in dict.fromkeys(p.leg for p in points):
        mine = [k for k, p in enumerate(points) if p.leg == leg]
        if len(mine) != 2:
            continue
        a, b = mine
        length = np.linalg.norm(positions[:, b] - positions[:, a], axis=-1)
        v = targets[:, b] - targets[:, a]
        d = np.linalg.norm(v, axis=-1)
        u = v / np.maximum(d, 1e-12)[:, None]
        stretch = (length - d)[:, None] * u  # what the pair must lengthen by, along their line
        one = held[:, a] != held[:, b]  # one down, its partner fading: the one down stays
        wa = np.where(one, held[:, a], w[:, a]).astype(float)
        wb = np.where(one, held[:, b], w[:, b]).astype(float)
        share_b = np.where(wa + wb > 0, wa / np.maximum(wa + wb, 1e-12), 0.5)[:, None]
        targets[:, b] += share_b * stretch
        targets[:, a] -= (1.0 - share_b) * stretch
    moved = np.abs(targets - positions).max(axis=-1) > 0
    return targets, moved


#: how near a foot point must come to its target, times the skeleton's height
TOLERANCE = 1e-5
def widened(skel: Skeleton, poses: Pose, dofs: np.ndarray) -> Skeleton:
    """``skel`` with the limits of ``dofs`` widened to take in the clip's own range."""
    lim = np.array(skel.limits, dtype=float)
    v = np.atleast_2d(poses.dofs)[:, dofs]
    lim[dofs, 0] = np.minimum(lim[dofs, 0], v.min(axis=0))
    lim[dofs, 1] = np.maximum(lim[dofs, 1], v.max(axis=0))
    return replace(skel, limits=lim)


@dataclass(frozen=True)
class SolveStats:
    """What the foot-lock solve did: ``frames`` solved (per leg, summed), ``time_ms`` in the
    kernels, ``iterations`` (mean), ``unmet`` frames whose targets were not met to tolerance."""

    frames: int
    time_ms: float
    iterations: float
    unmet: int


def plant_problem(skel: Skeleton, poses: Pose, bones: list[str], max_iterations: int) -> IKProblem:
    """The posing task of one leg's planted points: a pinned handle on each bone's end, limb
    chains, the root still, no aids (no pole, posture or seeded bend: each frame starts from
    its own pose, which already bends the knee its way), as one problem for every frame."""
    task = Task(tuple(Handle(b, (0.0, 0.0, 0.0), pinned=True, chain="limb") for b in bones), RootMotion.NONE,
                "limb", posture=0.0)
    base = IKSettings(max_iterations=max_iterations, restarts=0, tolerance=TOLERANCE * skel.height)
    first = Pose(np.asarray(poses.root_translation)[0], np.asarray(poses.dofs)[0])
    return build_task(skel, first, task, "dls", aids=False, base=base).problem


@dataclass(frozen=True, eq=False)
class LegPlan:
    """One leg's solve, built once for every pass: ``name``, its foot ``points`` (indices),
    the ``dofs`` of its limb chain and the ``problem`` (:func:`plant_problem`)."""

    name: str
    points: tuple
    dofs: np.ndarray
    problem: IKProblem
    bones: tuple = ()


def leg_plans(skel: Skeleton, poses: Pose, points, max_iterations: int = 30) -> list[LegPlan]:
    """A :class:`LegPlan` for every leg with foot points."""
    out = []
    for leg in [m for m in limbs(skel) if m.kind == "leg"]:
        mine = tuple(k for k, p in enumerate(points) if p.leg == leg.name)
        if not mine:
            continue
        dofs = np.concatenate([np.arange(skel.dof_slice(b).start, skel.dof_slice(b).stop)
                               for b in leg.chain]).astype(np.int64)
        bones = tuple(skel.names[points[k].bone] for k in mine)
        problem = plant_problem(widened(skel, poses, dofs), poses, list(bones), max_iterations)
        out.append(LegPlan(leg.name, mine, dofs, problem, bones))
    return out


def solve_locks(skel: Skeleton, poses: Pose, points, targets: np.ndarray, moved: np.ndarray,
                hips: np.ndarray | None = None, *, plans: list | None = None, max_iterations: int = 30,
                smooth: int = 6, previous: dict | None = None, only: np.ndarray | None = None
                ) -> tuple[Pose, SolveStats, dict]:
    """The clip ``poses`` with the root moved by ``hips (F, 3)`` and each leg's limb chain
    solved toward its foot points' ``targets (F, P, 3)`` on the frames where they ``moved
    (F, P)`` (or the hips did). Around frames whose targets the leg could not meet, its
    change from the clip is smoothed over ``smooth`` frames (:func:`smoothed_near`).
    ``previous`` (the third value of an earlier call) and ``only (F,)``: solve again only
    those frames, keep the earlier solve elsewhere. Returns ``(poses, stats, raw)``, ``raw``
    ``{leg: (change (F, n), short (F,))}`` before smoothing."""
    out = Pose(np.array(poses.root_translation, float), np.array(poses.dofs, float))
    if hips is not None:
        out.root_translation[:] += hips
    hips_moved = np.zeros(len(targets), bool) if hips is None else np.abs(hips).max(axis=-1) > 0
    plans = leg_plans(skel, poses, points, max_iterations) if plans is None else plans
    frames, time_ms, iters, unmet = 0, 0.0, 0.0, 0
    raw = {}
    for plan in plans:
        mine, dofs = list(plan.points), plan.dofs
        orig = np.asarray(poses.dofs)[:, dofs]
        todo = moved[:, mine].any(axis=1) | hips_moved
        if previous is not None and plan.name in previous:
            change, short = (x.copy() for x in previous[plan.name])
            change[~todo], short[~todo] = 0.0, False
        else:
            change, short = np.zeros_like(orig), np.zeros(len(orig), bool)
        rows = np.flatnonzero(todo if only is None or previous is None else todo & only)
        if len(rows):
            start = Pose(out.root_translation[rows], out.dofs[rows])
            res = solve_batch(plan.problem, targets[rows][:, mine], start, method="dls")
            change[rows] = np.array(res.poses.dofs[:, dofs]) - orig[rows]
            short[rows] = ~res.converged
            frames += len(rows)
            time_ms += res.time_ms
            iters += float(res.iterations.sum())
            for fr, res in within_own_limits(skel, plan, out, orig, change, rows, targets[:, mine], max_iterations):
                change[fr] = np.array(res.poses.dofs[:, dofs]) - orig[fr]
                short[fr] = ~res.converged
                frames += len(fr)
                time_ms += res.time_ms
                iters += float(res.iterations.sum())
        raw[plan.name] = (change, short)
        unmet += int(short.sum())
        eased = smoothed_near(change, short | popped(change) | faster(orig, change), smooth)
        lim = np.asarray(skel.limits)[dofs]
        # no value further outside the ASF limits than the clip's own on that frame
        solved = np.clip(orig + eased, np.minimum(lim[:, 0], orig), np.maximum(lim[:, 1], orig))
        out.dofs[:, dofs] = np.where(eased != 0.0, solved, out.dofs[:, dofs])
    return out, SolveStats(frames, time_ms, iters / max(frames, 1), unmet), raw


#: the step (radians) the frames' own limits are rounded inward by, to share a problem
LIMIT_STEP = np.radians(1.0)


def within_own_limits(skel: Skeleton, plan: LegPlan, start: Pose, orig: np.ndarray, change: np.ndarray,
                      rows: np.ndarray, targets: np.ndarray, max_iterations: int):
    """Solve again, within each frame's own limits, the ``rows`` whose solve (``orig + change
    (F, n)``, the leg's dofs) went further outside the ASF limits than the clip is on that
    frame: the plan's problem takes in the clip's range over every frame, but each frame may
    only keep its own excess (clamping the solve afterwards would leave the foot off its lock).
    Frames with the same limits, rounded inward by :data:`LIMIT_STEP`, share a problem.
    Yields ``(frames, BatchResult)``; ``targets (F, h, 3)`` the leg's handles' targets."""
    lim = np.asarray(skel.limits, float)[plan.dofs]
    lo, hi = np.minimum(lim[:, 0], orig[rows]), np.maximum(lim[:, 1], orig[rows])
    val = orig[rows] + change[rows]
    eps = 1e-9
    over = ((val < lo - eps) | (val > hi + eps)).any(axis=1)
    if not over.any():
        return
    fr = rows[over]
    lo = np.where(lo[over] < lim[:, 0], np.ceil(lo[over] / LIMIT_STEP) * LIMIT_STEP, lim[:, 0])
    hi = np.where(hi[over] > lim[:, 1], np.floor(hi[over] / LIMIT_STEP) * LIMIT_STEP, lim[:, 1])
    keys, group = np.unique(np.concatenate([lo, hi], axis=1), axis=0, return_inverse=True)
    n = len(plan.dofs)
    for g, key in enumerate(keys):
        mine = fr[group.ravel() == g]
        limits = np.array(skel.limits, float)
        limits[plan.dofs, 0], limits[plan.dofs, 1] = key[:n], key[n:]
        problem = plant_problem(replace(skel, limits=limits), start, list(plan.bones), max_iterations)
        yield mine, solve_batch(problem, targets[mine], Pose(start.root_translation[mine], start.dofs[mine]),
                                method="dls")


#: a step of a leg's change from the clip larger than this (radians) and :data:`POP_RATIO`
#: times the steps either side of it is a pop: the solve found another way to reach (a knee
#: swung over); it is eased like a frame the solve fell short on
POP = np.radians(5.0)
POP_RATIO = 4.0


def popped(change: np.ndarray) -> np.ndarray:
    """``(F,)`` the frames on either side of a pop in ``change (F, n)`` (see :data:`POP`)."""
    out = np.zeros(len(change), bool)
    if len(change) < 3:
        return out
    step = np.abs(np.diff(change, axis=0)).max(axis=1)  # (F-1,)
    side = np.maximum(np.concatenate([[0.0], step[:-1]]), np.concatenate([step[1:], [0.0]]))
    pop = (step > POP) & (step > POP_RATIO * side)
    out[:-1] |= pop
    out[1:] |= pop
    return out


def faster(orig: np.ndarray, change: np.ndarray) -> np.ndarray:
    """``(F,)`` the frames on either side of a step of a leg's dofs (``orig + change (F, n)``)
    faster than any step of the clip's own (``orig``) and than twice :data:`POP`: the solve turned a joint quicker than
    the actor ever did (a thigh twisting onto a lock whose foot the clip turns); eased like
    a frame the solve fell short on."""
    out = np.zeros(len(change), bool)
    if len(change) < 2:
        return out
    own = np.abs(np.diff(orig, axis=0)).max(initial=0.0)
    fast = (np.abs(np.diff(orig + change, axis=0)) > max(own, 2 * POP)).any(axis=1)
    out[:-1] |= fast
    out[1:] |= fast
    return out


def smoothed_near(change: np.ndarray, short: np.ndarray, smooth: int) -> np.ndarray:
    """``change (F, n)`` (a leg's dofs less the clip's) with the frames within ``smooth`` of
    a ``short (F,)`` frame (its solve fell short of the targets: a limit or the reach stopped
    it, and the best fit can swing from frame to frame) eased toward the change averaged
    over a Hann window of ``smooth`` frames either side: the foot gives a little there rather
    than the knee jumping."""
    if smooth <= 0 or not short.any():
        return change
    F = len(change)
    idx = np.clip(np.arange(F)[:, None] + np.arange(-smooth, smooth + 1)[None], 0, F - 1)
    win = np.hanning(2 * smooth + 3)[1:-1]
    win /= win.sum()
    avg = np.einsum("fwn,w->fn", change[idx], win)
    near = short[idx].any(axis=1).astype(float)  # within `smooth` of a short frame
    mix = np.einsum("fw,w->f", near[idx], win)  # eased in and out over the window
    mix = np.minimum(1.0, mix * 2.0)
    return change + mix[:, None] * (avg - change)


def lock_solve(skel: Skeleton, poses: Pose, points, targets: np.ndarray, moved: np.ndarray, *, max_hips: float,
               smooth: int, passes: int = 3, max_iterations: int = 30) -> tuple[Pose, HipsMove, SolveStats]:
    """The foot-lock solve with the hips' help: the hips first move where a leg cannot
    reach (:func:`reach_need`), then, for up to ``passes - 1`` more solves, by what the feet
    still miss (a limit stopped the leg), always capped at ``max_hips`` x the skeleton's
    height and smoothed over ``smooth`` frames."""
    cap = max_hips * skel.height
    legs = leg_reach(skel, poses, points)
    offset = smooth_offsets(reach_need(legs, targets), cap, smooth)
    plans = leg_plans(skel, poses, points, max_iterations)
    tol = 1e-4 * skel.height
    raw, only = None, None
    frames, time_ms, iters = 0, 0.0, 0.0
    for k in range(max(1, passes)):
        reachable = within_reach(legs, targets, offset)
        out, stats, raw = solve_locks(skel, poses, points, reachable, moved, offset, plans=plans,
                                      smooth=max(2, smooth // 2), previous=raw, only=only)
        frames, time_ms = frames + stats.frames, time_ms + stats.time_ms
        iters += stats.iterations * stats.frames
        if k == passes - 1 or cap <= 0:
            break
        miss = reachable - point_positions_of(skel, out, points)
        miss[~moved] = 0.0
        if np.abs(miss).max(initial=0.0) <= tol:
            break
        need = sum(miss[:, list(plan.points)].mean(axis=1) for plan in plans)
        new = smooth_offsets(offset + need, cap, smooth)
        only = np.abs(new - offset).max(axis=-1) > TOLERANCE * skel.height  # the frames the hips moved on
        if not only.any():
            break
        offset = new
    total = SolveStats(frames, time_ms, iters / max(frames, 1), stats.unmet)
    norms = np.linalg.norm(offset, axis=-1)
    hips = HipsMove(offset, int((norms > 1e-12 * skel.height).sum()), float(norms.max(initial=0.0)))
    return out, hips, total


def point_positions_of(skel: Skeleton, poses: Pose, points) -> np.ndarray:
    """``(F, P, 3)`` the ends of the foot points' bones."""
    return np.asarray(forward_kinematics(skel, poses).ends)[:, [p.bone for p in points]]

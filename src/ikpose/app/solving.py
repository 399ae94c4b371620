"""Running the registered IK solvers on the :class:`AppState` once per frame (pure: no GL).

The GUI does no IK math of its own: the app's handles are a :class:`ikpose.posing.Task`,
solved through the posing layer with the aids on (preferred angles, automatic poles, the
posture pull toward the pose at the drag's start) unless ``state.aids`` is off.

- Converge mode: every new target is solved from the pose the drag started at
  (:func:`ikpose.posing.drag_solve`), so the pose is a function of where the handles are and
  a drag that comes back gives back the pose it began with. A moved pole swings its limb
  round to it from the last frame's pose instead (the knee follows the marker).
- Incremental mode: ``iterations_per_frame`` solver steps per frame from the current pose,
  continuing the previous steps' state: the movement toward the target is what is seen.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from ikpose.app.planted import hold_planted
from ikpose.app.resolve import took_resolve_step
from ikpose.app.state import AppState, Mode, SolveStats
from ikpose.errors import IkposeError
from ikpose.posing import build_task, drag_solve, solve_task
from ikpose.solvers import IKSettings, warmup
from ikpose.solvers.methods import Method, get_method, method_solver

_SOLVER_CACHE: dict = {}

#: a re-solve that changes no dof by more than this (radians or raw units) moved nothing: it
#: leaves no undo step (floating-point noise of another method reaching the same pose)
MOVED = 1e-7


def solver_for(method: Method):
    s = _SOLVER_CACHE.get(method.key)
    if s is None:
        s = _SOLVER_CACHE[method.key] = method_solver(method.key)  # (jacobian-numeric: its own Jacobian)
    return s


def _stats(res, prev_total: int = 0) -> SolveStats:
    st = getattr(res, "state", None)
    total = int(getattr(st, "total_iterations", prev_total + res.iterations))
    reason = getattr(res.reason, "value", str(res.reason))
    return SolveStats(res.solver, int(res.iterations), total, float(res.error), reason, float(res.time_ms),
                      bool(res.converged), tuple(float(h) for h in res.history))


def _run_one(state: AppState, method: Method, pose, prev_state, *, aids: bool | None = None, start=None):
    """One frame of solving the app's task with ``method`` from ``pose``: ``(SolveResult,
    Built or None)`` (None: an incremental step that continued ``prev_state``'s problem).

    ``start``: the pose the drag began at (default ``state.solve_start``, else ``pose``);
    the posture pulls toward it and converge mode solves from it."""
    aids = state.aids if aids is None else aids
    skel, task = state.skeleton, state.task()
    start = start if start is not None else (state.solve_start if _fits(state, state.solve_start) else pose)
    base = state.settings if state.settings is not None else IKSettings()
    if state.mode is Mode.INCREMENTAL:
        n = max(1, int(state.iterations_per_frame))
        problem = getattr(prev_state, "problem", None)
        if problem is not None:
            return solver_for(method).step(problem, pose, iterations=n, state=prev_state), None
        # every iteration is shown: a restart from a perturbed pose would fling the limb mid-drag, so
        # incremental steps never restart (converge mode restarts unseen, keeping the best pose), nor start
        # a whole-body solve from the kNN start (the pose would pop)
        built = build_task(skel, pose, task, method.key, aids=aids, reference=start, base=replace(base, restarts=0),
                           nearest=False)
        return solver_for(method).step(built.problem, built.start, iterations=n), built
    if state.pole_moved:  # the limb swings round to the pole from where it is
        ref = start
        if state.drag is not None and state.drag.kind == "pole":  # the foot keeps its turn, softly
            ref = _foot_kept(state, start, pose)
            task = replace(task, stiffness={**task.stiffness, state.drag.bone: KEEP_STIFFNESS})
        return solve_task(skel, pose, task, method.key, aids=aids, reference=ref, base=base, swivel=True,
                          nearest=False)
    result = drag_solve(skel, start, pose, task, method.key, aids=aids, base=base)
    # hips placed over pinned feet: the hips give way (back, then short), never the pins
    result, note = hold_planted(skel, task, lambda t, s: drag_solve(skel, s, pose, t, method.key, aids=aids,
                                                                    base=base), start, result)
    if note:
        state.status = note
    return result


#: the foot's stiffness (posture pull) toward its kept turn during a pole drag
KEEP_STIFFNESS = 50.0


def _foot_kept(state: AppState, start, pose):
    """The posture's reference for a pole drag's solve: ``start`` with the handle bone's dofs
    at the values that turn it back to its world orientation in ``start``, given where its
    parent (the shin) is in ``pose``: a soft pull (the posture), so the knee follows the pole
    first and the foot keeps its turn as far as the ankle's dofs and limits let it."""
    from ikpose.core.fk import forward_kinematics
    from ikpose.core.mirror_fit import fit_angles

    skel = state.skeleton
    b = skel.index(state.drag.bone)
    dofs = [int(d) for d in skel.layout.rot_slot_dof[b] if d >= 0]
    parent = int(skel.parents[b])
    if not dofs or parent < 0:
        return start
    want = forward_kinematics(skel, start).R_world[b]
    local = forward_kinematics(skel, pose).R_world[parent].T @ want
    c = skel.C[b]
    lim = skel.limits[dofs]
    t, _ = fit_angles(c.T @ local @ c, [int(skel.layout.kind[d]) for d in dofs], pose.dofs[dofs], lim[:, 0], lim[:, 1])
    ref = start.copy()
    ref.dofs[dofs] = np.clip(t, lim[:, 0], lim[:, 1])
    return ref


def _fits(state: AppState, pose) -> bool:
    return pose is not None and len(pose.dofs) == state.skeleton.n_dofs


def _took(state: AppState, built) -> None:
    """Keep what the GUI shows of a solve's set-up: the poles in use and the method's notes."""
    if built is not None:
        state.poles = {b: np.asarray(p, float) for b, p in built.poles.items()}
        state.notes = tuple(built.notes)


def advance(state: AppState, now: float = 0.0) -> bool:
    """Run the solver(s) for this frame if a handle changed. Returns True if a pose changed."""
    if not warmup.ready():
        return False  # the kernels are still compiling (first run): solve once they are ready
    if state.compare.enabled:
        return _advance_compare(state, now)
    if not state.solve_pending or not state.handles:
        state.solve_pending = False
        state.resolve_before = None  # the change moved nothing: no undo step
        return False
    try:
        method = get_method(state.method)
        res, built = _run_one(state, method, state.pose, state.solver_state)
    except IkposeError as exc:
        state.solve_pending = False
        state.error(f"solver: {exc}", now)
        return False
    before = state.resolve_before
    if before is not None and not np.allclose(res.pose.dofs, before.pose.dofs, rtol=0.0, atol=MOVED):
        state.history.push(before)  # the re-solve after a solver / settings change moved the pose
        took_resolve_step(state)
    _took(state, built)
    state.pose = _shown(state, res, fresh=built is not None)
    state.solver_state = res.state
    state.pole_moved = False
    state.stats = _stats(res, state.stats.total_iterations)
    if state.pose is not res.pose:  # the best pose shown through a jump: its error is the one shown
        state.stats = replace(state.stats, error=state.incremental_best[0])
    if res.done:
        state.solve_pending = False  # a new target (cursor position) sets it again
    state.touch()
    return True


#: an incremental step whose error jumps above this times the best so far (a nudge off a
#: singular pose, a restart) is not shown: the best pose stays, and the next step goes on from it
JUMP = 1.25


def _shown(state: AppState, res, *, fresh: bool):
    """The pose to show after a solve: in incremental mode never one that jumped away from the
    best pose of this solve (every iteration is watched: a jump would fling the limb)."""
    if state.mode is not Mode.INCREMENTAL:
        return res.pose
    best = None if fresh else state.incremental_best
    if best is not None and res.error > JUMP * best[0] + 1e-12:
        return best[1].copy()
    state.incremental_best = (float(res.error), res.pose.copy())
    return res.pose


def _advance_compare(state: AppState, now: float) -> bool:
    c = state.compare
    if not c.runs or not state.handles:
        state.solve_pending = False
        return False
    if not state.solve_pending and all(r.done for r in c.runs):
        return False
    changed = False
    # converge: every run solves the task from the race's common start each frame;
    # incremental: every run steps from its own pose toward the target
    for r in c.runs:
        if r.done and not state.solve_pending:
            continue
        try:
            m = get_method(r.method)
            res, built = _run_one(state, m, r.pose, r.state, aids=r.aids, start=c.start_pose)
        except IkposeError as exc:
            state.error(f"compare ({r.method}): {exc}", now)
            r.done = True
            continue
        if r is c.runs[0]:
            _took(state, built)
        r.pose, r.state = res.pose, res.state
        r.stats = _stats(res, r.stats.total_iterations)
        r.done = bool(res.done)
        changed = True
    state.pose = c.runs[0].pose.copy()
    state.stats = c.runs[0].stats
    state.pole_moved = False
    state.solve_pending = not all(r.done for r in c.runs)
    if changed:
        state.touch()
    return changed


def show_frames(state: AppState, shown) -> None:
    """Put the poses of a "solve and record" frame (one per method, see
    :class:`ikpose.app.recording.SolveFrame`) into the view(s) instead of solving."""
    c = state.compare
    runs = c.runs if c.enabled and len(c.runs) == len(shown) else None
    for i, f in enumerate(shown):
        stats = SolveStats(f.key, int(f.iterations), int(f.iterations), float(f.error), f.reason, math.nan,
                           f.reason == "converged", tuple(f.history))
        if runs is not None:
            runs[i].pose, runs[i].stats, runs[i].state, runs[i].done = f.pose.copy(), stats, None, f.done
        if i == 0:
            state.pose, state.stats = f.pose.copy(), stats
    state.solve_pending = False
    state.solver_state = None
    state.touch()

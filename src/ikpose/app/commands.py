"""Commands: every change the user can make to the :class:`AppState` (pure: no GL).

Input handling (:mod:`ikpose.app.input`) and the panels call these; tests call them
directly. Each command that changes the pose or the goals records one undo step.
Coordinates are window pixels (origin top-left, as glfw reports the cursor).
"""

from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from ikpose.amc import load_amc, save_amc
from ikpose.app.camera import depth_drag, drag_plane_point
from ikpose.app.picking import pick_point, ray_capsule_entry
from ikpose.app.state import AppGoal, AppState, Drag, Mode
from ikpose.errors import IkposeError
from ikpose.fk import forward_kinematics
from ikpose.render.viewgeom import pick_radii, skeleton_size, split_viewports
from ikpose.skeleton import Pose, load_skeleton
from ikpose.solvers import PIN_WEIGHT, IKSettings

# ---------------------------------------------------------------------------------------------
# creation


#: the app's solver defaults: no random restarts (a restart jumps the pose somewhere else,
#: which during a drag reads as popping; the next mouse move retries from where it is)
GUI_SETTINGS = IKSettings(max_iterations=60, restarts=0)


def new_state(skeleton, pose=None, *, skeleton_path: str = "", motion=None, motion_path=None, frame=None,
              window=(1280, 720), method: str = "dls") -> AppState:
    pose = skeleton.rest_pose() if pose is None else pose.copy()
    st = AppState(skeleton=skeleton, skeleton_path=str(skeleton_path or skeleton.path), pose=pose,
                  start_pose=pose.copy(), motion=motion, motion_path=str(motion_path) if motion_path else None,
                  frame=frame, method=method, settings=GUI_SETTINGS, window=tuple(window))
    st.viewport = (0, 0, *st.window)
    frame_all(st)
    return st


# ---------------------------------------------------------------------------------------------
# viewports and picking


def view_rects(state: AppState) -> list[tuple[int, int, int, int]]:
    """Window rectangles (x, y-from-top, w, h) of the 3D views: one, or one per compare run
    side by side (ghost overlay: one)."""
    x, y, w, h = state.viewport
    c = state.compare
    n = len(c.runs) if (c.enabled and not c.overlay and c.runs) else 1
    if n <= 3 or w < 2 * 200:  # up to 3 side by side; 4 in a 2 x 2 grid ...
        return [(x + vx, y, vw, vh) for vx, _, vw, vh in split_viewports(w, h, n, gap=2)]
    cols = int(math.ceil(math.sqrt(n)))  # 3-4 runs: a 2 x 2 grid, 5-6: 3 x 2 ...
    rows = int(math.ceil(n / cols))
    out = []
    for k in range(n):
        r, col = divmod(k, cols)
        cx = split_viewports(w, 1, cols, gap=2)[col]
        cy = split_viewports(h, 1, rows, gap=2)[r]
        out.append((x + cx[0], y + cy[0], cx[2], cy[2]))
    return out


def rect_at(state: AppState, px: float, py: float) -> int | None:
    for i, (x, y, w, h) in enumerate(view_rects(state)):
        if x <= px < x + w and y <= py < y + h:
            return i
    return None


def fk_for_view(state: AppState, i: int):
    c = state.compare
    if c.enabled and not c.overlay and c.runs and i < len(c.runs):
        return forward_kinematics(state.skeleton, c.runs[i].pose)
    return state.fk()


def pick(state: AppState, px: float, py: float) -> str | None:
    """Bone (name) whose capsule the ray through window pixel (px, py) enters first."""
    i = rect_at(state, px, py)
    if i is None:
        return None
    x, y, w, h = view_rects(state)[i]
    fk = fk_for_view(state, i)
    o, d = state.camera.ray_from_pixel(px - x, py - y, w, h)
    b = pick_bone(o, d, fk.starts, fk.ends, pick_radii(state.skeleton))
    return None if b is None else state.skeleton.names[b]


def pick_bone(origin, direction, starts, ends, radii) -> int | None:
    """Bone hit by the ray: its capsule is entered first; but a hit on a joint sphere at a
    bone's *end* (the tip a user grabs) picks the bone ending there, not the child that
    starts at the same point."""
    t = ray_capsule_entry(origin, direction, starts, ends, radii)
    if t.size == 0 or not np.isfinite(t).any():
        return None
    best = int(np.argmin(t))
    r = np.broadcast_to(np.asarray(radii, dtype=float), (len(t),))
    tip = pick_point(origin, direction, ends, 0.9 * r)
    if tip is not None:
        # the joint's nearest approach must be about as near as the first surface hit
        o = np.asarray(origin, float)
        dd = np.asarray(direction, float) / np.linalg.norm(direction)
        t_tip = float((ends[tip] - o) @ dd)
        if t_tip <= t[best] + 2.0 * r[tip] and np.isfinite(t[tip]):
            return int(tip)
    return best


def bone_pixels(state: AppState, view: int = 0):
    """Window pixels (n_bones, 2) and depths (n_bones,) of every bone's end in view ``view``."""
    x, y, w, h = view_rects(state)[view]
    fk = fk_for_view(state, view)
    px, depth = state.camera.project(fk.ends, w, h)
    return px + np.array([x, y]), depth


def hover(state: AppState, px: float | None, py: float | None) -> None:
    b = None if px is None else pick(state, px, py)
    if b != state.hover:
        state.hover = b


# ---------------------------------------------------------------------------------------------
# selection, goals, pins


RESOLVE_LABEL = "solver change"


def _push_resolve(state: AppState) -> None:
    """Before a change of solver, mode or settings that re-solves the goals: remember the
    state; :func:`ikpose.app.solving.advance` makes it one undo step if the re-solve moves
    the pose (a run of changes, a slider drag or Tab Tab Tab, shares it; a change that
    moves nothing leaves no empty undo step)."""
    if state.goals and state.drag is None and state.resolve_before is None:
        state.resolve_before = state.snapshot(RESOLVE_LABEL)


def _resolve(state: AppState) -> None:
    """After a solver / mode / settings change: solve the goals again from the current pose."""
    state.solver_state = None
    state.solve_pending = bool(state.goals)
    state.touch()


def _push(state: AppState, label: str) -> None:
    state.resolve_before = None  # a new undo step of its own supersedes a pending re-solve one
    state.history.push(state.snapshot(label))


def select(state: AppState, bone: str | None) -> None:
    """Make ``bone`` the end effector (None: deselect). The previous effector's unpinned
    goal is dropped (the pose stays as it is)."""
    if bone is not None:
        state.skeleton.index(bone)  # SkeletonError for an unknown name
    if bone == state.effector:
        return
    state.goals = [g for g in state.goals if g.pinned]
    state.effector = bone
    state.solve_pending = False
    state.touch()


def end_position(state: AppState, bone: str) -> np.ndarray:
    return state.fk().ends[state.skeleton.index(bone)].copy()


def set_target(state: AppState, bone: str, target, *, record: bool = False) -> None:
    """Put ``bone``'s goal (adding an unpinned one if it has none) at ``target`` (3,)."""
    t = np.asarray(target, dtype=float).reshape(3)
    if not np.all(np.isfinite(t)):
        raise IkposeError(f"target {t.tolist()} is not finite")
    if record:
        _push(state, f"move {bone}")
    g = state.goal_for(bone)
    if g is None:
        state.goals.append(AppGoal(bone, (0.0, 0.0, 0.0)).moved(t))
    else:
        state.goals[state.goals.index(g)] = g.moved(t)
    state.solve_pending = True
    state.solver_state = None
    state.touch()


def begin_drag(state: AppState, bone: str, px: float, py: float) -> None:
    """Select ``bone`` and start dragging its target from window pixel (px, py): the target
    starts at the bone's end (or its existing goal) and moves in the camera-facing plane
    through it, keeping the grab offset so it does not jump to the cursor."""
    _push(state, f"drag {bone}")
    if state.effector != bone:
        select(state, bone)
    g = state.goal_for(bone)
    if g is None:
        anchor = end_position(state, bone)
        state.goals.append(AppGoal(bone, (0.0, 0.0, 0.0)).moved(anchor))
    else:
        anchor = np.asarray(g.target, dtype=float)
    i = rect_at(state, px, py)
    rect = view_rects(state)[0 if i is None else i]
    x, y, w, h = rect
    under = drag_plane_point(state.camera, anchor, px - x, py - y, w, h)
    state.drag = Drag(bone, rect, anchor - under, (float(px), float(py)))
    if state.compare.enabled:
        from ikpose.app.solving import compare_restart

        compare_restart(state, state.pose)
    state.touch()


def move_drag(state: AppState, px: float, py: float, *, depth: bool = False) -> None:
    """Cursor moved to (px, py) during a drag. ``depth``: vertical motion moves the target
    along the line of sight instead (up = away)."""
    d = state.drag
    if d is None:
        return
    g = state.goal_for(d.bone)
    if g is None:
        return
    x, y, w, h = d.viewport
    t = np.asarray(g.target, dtype=float)
    if depth:
        dy = float(py) - d.last[1]
        new = depth_drag(state.camera, t, -dy * 2.0, h)
        # keep the cursor offset consistent with the new depth
        under = drag_plane_point(state.camera, new, px - x, py - y, w, h)
        d.offset = new - under
    else:
        new = drag_plane_point(state.camera, t, px - x, py - y, w, h) + d.offset
    d.last = (float(px), float(py))
    if np.allclose(new, t):
        return
    d.moved = True
    set_target(state, d.bone, new)


def drag_depth(state: AppState, d_pixels: float) -> None:
    """Move the dragged (or the effector's) target along the line of sight by ``d_pixels``
    pixel sizes (positive: away from the eye); the wheel while dragging."""
    bone = state.drag.bone if state.drag is not None else state.effector
    g = state.goal_for(bone) if bone else None
    if g is None:
        return
    h = state.viewport[3]
    new = depth_drag(state.camera, np.asarray(g.target, float), d_pixels, h)
    if state.drag is not None:
        x, y, w, hh = state.drag.viewport
        px, py = state.drag.last
        state.drag.offset = new - drag_plane_point(state.camera, new, px - x, py - y, w, hh)
        state.drag.moved = True
    set_target(state, bone, new)


def end_drag(state: AppState) -> None:
    d = state.drag
    if d is None:
        return
    state.drag = None
    if state.compare.enabled and d.moved:
        from ikpose.app.solving import compare_restart

        compare_restart(state)  # the race: every solver from the pose the drag started at
    if not d.moved:
        # a click without motion: keep the selection, drop the no-op undo entry
        state.history.drop_last()
        g = state.goal_for(d.bone)
        if g is not None and not g.pinned:
            state.goals.remove(g)
        state.solve_pending = False
    state.touch()


def click(state: AppState, px: float, py: float) -> str | None:
    """A left click in the viewport: begin a drag on the bone under the cursor (selecting
    it), or deselect on empty space. Returns the bone."""
    b = pick(state, px, py)
    if b is None:
        select(state, None)
    else:
        begin_drag(state, b, px, py)
    return b


def toggle_pin(state: AppState, bone: str | None = None) -> bool | None:
    """Pin ``bone`` (default: hovered, else selected) where it is now, or unpin it.
    Returns the new pinned state (None if there was no bone)."""
    bone = bone or state.hover or state.effector
    if bone is None:
        return None
    state.skeleton.index(bone)
    _push(state, f"pin {bone}")
    g = state.goal_for(bone)
    if g is not None and g.pinned:
        state.goals.remove(g)
        pinned = False
    else:
        if g is not None:
            state.goals.remove(g)
        state.goals.append(AppGoal(bone, (0.0, 0.0, 0.0), pinned=True, weight=PIN_WEIGHT).moved(end_position(state, bone)))
        pinned = True
    state.solve_pending = False
    state.solver_state = None
    state.touch()
    return pinned


def remove_goal(state: AppState, bone: str) -> None:
    g = state.goal_for(bone)
    if g is None:
        return
    _push(state, f"remove goal {bone}")
    state.goals.remove(g)
    state.solve_pending = False
    state.touch()


def clear_goals(state: AppState) -> None:
    if not state.goals:
        return
    _push(state, "clear goals")
    state.goals = []
    state.solve_pending = False
    state.touch()


def set_goal_weight(state: AppState, bone: str, weight: float) -> None:
    g = state.goal_for(bone)
    if g is None or not (math.isfinite(weight) and weight > 0):
        return
    state.goals[state.goals.index(g)] = replace(g, weight=float(weight))
    state.solve_pending = True
    state.touch()


# ---------------------------------------------------------------------------------------------
# solver choice and settings


def set_method(state: AppState, key: str) -> None:
    """Switch the solver live (mid-drag too)."""
    from ikpose.app.solving import method_by_key

    method_by_key(key)
    if key == state.method:
        return
    _push_resolve(state)
    state.method = key
    if state.compare.enabled and state.compare.runs:
        state.compare.runs[0].method = key
        state.compare.runs[0].state = None
    _resolve(state)


def cycle_method(state: AppState, step: int = 1) -> str:
    from ikpose.app.solving import methods

    keys = [m.key for m in methods()]
    i = keys.index(state.method) if state.method in keys else -1
    set_method(state, keys[(i + step) % len(keys)])
    return state.method


def set_settings(state: AppState, **changes) -> None:
    """Change solver settings (IKSettings fields); invalid values raise IkposeError."""
    new = replace(state.settings, **changes).validated()
    if new == state.settings:
        return
    _push_resolve(state)
    state.settings = new
    _resolve(state)


def set_chain_length(state: AppState, length: int | None) -> None:
    """Bones with dofs moved per goal, from the effector up (None: to the root)."""
    if length is not None:
        length = max(1, int(length))
    set_settings(state, chain_length=length)


def set_mode(state: AppState, mode: Mode | str) -> None:
    mode = Mode(mode)
    if mode is state.mode:
        return
    _push_resolve(state)
    state.mode = mode
    _resolve(state)


# ---------------------------------------------------------------------------------------------
# FK editing


def begin_edit(state: AppState, label: str) -> None:
    """Record one undo step before a continuous edit (a slider drag)."""
    _push(state, label)


def set_dof(state: AppState, dof: int, value: float) -> None:
    """Set dof ``dof`` directly (radians / raw units), clamped into its limits; the
    effector's unpinned goal follows its bone so the solver does not pull it back."""
    lo, hi = state.skeleton.limits[dof]
    v = float(np.clip(value, lo, hi))
    if state.pose.dofs[dof] == v:
        return
    dofs = state.pose.dofs.copy()
    dofs[dof] = v
    state.pose = Pose(state.pose.root_translation.copy(), dofs)
    state.solve_pending = False
    g = state.effector_goal
    if g is not None and not g.pinned:
        state.goals[state.goals.index(g)] = g.moved(end_position(state, g.bone))
    if state.compare.enabled:
        from ikpose.app.solving import compare_restart

        compare_restart(state, state.pose)
        state.solve_pending = False
    state.touch()


def set_root_translation(state: AppState, value) -> None:
    v = np.asarray(value, dtype=float).reshape(3)
    state.pose = Pose(v.copy(), state.pose.dofs.copy())
    state.touch()


# ---------------------------------------------------------------------------------------------
# resets, undo


def _sync_compare(state: AppState) -> None:
    if state.compare.enabled:
        from ikpose.app.solving import compare_restart

        compare_restart(state, state.pose)
        state.solve_pending = False


def _reset(state: AppState, pose, label: str) -> None:
    _push(state, label)
    state.pose = pose
    state.goals = []
    state.solve_pending = False
    state.solver_state = None
    _sync_compare(state)
    state.touch()


def reset_rest(state: AppState) -> None:
    _reset(state, state.skeleton.rest_pose(), "reset to rest")


def reset_frame(state: AppState) -> None:
    """Back to the loaded AMC frame (the rest pose if none was loaded)."""
    _reset(state, state.start_pose.copy(), "reset to frame")


def undo(state: AppState) -> bool:
    if state.drag is not None:
        end_drag(state)
    snap = state.history.undo(state.snapshot())
    if snap is None:
        state.status = "nothing to undo"
        return False
    state.restore(snap)
    _sync_compare(state)
    state.status = f"undid {snap.label}" if snap.label else "undo"
    return True


def redo(state: AppState) -> bool:
    snap = state.history.redo(state.snapshot())
    if snap is None:
        state.status = "nothing to redo"
        return False
    state.restore(snap)
    _sync_compare(state)
    state.status = "redo"
    return True


# ---------------------------------------------------------------------------------------------
# camera


def frame_all(state: AppState) -> None:
    fk = state.fk()
    x, y, w, h = view_rects(state)[0]
    cam = state.camera
    cam.frame(np.r_[fk.starts, fk.ends], max(w, 1) / max(h, 1))  # as render.scene.fit_camera
    cam.scene_radius = max(float(cam.scene_radius), 0.5 * skeleton_size(state.skeleton))
    state.touch()


def set_view(state: AppState, name: str) -> None:
    state.camera.set_view(name)
    state.touch()


# ---------------------------------------------------------------------------------------------
# files


def load_skeleton_file(state: AppState, path, now: float = 0.0) -> bool:
    """Open an ASF. On a malformed file the error (file:line: reason) goes to the banner
    and nothing else changes."""
    path = os.path.expanduser(str(path).strip())
    try:
        skel = load_skeleton(path)
        if skel.n_bones == 0:
            raise IkposeError(f"{path}: the skeleton has no bones")
    except (IkposeError, OSError) as exc:
        state.error(str(exc), now, kept=True)
        return False
    _push(state, f"load {Path(path).name}")
    if state.compare.enabled:
        from ikpose.app.solving import compare_stop

        compare_stop(state)
    state.skeleton, state.skeleton_path = skel, path
    state.motion = state.motion_path = state.frame = None
    state.pose = skel.rest_pose()
    state.start_pose = state.pose.copy()
    state.goals, state.effector, state.hover, state.drag = [], None, None, None
    state.solve_pending = False
    state.solver_state = None
    frame_all(state)
    state.info(f"loaded {path} ({skel.n_bones} bones, {skel.n_dofs} dofs)", now)
    state.touch()
    return True


def load_amc_file(state: AppState, path, frame: int | None = None, now: float = 0.0) -> bool:
    """Open an AMC for the current skeleton and take frame ``frame`` (default its first) as
    the pose and the "reset to frame" pose. Errors go to the banner; nothing changes."""
    path = os.path.expanduser(str(path).strip())
    try:
        motion = load_amc(path, state.skeleton)
        if frame is None:
            frame = int(motion.frame_numbers[0])
        pose = motion.pose_at(frame)
    except (IkposeError, OSError, IndexError) as exc:
        state.error(str(exc), now, kept=True)
        return False
    _push(state, f"load {Path(path).name}")
    state.motion, state.motion_path, state.frame = motion, path, int(frame)
    state.pose = pose.copy()
    state.start_pose = pose.copy()
    state.goals = [g for g in state.goals if False]
    state.solve_pending = False
    state.solver_state = None
    _sync_compare(state)
    state.info(f"loaded {path} frame {frame}", now)
    state.touch()
    return True


def save_pose(state: AppState, path, now: float = 0.0) -> bool:
    path = os.path.expanduser(str(path).strip())
    try:
        save_amc(path, state.skeleton, state.pose, comment="posed with ikpose")
    except (IkposeError, OSError) as exc:
        state.error(f"cannot save {path}: {exc}", now)
        return False
    state.info(f"saved pose to {path}", now)
    return True

"""Commands: every change the user can make to the :class:`AppState` (pure: no GL).

Input handling (:mod:`ikpose.app.input`) and the panels change the state only through
these; tests call them directly. Each command that changes the pose or the handles records
one undo step. Coordinates are window pixels (origin top-left, as glfw reports the cursor).

The commands of compare mode (:mod:`ikpose.app.compare`), files (:mod:`ikpose.app.files`),
the camera (:mod:`ikpose.app.view`) and the posing aids (:mod:`ikpose.app.posing_commands`)
live in those modules and are re-exported here, so a caller needs this one module. (About
500 lines: one short function per user action, and the list of what it re-exports.)

Errors: a command raises an :class:`~ikpose.errors.IkposeError` (a subclass naming the file,
the field or the bone, and the reason) and leaves the state as it was; it returns what it
made (a path written) or nothing. :func:`attempt` runs a command for the keys and the panels
and shows such an error in the window's banner instead.
"""

from __future__ import annotations

import math
import time
from dataclasses import replace

import numpy as np

from ikpose.app.clicks import bone_after_click, press_bone
from ikpose.app.compare import (
    add_run,
    compare_restart,
    compare_start,
    compare_stop,
    remove_run,
    run_colour,
    run_label,
    set_overlay,
    set_run_aids,
    set_run_method,
    sync_compare,
    toggle_compare,
)
from ikpose.app.files import (
    export_bvh,
    load_amc_file,
    load_motion_field,
    load_skeleton_file,
    save_pose,
    show_motion_frame,
)
from ikpose.app.posing_commands import (
    apply_task,
    assume_preferred_angle,
    begin_turn,
    has_bend,
    hold_orientation,
    load_handles,
    mirror,
    mirror_drag,
    pole_guides,
    rotate_bone,
    save_handles,
    set_aids,
    set_pole,
    set_posture,
    set_preferred_angle,
    set_prior,
    set_root_motion,
    set_stiffness,
    set_symmetric,
    set_twist,
    stiffness_of,
    turn_handle,
)
from ikpose.app.resolve import RESOLVE_LABEL, hold_widget, push_resolve, resolve, set_settings
from ikpose.app.state import AppState, Drag, Mode
from ikpose.app.timeline import restore as restore_timeline
from ikpose.app.view import bone_pixels, frame_all, pick, pole_under, rect_at, set_view, view_rects
from ikpose.core.skeleton import Pose
from ikpose.errors import IkposeError
from ikpose.posing import Handle, pin_handle
from ikpose.render.camera import depth_drag, drag_plane_point
from ikpose.solvers import IKSettings
from ikpose.solvers.methods import get_method, methods

__all__ = [  # the re-exported commands and queries, besides the ones defined here
    "apply_task",
    "assume_preferred_angle",
    "begin_turn",
    "has_bend",
    "hold_orientation",
    "load_handles",
    "mirror",
    "mirror_drag",
    "pole_guides",
    "rotate_bone",
    "save_handles",
    "set_aids",
    "set_pole",
    "set_posture",
    "set_preferred_angle",
    "set_prior",
    "set_root_motion",
    "set_stiffness",
    "set_symmetric",
    "set_twist",
    "stiffness_of",
    "turn_handle",
    "pole_under",
    "RESOLVE_LABEL",
    "hold_widget",
    "set_settings",
    "add_run",
    "bone_pixels",
    "compare_restart",
    "compare_start",
    "compare_stop",
    "export_bvh",
    "frame_all",
    "load_amc_file",
    "load_motion_field",
    "load_skeleton_file",
    "pick",
    "rect_at",
    "remove_run",
    "run_colour",
    "run_label",
    "save_pose",
    "set_overlay",
    "set_run_aids",
    "set_run_method",
    "set_view",
    "show_motion_frame",
    "sync_compare",
    "toggle_compare",
    "view_rects",
]

# ---------------------------------------------------------------------------------------------
# running a command for the user


def attempt(state: AppState, fn, *args, kept: bool = False, **kw):
    """``fn(state, *args, **kw)``, with an :class:`IkposeError` it raises shown in the banner
    (``kept``: until dismissed, as a load's error is) instead of raised: how the keys and the
    panels run commands (a user's bad input never reaches the main loop). The message is dated
    ``kw["now"]`` when the command takes one, else the clock. Returns ``fn``'s result, or None
    after an error."""
    try:
        return fn(state, *args, **kw)
    except IkposeError as exc:
        state.error(str(exc), kw.get("now", time.time()), kept=kept)
        return None


# ---------------------------------------------------------------------------------------------
# creation


#: the app's solver defaults: limb handles (hand -> clavicle, foot -> hip) and, as on the
#: command line, two restarts from seeded perturbations when a solve stalls short of a
#: reachable target (every frame of a drag solves from the drag's start, so a restart gives
#: the same pose for the same target: it does not flicker)
GUI_SETTINGS = IKSettings(max_iterations=60, chain_length="limb")


def new_state(skeleton, pose=None, *, skeleton_path: str = "", motion=None, motion_path=None, frame=None,
              window=(1280, 720), method: str = "dls") -> AppState:
    pose = skeleton.rest_pose() if pose is None else pose.copy()
    st = AppState(skeleton=skeleton, skeleton_path=str(skeleton_path or skeleton.path), pose=pose,
                  start_pose=pose.copy(), motion=motion, motion_path=str(motion_path) if motion_path else None,
                  frame=frame, method=method, settings=GUI_SETTINGS, window=tuple(window))
    st.viewport = (0, 0, *st.window)
    frame_all(st)
    return st


def hover(state: AppState, px: float | None, py: float | None) -> None:
    """The bone under window pixel (px, py) (None: the cursor left the view) is hovered."""
    hover_bone(state, None if px is None else pick(state, px, py))


def hover_bone(state: AppState, bone: str | None) -> None:
    """``bone`` is hovered (highlighted; P pins it)."""
    if bone != state.hover:
        state.hover = bone


# ---------------------------------------------------------------------------------------------
# selection, handles, pins


def _push(state: AppState, label: str) -> None:
    state.push_undo(label)


def select(state: AppState, bone: str | None) -> None:
    """Make ``bone`` the end effector (None: deselect). The previous effector's handle stays,
    as a rig's control does: pinned where its bone is now, with its pole, twist and
    orientation hold (:func:`delete_handle` takes it away)."""
    if bone is not None:
        state.skeleton.index(bone)  # SkeletonError for an unknown name
    if bone == state.effector:
        return
    kept = [g for g in state.handles if not g.pinned and g.target is not None]
    for g in kept:
        _keep_pinned(state, g)
    if kept:
        state.status = f"the handle on {kept[0].bone} stays (pinned); Delete or X deletes it"
    state.effector = bone
    state.solve_pending = False
    state.touch()


def _keep_pinned(state: AppState, g: Handle) -> None:
    """``g`` becomes a pin where its bone is now (a foot: flat), keeping its pole, twist,
    chain and orientation hold."""
    pin = pin_handle(state.skeleton, state.pose, g.bone)
    pin = replace(pin, pole=g.pole, twist=g.twist, chain=g.chain)
    if g.orientation is not None:
        pin = pin.turned(np.asarray(g.orientation, float).reshape(3, 3))
    state.handles[state.handles.index(g)] = pin


def delete_handle(state: AppState, bone: str | None = None) -> bool:
    """Delete ``bone``'s handle (default: the hovered bone's, else the selected one's): one
    undo step; the pose stays. Returns whether there was one (Delete / X, the Handles panel's
    "Delete handle")."""
    bone = bone if bone is not None else (state.hover if state.handle_for(state.hover) else state.effector)
    if bone is None or state.handle_for(bone) is None:
        state.status = "no handle to delete here"
        return False
    remove_handle(state, bone)
    state.status = f"deleted the handle on {bone}"
    return True


def end_position(state: AppState, bone: str) -> np.ndarray:
    return state.fk().ends[state.skeleton.index(bone)].copy()


def set_target(state: AppState, bone: str, target, *, record: bool = False) -> None:
    """Put ``bone``'s handle (adding an unpinned one if it has none) at ``target`` (3,)."""
    t = np.asarray(target, dtype=float).reshape(3)
    if not np.all(np.isfinite(t)):
        raise IkposeError(f"target {t.tolist()} is not finite")
    if record:
        _push(state, f"move {bone}")
    g = state.handle_for(bone)
    if state.drag is None:
        state.solve_start = state.pose.copy()  # a target typed or set by a command solves from here
    state.put(Handle(bone, tuple(t)) if g is None else g.moved(t))
    if state.symmetric:
        mirror_drag(state, bone)
    state.solve_pending = True
    state.solver_state = None
    state.touch()


def begin_drag(state: AppState, bone: str, px: float, py: float) -> None:
    """Select ``bone`` and start dragging its target from window pixel (px, py): the target
    starts at the bone's end (or its existing handle) and moves in the camera-facing plane
    through it, keeping the grab offset so it does not jump to the cursor."""
    _push(state, f"drag {bone}")
    if state.effector != bone:
        select(state, bone)
    state.solve_start = state.pose.copy()
    g = state.handle_for(bone)
    if g is None or g.target is None:
        anchor = end_position(state, bone)
        state.put(Handle(bone, tuple(anchor)) if g is None else g.moved(anchor))
    else:
        anchor = np.asarray(g.target, dtype=float)
    i = rect_at(state, px, py)
    rect = view_rects(state)[0 if i is None else i]
    x, y, w, h = rect
    under = drag_plane_point(state.camera, anchor, px - x, py - y, w, h)
    state.drag = Drag(bone, rect, anchor - under, (float(px), float(py)))
    if state.compare.enabled:
        compare_restart(state, state.pose)
    state.touch()


def begin_pole_drag(state: AppState, bone: str, px: float, py: float) -> None:
    """Start dragging the pole marker of ``bone``'s handle from window pixel (px, py), in
    the camera-facing plane through it; the limb swivels to follow (the knee flips sides
    when the pole crosses over)."""
    anchor = np.asarray(state.poles[bone], dtype=float)
    _push(state, f"pole {bone}")
    state.solve_start = state.pose.copy()
    i = rect_at(state, px, py)
    rect = view_rects(state)[0 if i is None else i]
    x, y, w, h = rect
    under = drag_plane_point(state.camera, anchor, px - x, py - y, w, h)
    state.drag = Drag(bone, rect, anchor - under, (float(px), float(py)), kind="pole")
    state.click_memory = None  # releasing it is not a click on a bone (no cycling)
    state.touch()


def _move_pole(state: AppState, d: Drag, px: float, py: float) -> None:
    x, y, w, h = d.viewport
    new = drag_plane_point(state.camera, state.poles[d.bone], px - x, py - y, w, h) + d.offset
    d.last = (float(px), float(py))
    if np.allclose(new, state.poles[d.bone]):
        return
    d.moved = True
    set_pole(state, d.bone, new, record=False)


def move_drag(state: AppState, px: float, py: float, *, depth: bool = False) -> None:
    """Cursor moved to (px, py) during a drag. ``depth``: vertical motion moves the target
    along the line of sight instead (up = away)."""
    d = state.drag
    if d is None:
        return
    if d.kind == "pole":
        _move_pole(state, d, px, py)
        return
    g = state.handle_for(d.bone)
    if g is None or g.target is None:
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
    if state.drag is not None and state.drag.kind == "pole":
        return
    bone = state.drag.bone if state.drag is not None else state.effector
    g = state.handle_for(bone) if bone else None
    if g is None or g.target is None:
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
        compare_restart(state)  # the race: every solver from the pose the drag started at
    if not d.moved:
        # a click without motion: keep the selection, drop the no-op undo entry
        state.history.drop_last()
        if d.kind == "pole":
            state.touch()
            return
        g = state.handle_for(d.bone)
        if g is not None and not g.pinned:
            state.handles.remove(g)
        state.solve_pending = False
    state.touch()


def cancel_drag(state: AppState) -> None:
    """Esc during a drag: everything goes back to how it was before the drag began, and the
    drag leaves nothing to redo."""
    if state.drag is None:
        return
    state.drag = None
    snap = state.history.drop_last()  # the step begin_drag pushed
    if snap is not None:
        state.restore(snap)
        restore_timeline(state, snap.timeline)
        sync_compare(state)
    state.status = "drag cancelled"
    state.touch()


def click(state: AppState, px: float, py: float) -> str | None:
    """A left press in the viewport: begin a drag on the bone it grabs (selecting it; the
    selected bone's handle marker always grabs that bone, see :mod:`ikpose.app.clicks`), or
    deselect on empty space. Returns the bone."""
    pole = pole_under(state, px, py)
    if pole is not None and state.handle_for(pole) is not None:
        begin_pole_drag(state, pole, px, py)
        return pole
    b = press_bone(state, px, py)
    if b is None:
        select(state, None)
    else:
        begin_drag(state, b, px, py)
    return b


def release_click(state: AppState) -> None:
    """The left button came up: end the drag; a repeated click (released without moving
    at the spot of the previous one) selects the next bone under the cursor."""
    moved = state.drag is not None and state.drag.moved
    end_drag(state)
    nxt = None if moved else bone_after_click(state)
    if nxt is not None:
        select(state, nxt)


def toggle_pin(state: AppState, bone: str | None = None) -> bool | None:
    """Pin ``bone`` (default: hovered, else selected) where it is now, or unpin it.
    Returns the new pinned state (None if there was no bone)."""
    bone = bone or state.hover or state.effector
    if bone is None:
        return None
    state.skeleton.index(bone)
    _push(state, f"pin {bone}")
    g = state.handle_for(bone)
    if g is not None and g.pinned:
        state.handles.remove(g)
        pinned = False
    else:
        pin = pin_handle(state.skeleton, state.pose, bone)  # a foot keeps its orientation: it stays flat
        if g is not None:
            state.handles.remove(g)  # (the pin goes last: the effector's handle first)
            pin = replace(pin, pole=g.pole, twist=g.twist, chain=g.chain)
        state.handles.append(pin)
        pinned = True
    state.solve_pending = False
    state.solver_state = None
    state.touch()
    return pinned


def remove_handle(state: AppState, bone: str) -> None:
    g = state.handle_for(bone)
    if g is None:
        return
    _push(state, f"remove handle {bone}")
    state.handles.remove(g)
    state.solve_pending = False
    state.touch()


def clear_handles(state: AppState) -> None:
    if not state.handles:
        return
    _push(state, "clear handles")
    state.handles = []
    state.solve_pending = False
    state.touch()


def set_handle_weight(state: AppState, bone: str, weight: float) -> None:
    g = state.handle_for(bone)
    if g is None or not (math.isfinite(weight) and weight > 0):
        return
    push_resolve(state)
    state.put(replace(g, weight=float(weight)))
    state.solve_pending = True
    state.touch()


def handles_to_solve(state: AppState) -> list:
    """The app's handles, the effector's first and the pins after it (what "solve and
    record" solves); empty unless the effector has an unpinned handle."""
    g = state.handle_for(state.effector) if state.effector else None
    if g is None or g.pinned:
        return []
    return [g] + [p for p in state.handles if p.pinned]


# ---------------------------------------------------------------------------------------------
# solver choice and settings


def set_method(state: AppState, key: str) -> None:
    """Switch the solver live (mid-drag too)."""
    get_method(key)
    if key == state.method:
        return
    push_resolve(state)
    state.method = key
    if state.compare.enabled and state.compare.runs:
        state.compare.runs[0].method = key
        state.compare.runs[0].state = None
    resolve(state)


def cycle_method(state: AppState, step: int = 1) -> str:
    keys = [m.key for m in methods()]
    i = keys.index(state.method) if state.method in keys else -1
    set_method(state, keys[(i + step) % len(keys)])
    return state.method


def set_iterations_per_frame(state: AppState, n: int) -> None:
    """Incremental mode: solver iterations per frame (at least 1)."""
    n = max(1, int(n))
    if n != state.iterations_per_frame:
        state.iterations_per_frame = n
        state.touch()


def set_chain_length(state: AppState, length: int | str | None) -> None:
    """The handles' default chain: ``"limb"`` (up to the trunk), None / ``"root"`` (to the
    root) or a count of bones with dofs from the handle's bone up."""
    if length == "root":
        length = None
    elif length != "limb" and length is not None:
        length = max(1, int(length))
    set_settings(state, chain_length=length)


def chain_count(state: AppState, bone: str | None = None) -> int:
    """How many bones with dofs the chain of ``bone`` (default the effector) moves now."""
    from ikpose.core.limbs import chain_length

    return chain_length(state.skeleton, state.chain_bones(bone))


def set_mode(state: AppState, mode: Mode | str) -> None:
    mode = Mode(mode)
    if mode is state.mode:
        return
    push_resolve(state)
    state.mode = mode
    resolve(state)


# ---------------------------------------------------------------------------------------------
# FK editing


def begin_edit(state: AppState, label: str) -> None:
    """Record one undo step before a continuous edit (a slider drag)."""
    _push(state, label)


def set_dof(state: AppState, dof: int, value: float) -> None:
    """Set dof ``dof`` directly (radians / raw units), clamped into its limits; the
    effector's unpinned handle follows its bone so the solver does not pull it back."""
    lo, hi = state.skeleton.limits[dof]
    v = float(np.clip(value, lo, hi))
    if state.pose.dofs[dof] == v:
        return
    dofs = state.pose.dofs.copy()
    dofs[dof] = v
    state.pose = Pose(state.pose.root_translation.copy(), dofs)
    state.solve_start = state.pose.copy()  # a later re-solve starts from the edited pose
    state.solve_pending = False
    g = state.effector_handle
    if g is not None and not g.pinned:
        state.put(g.moved(end_position(state, g.bone)))
    if state.compare.enabled:
        compare_restart(state, state.pose)
        state.solve_pending = False
    state.touch()


# ---------------------------------------------------------------------------------------------
# resets, undo


def _reset(state: AppState, pose, label: str) -> None:
    _push(state, label)
    state.pose = pose
    state.handles = []
    state.solve_pending = False
    state.solver_state = None
    sync_compare(state)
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
    restore_timeline(state, snap.timeline)
    sync_compare(state)
    state.status = f"undid {snap.label}" if snap.label else "undo"
    return True


def redo(state: AppState) -> bool:
    snap = state.history.redo(state.snapshot())
    if snap is None:
        state.status = "nothing to redo"
        return False
    state.restore(snap)
    restore_timeline(state, snap.timeline)
    sync_compare(state)
    state.status = "redo"
    return True

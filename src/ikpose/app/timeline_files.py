"""Animation files from the app (pure: no GL): a new animation from the pose on screen, open
and save an animation file, export the baked frames as AMC or BVH. Every command raises an
:class:`~ikpose.errors.IkposeError` (the path and the reason) and then leaves everything as it was."""

from __future__ import annotations

import os
from pathlib import Path

from ikpose.anim import Animation, Key
from ikpose.app.state import AppState
from ikpose.app.timeline import NEW_FPS, NEW_FRAMES, start
from ikpose.errors import IkposeError, WriteError, why


def new_animation(state: AppState, now: float = 0.0) -> None:
    """A new animation without a base: :data:`NEW_FRAMES` frames at :data:`NEW_FPS`, the pose
    on screen keyed at its first frame."""
    state.push_undo("new animation")
    anim = Animation(state.skeleton, NEW_FPS, 1, NEW_FRAMES, keys=(Key.of_pose(1, state.pose),),
                     skeleton_path=state.skeleton_path or None)
    start(state, anim)
    state.info(f"new animation: frames 1..{NEW_FRAMES} at {NEW_FPS:g} fps, the pose keyed at frame 1", now)


def open_animation(state: AppState, path, now: float = 0.0) -> None:
    """Open an animation file: its skeleton, base clip and keys. Raises :class:`IkposeError`
    (a malformed or unreadable file: path, line, reason); then nothing changes."""
    from ikpose.anim import load_animation
    from ikpose.app.view import frame_all

    path = os.path.expanduser(str(path).strip())
    try:
        anim = load_animation(path)
    except OSError as exc:
        raise IkposeError(f"cannot read {path}: {why(exc)}") from exc
    state.push_undo(f"open {Path(path).name}")
    state.skeleton, state.skeleton_path = anim.skeleton, anim.skeleton_path or ""
    state.motion, state.motion_path = anim.base, anim.base_path
    state.frame = anim.first if anim.base is not None else None
    state.handles, state.effector, state.hover, state.drag = [], None, None, None
    state.preferred, state.stiffness, state.poles, state.notes = {}, {}, {}, ()
    state.solve_pending, state.solver_state, state.solve_start = False, None, None
    start(state, anim, path=path)
    frame_all(state)
    for w in anim.warnings:
        state.info(f"warning: {w}", now)
    state.info(f"opened {path}: {len(anim.keys)} keys, {len(anim.constraints)} constraints, "
               f"frames {anim.first}..{anim.last} at {anim.fps:g} fps", now)


def save_animation(state: AppState, path, now: float = 0.0) -> str:
    """Write the animation file; returns the path written. Raises :class:`IkposeError` (no
    animation; :class:`WriteError`: the path and why)."""
    from ikpose.anim import save_animation as save

    tl = state.timeline
    if tl is None:
        raise IkposeError("no animation to save: open a motion or start a new animation")
    path = os.path.expanduser(str(path).strip())
    try:
        save(path, tl.anim)
    except OSError as exc:  # (a typed error names the path already)
        raise WriteError(f"cannot save {path}: {why(exc)}") from exc
    tl.path = path
    state.info(f"saved the animation to {path}", now)
    return path


def export_baked(state: AppState, path, now: float = 0.0) -> str:
    """Every baked frame as AMC or BVH (by the suffix); returns the path written. Raises
    :class:`IkposeError` (no animation; :class:`WriteError`: the path and why)."""
    from ikpose.jobs.anim_export import write_frames

    tl = state.timeline
    if tl is None:
        raise IkposeError("no animation to export")
    path = os.path.expanduser(str(path).strip())
    try:
        write_frames(tl.anim, tl.cache.all(), path)
    except OSError as exc:  # (a typed error names the path already)
        raise WriteError(f"cannot export {path}: {why(exc)}") from exc
    state.info(f"exported {tl.anim.n_frames} baked frames to {path}", now)
    return path

"""Opening and saving files from the app: a skeleton (ASF, or BVH with its frames), a motion
frame, the pose, and BVH exports of the pose or the motion (pure: no GL). An opened motion
becomes the base clip of a new animation (:func:`ikpose.app.timeline.animate_motion`).

Every command raises an :class:`~ikpose.errors.IkposeError` (a malformed file: its
path, line and reason; an OSError: the path and the reason) and then leaves everything as it
was; the GUI shows it in the banner (:func:`ikpose.app.commands.attempt`).
"""

from __future__ import annotations

import os
from pathlib import Path

from ikpose.app.compare import compare_stop, sync_compare
from ikpose.app.state import AppState, SolveStats
from ikpose.app.timeline import animate_motion, show
from ikpose.app.view import frame_all, frame_if_outside
from ikpose.errors import IkposeError, WriteError, why
from ikpose.formats.amc import save_amc
from ikpose.formats.loading import load_motion, load_skeleton


def _reading(path, exc: OSError) -> IkposeError:
    """An OSError while reading ``path`` as a typed error naming the path and the reason."""
    return IkposeError(f"cannot read {path}: {why(exc)}")


def load_skeleton_file(state: AppState, path, now: float = 0.0) -> None:
    """Open an ASF, or a BVH (its hierarchy, and its frames as the motion, the first one
    posed). Raises :class:`IkposeError` (file:line: reason) on a malformed or unreadable file;
    then nothing changes."""
    from ikpose.formats.bvh_skeleton import own_motion

    path = os.path.expanduser(str(path).strip())
    try:
        skel = load_skeleton(path)
        if skel.n_bones == 0:
            raise IkposeError(f"{path}: the skeleton has no bones")
        motion = own_motion(skel)
    except OSError as exc:
        raise _reading(path, exc) from exc
    state.push_undo(f"load {Path(path).name}")
    if state.compare.enabled:
        compare_stop(state)
    state.skeleton, state.skeleton_path = skel, path
    state.motion = state.motion_path = state.frame = None
    state.pose = skel.rest_pose()
    if motion is not None and len(motion):
        state.motion, state.motion_path, state.frame = motion, path, int(motion.frame_numbers[0])
        state.pose = motion.poses[0].copy()
    state.start_pose = state.pose.copy()
    state.handles, state.effector, state.hover, state.drag = [], None, None, None
    # the posing options name the old skeleton's bones and dofs: the new one starts afresh
    state.preferred, state.stiffness, state.poles, state.notes = {}, {}, {}, ()
    state.solve_start = None
    state.stats = SolveStats()
    state.solve_pending = False
    state.solver_state = None
    frame_all(state)
    animate_motion(state)  # a BVH's frames are the base of a new animation (none: no timeline)
    frames = f", {len(state.motion)} frames" if state.motion is not None else ""
    state.info(f"loaded {path} ({skel.n_bones} bones, {skel.n_dofs} dofs{frames})", now)
    state.touch()


def load_amc_file(state: AppState, path, frame: int | None = None, now: float = 0.0) -> None:
    """Open an AMC (or a BVH of the current BVH skeleton) and take frame ``frame`` (default
    its first) as the pose and the "reset to frame" pose. Raises :class:`IkposeError` (a
    malformed or unreadable file, a frame it does not have); then nothing changes."""
    path = os.path.expanduser(str(path).strip())
    if frame is not None and path == state.motion_path and frame == state.frame and state.motion is not None:
        # (Return in the path field, then a click on Load: the second is not a reload)
        state.info(f"{path} frame {frame} is loaded already (Reset to AMC frame puts it back)", now)
        return
    try:
        motion = load_motion(path, state.skeleton)
        if frame is None:
            frame = int(motion.frame_numbers[0])
        pose = motion.pose_at(frame)
    except OSError as exc:
        raise _reading(path, exc) from exc
    except IndexError as exc:
        raise IkposeError(f"{path}: {exc}") from exc
    state.push_undo(f"load {Path(path).name}")
    state.motion, state.motion_path, state.frame = motion, path, int(frame)
    _show_frame(state, pose)
    animate_motion(state)  # the clip is the base of a new animation
    first, last = int(motion.frame_numbers[0]), int(motion.frame_numbers[-1])
    state.info(f"loaded {path}: {len(motion)} frames ({first}..{last}), showing frame {frame}", now)


def load_motion_field(state: AppState, path, frame: int | None, now: float = 0.0, *, typed: bool = False) -> None:
    """The motion field's Load: frame ``frame`` of the motion loaded now; a motion file not
    loaded yet starts at its own first frame (the field still holds the previous file's
    number), unless the user ``typed`` the frame. Raises as :func:`load_amc_file`."""
    same = state.motion is not None and os.path.expanduser(str(path).strip()) == state.motion_path
    load_amc_file(state, path, frame if same or typed else None, now)


def _show_frame(state: AppState, pose) -> None:
    """A motion frame becomes the pose and the reset-to-frame pose; the handles go; the camera
    frames the character again if the frame took it out of the view."""
    state.pose = pose.copy()
    state.start_pose = pose.copy()
    state.handles = []
    state.solve_pending = False
    state.solver_state = None
    sync_compare(state)
    frame_if_outside(state)
    state.touch()


def show_motion_frame(state: AppState, frame: int, now: float = 0.0) -> None:
    """Step to frame ``frame`` (as numbered in the file) of the motion already loaded, without
    reading the file again (one undo step). Raises :class:`IkposeError` for a frame it does
    not have or when no motion is loaded; then nothing changes."""
    if state.motion is None:
        raise IkposeError("no motion is loaded: load an AMC first")
    try:
        pose = state.motion.pose_at(int(frame))
    except IkposeError:
        raise
    except (IndexError, ValueError) as exc:
        raise IkposeError(str(exc)) from exc
    state.push_undo(f"frame {frame}")
    tl = state.timeline
    if tl is not None and tl.anim.base is state.motion:  # the animation's frame: keys and plants shown
        show(state, int(frame))
        frame_if_outside(state)
        return
    state.frame = int(frame)
    _show_frame(state, pose)


def save_pose(state: AppState, path, now: float = 0.0, *, run: int | None = None) -> str:
    """Write the pose as a one-frame AMC; returns the path written. In compare mode the pose
    of compare run ``run`` (default the first, the app's method), and the message names that
    method. Raises :class:`IkposeError` (no such run; :class:`WriteError`: the path and why)."""
    from ikpose.solvers.methods import get_method

    path = os.path.expanduser(str(path).strip())
    runs = state.compare.runs if state.compare.enabled else []
    if runs and run is None:
        run = 0
    if runs and not 0 <= run < len(runs):
        raise IkposeError(f"cannot save: there is no compared solver {run + 1}")
    pose, whose = (runs[run].pose, f"the {get_method(runs[run].method).label} pose") if runs else (state.pose, "pose")
    try:
        save_amc(path, state.skeleton, pose, comment=f"posed with ikpose ({whose})" if runs else "posed with ikpose")
    except OSError as exc:  # (a typed error names the path already)
        raise WriteError(f"cannot save {path}: {why(exc)}") from exc
    state.info(f"saved {whose} to {path}", now)
    return path


def _unused(path: Path) -> Path:
    """``path``, or ``stem_2.suffix``, ``stem_3...``: a name nothing has yet (never overwrite)."""
    k, out = 2, path
    while out.exists():
        out, k = path.with_name(f"{path.stem}_{k}{path.suffix}"), k + 1
    return out


def export_bvh(state: AppState, path=None, *, motion: bool = False, now: float = 0.0) -> str:
    """Write the current pose (or, with ``motion``, every frame of the loaded motion) as a BVH
    (:mod:`ikpose.formats.bvh_export`). Without ``path``: ``<skeleton>_pose.bvh`` or
    ``<motion>.bvh`` in the working folder, under a new name if that one is taken. Returns the
    path written; raises :class:`IkposeError` (no motion; :class:`WriteError`: the path and why)."""
    from ikpose.formats.bvh import write_bvh
    from ikpose.formats.bvh_export import skeleton_to_bvh

    if motion and state.motion is None:
        raise IkposeError("no motion is loaded: export the pose instead")
    stem = Path(str(state.motion_path if motion else state.skeleton_path or "pose")).stem
    if path:
        target = Path(os.path.expanduser(str(path).strip()))
    else:
        target = _unused(Path.cwd() / f"{stem}{'' if motion else '_pose'}.bvh")
    frame_time = getattr(state.motion, "frame_time", 0.0) if motion else 0.0
    try:
        if target.exists() and not target.is_file():
            raise WriteError(f"{target} exists and is not a regular file")
        poses = state.motion.poses if motion else state.pose
        write_bvh(skeleton_to_bvh(state.skeleton, poses, frame_time=frame_time or 1.0 / 120.0), target)
    except OSError as exc:  # (a typed error names the path already)
        raise WriteError(f"cannot export {target}: {why(exc)}") from exc
    what = f"{len(state.motion)} frames" if motion else "the pose"
    state.info(f"exported {what} as BVH to {target}", now)
    return str(target)

"""Opening and saving files from the app: a skeleton, a motion frame, the pose (pure: no GL).

Errors go to the window's banner (``state.error``) and leave everything as it was.
"""

from __future__ import annotations

import os
from pathlib import Path

from ikpose.app.compare import compare_stop, sync_compare
from ikpose.app.state import AppState
from ikpose.app.view import frame_all
from ikpose.errors import IkposeError
from ikpose.formats.amc import load_amc, save_amc
from ikpose.formats.loading import load_skeleton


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
    state.push_undo(f"load {Path(path).name}")
    if state.compare.enabled:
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
    state.push_undo(f"load {Path(path).name}")
    state.motion, state.motion_path, state.frame = motion, path, int(frame)
    state.pose = pose.copy()
    state.start_pose = pose.copy()
    state.goals = [g for g in state.goals if False]
    state.solve_pending = False
    state.solver_state = None
    sync_compare(state)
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

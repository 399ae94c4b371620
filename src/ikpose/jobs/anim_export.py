"""Baked animation frames to files: AMC or BVH by the output's suffix (the CLI's ``bake``,
the GUI's Export), and to video at the animation's own frame rate (``render``, Record)."""

from __future__ import annotations

import os
from pathlib import Path

from ikpose.anim.baking import Baked
from ikpose.errors import UsageError

SUFFIXES = (".amc", ".bvh")


def check_suffix(out: str | os.PathLike) -> str:
    """``.amc`` or ``.bvh`` (any case), else UsageError naming the path."""
    suffix = Path(str(out)).suffix.lower()
    if suffix not in SUFFIXES:
        raise UsageError(f"--out must end in .amc or .bvh, not {str(out)!r}")
    return suffix


def write_baked(baked: Baked, out: str | os.PathLike) -> str:
    """Write every baked frame to ``out`` (``.amc``: the animation's frame numbers; ``.bvh``:
    frame time ``1 / fps``), atomically. Returns the suffix written."""
    return write_frames(baked.animation, baked.states, out, baked.frames)


def write_frames(anim, states, out: str | os.PathLike, frames=None) -> str:
    """Write ``states (F, n_dofs + 3)`` of ``anim`` (its frames ``first..last`` unless
    ``frames``) to ``out`` by its suffix; returns the suffix."""
    from ikpose.core.skeleton import Pose

    suffix = check_suffix(out)
    skel = anim.skeleton
    poses = Pose(states[:, -3:].copy(), states[:, :-3].copy())
    if suffix == ".amc":
        from ikpose.formats.amc import save_amc

        save_amc(out, skel, poses, frame_numbers=anim.frames if frames is None else frames,
                 comment=f"baked by ikpose: frames {anim.first}..{anim.last} at {anim.fps:g} fps")
    else:
        from ikpose.formats.bvh import write_bvh
        from ikpose.formats.bvh_export import skeleton_to_bvh

        write_bvh(skeleton_to_bvh(skel, poses, frame_time=1.0 / anim.fps), out)
    return suffix


def render_baked(baked: Baked, out, **kwargs):
    """Play the baked frames to video, one video frame per animation frame at its fps
    (:func:`ikpose.jobs.clips.render_motion`)."""
    from ikpose.jobs.clips import render_motion

    fps = float(baked.animation.fps)
    return render_motion(baked.animation.skeleton, baked.motion(baked.animation.base_path or "animation"), out,
                         fps=fps, motion_fps=fps, **kwargs)

"""``ikpose fk``: world positions of every bone's start and end, for a rest pose or AMC frames.

``--all-frames`` streams: forward kinematics runs on chunks of frames and each frame is
written as soon as it is computed, so memory holds the motion's arrays and one chunk, not
every position of every frame (a 200 MB AMC gives about 1 GB of JSON).

A folder (``ikpose fk DIR --out DIR2``): every clip's positions as ``.npz`` by the folder
runner (:mod:`ikpose.jobs.folder`).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from ikpose.cli.common import add_motion_arguments, add_skeleton_argument, load_inputs
from ikpose.cli.folder_args import add_folder_arguments, run_folder_command
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose
from ikpose.errors import IkposeError, UsageError
from ikpose.formats.textio import json_dumps

#: frames per forward-kinematics call while streaming
CHUNK_FRAMES = 2048


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_skeleton_argument(parser)
    add_motion_arguments(parser)
    parser.add_argument("--all-frames", action="store_true", help="every frame of the --amc motion")
    parser.add_argument("--units", choices=("file", "m"), default="file",
                        help="raw file units (default) or metres by the CMU rule (raw / :units length * 0.0254)")
    parser.add_argument("--json", action="store_true", help="print the stable JSON form")
    parser.add_argument("--out", type=Path, default=None, metavar="DIR",
                        help="for a folder input: where each clip's positions go (NAME.npz: frames, starts, ends, "
                             "bones, units)")
    parser.add_argument("--skeleton", dest="folder_skeleton", type=Path, default=None, metavar="S.asf",
                        help="for a folder input: the ASF of every .amc (default: NN.asf beside NN_MM.amc)")
    add_folder_arguments(parser)


def run(args: argparse.Namespace) -> int:
    if args.skeleton.is_dir():
        if args.amc is not None or args.frame is not None or args.all_frames:
            raise UsageError("a folder input takes every frame of every clip: --amc, --frame and --all-frames "
                             "do not apply")
        return run_folder_command("fk", args, skeleton=args.folder_skeleton, options={"units": args.units})
    if args.out is not None:
        raise UsageError("--out is for a folder input (one skeleton prints its positions on stdout)")
    if args.all_frames and args.frame is not None:
        raise UsageError("--all-frames and --frame exclude each other")
    loaded = load_inputs(args, whole_motion=args.all_frames)
    if args.all_frames and loaded.motion is None:
        raise UsageError("--all-frames needs --amc (or a .bvh skeleton with frames)")
    skel = loaded.skeleton
    if args.all_frames:
        poses, numbers = loaded.motion.poses, loaded.motion.frame_numbers
    else:
        p = loaded.pose
        poses = Pose(p.root_translation[None], p.dofs[None])
        numbers = np.array([loaded.frame if loaded.frame is not None else 0])
    order = list(skel.file_order)
    names = [skel.names[b] for b in order]
    chunks = _positions(skel, poses, numbers, order, skel.metres_per_unit if args.units == "m" else 1.0,
                        str(args.amc or args.skeleton))
    out = sys.stdout
    if args.json:
        out.write(json_dumps({"units": args.units, "bones": names})[:-1] + ',"frames":[')
        frame = _frame_template(len(names))
        sep = ""
        for nums, starts, ends in chunks:
            for n, s, e in zip(
                nums.tolist(),
                starts.reshape(len(nums), -1).tolist(),
                ends.reshape(len(nums), -1).tolist(),
                strict=False,
            ):
                out.write(sep + frame % (n, *s, *e))
                sep = ","
        out.write("]}\n")
        return 0
    width = max(len(n) for n in names)
    for nums, starts, ends in chunks:
        for n, s, e in zip(nums, starts, ends, strict=False):
            lines = [f"frame {n}  ({args.units} units)"]
            lines += [
                f"  {name:<{width}}  start {np.array2string(a, precision=5, suppress_small=True)}"
                f"  end {np.array2string(b, precision=5, suppress_small=True)}"
                for name, a, b in zip(names, s, e, strict=False)
            ]
            out.write("\n".join(lines) + "\n")
    return 0


def _positions(skel, poses: Pose, numbers: np.ndarray, order: list[int], scale: float, source: str):
    """``(numbers (B,), starts (B, n_bones, 3), ends (B, n_bones, 3))`` for chunks of
    :data:`CHUNK_FRAMES` frames, bones in ``order``; an error, not a ``null``, for a
    non-finite position."""
    for k in range(0, len(numbers), CHUNK_FRAMES):
        sl = slice(k, k + CHUNK_FRAMES)
        fk = forward_kinematics(skel, Pose(poses.root_translation[sl], poses.dofs[sl]))
        starts, ends = fk.starts[:, order] * scale, fk.ends[:, order] * scale
        if not (np.isfinite(starts).all() and np.isfinite(ends).all()):
            bad = int(numbers[sl][~(np.isfinite(starts).all(axis=(1, 2)) & np.isfinite(ends).all(axis=(1, 2)))][0])
            raise IkposeError(f"{source}: frame {bad}: a bone position is not a finite number")
        yield numbers[sl], starts, ends


def _frame_template(n_bones: int) -> str:
    """``%``-format of one frame's JSON object, as :func:`~ikpose.formats.textio.json_dumps`
    writes it (``%r`` of a float is its shortest round-trip repr, as in JSON)."""
    points = ",".join(["[%r,%r,%r]"] * n_bones)
    return '{"frame":%d,"start":[' + points + '],"end":[' + points + "]}"

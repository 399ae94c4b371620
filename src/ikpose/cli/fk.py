"""``ikpose fk``: world positions of every bone's start and end, for a rest pose or AMC frames."""

from __future__ import annotations

import argparse

import numpy as np

from ikpose.cli.common import add_motion_arguments, add_skeleton_argument, load_inputs, print_json
from ikpose.core.fk import forward_kinematics
from ikpose.errors import UsageError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_skeleton_argument(parser)
    add_motion_arguments(parser)
    parser.add_argument("--all-frames", action="store_true", help="every frame of the --amc motion")
    parser.add_argument("--units", choices=("file", "m"), default="file",
                        help="raw file units (default) or metres by the CMU rule (raw / :units length * 0.0254)")
    parser.add_argument("--json", action="store_true", help="print the stable JSON form")


def run(args: argparse.Namespace) -> int:
    if args.all_frames and args.frame is not None:
        raise UsageError("--all-frames and --frame exclude each other")
    loaded = load_inputs(args)
    if args.all_frames and loaded.motion is None:
        raise UsageError("--all-frames needs --amc (or a .bvh skeleton with frames)")
    skel = loaded.skeleton
    if args.all_frames:
        poses, numbers = loaded.motion.poses, loaded.motion.frame_numbers.tolist()
    else:
        poses = loaded.pose
        poses = type(poses)(poses.root_translation[None], poses.dofs[None])
        numbers = [loaded.frame if loaded.frame is not None else 0]
    fk = forward_kinematics(skel, poses)  # all frames at once
    scale = skel.metres_per_unit if args.units == "m" else 1.0
    order = list(skel.file_order)
    starts = fk.starts[:, order] * scale
    ends = fk.ends[:, order] * scale
    names = [skel.names[b] for b in order]
    if args.json:
        print_json({
            "units": args.units,
            "bones": names,
            "frames": [{"frame": int(n), "start": s.tolist(), "end": e.tolist()} for n, s, e in zip(numbers, starts, ends)],
        })
        return 0
    width = max(len(n) for n in names)
    for n, s, e in zip(numbers, starts, ends):
        print(f"frame {n}  ({args.units} units)")
        for name, a, b in zip(names, s, e):
            print(f"  {name:<{width}}  start {np.array2string(a, precision=5, suppress_small=True)}"
                  f"  end {np.array2string(b, precision=5, suppress_small=True)}")
    return 0

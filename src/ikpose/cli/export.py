"""``ikpose export SKELETON --out FILE.bvh|FILE.blend``: a skeleton and its motion or pose for
the tools animators use.

* ``.bvh``: hierarchy, offsets and channels from the skeleton (axis frames and dof orders
  honoured, so BVH forward kinematics equals ikpose's), with every frame of ``--amc`` (or of a
  ``.bvh`` skeleton), or one frame: ``--frame N`` of it, the ``--pose`` file's first frame, or
  the rest pose.
* a folder (``ikpose export DIR --out DIR2``): every clip of it as BVH (an AMC with the
  ``NN.asf`` beside it, or ``--skeleton``), by the folder runner (:mod:`ikpose.jobs.folder`).
* ``.blend`` (through Blender, headless): the rig: an armature whose bones' local axes are the
  ASF joint axes, dofs as IK locks, limits as IK limits, IK constraints with pole targets on
  both legs and both arms, in the pose (``--pose``, ``--amc``/``--frame``, or rest).

``--scale m`` writes metres (``skeleton.metres_per_unit``), ``file`` (default) raw units.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ikpose.cli.common import add_motion_arguments, add_skeleton_argument, check_out, load_inputs
from ikpose.cli.folder_args import add_folder_arguments, run_folder_command
from ikpose.errors import UsageError

SUFFIXES = (".bvh", ".blend")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_skeleton_argument(parser)
    add_motion_arguments(parser)
    parser.add_argument("--pose", type=Path, default=None, metavar="POSE.amc",
                        help="a pose file (its first frame; e.g. saved by the GUI or `ikpose solve --out`)")
    parser.add_argument("--scale", choices=("file", "m"), default="file",
                        help="lengths in the skeleton file's units (default) or metres")
    parser.add_argument("--fps", type=float, default=None,
                        help="BVH frame rate (default: a BVH skeleton's own, else 120 as CMU)")
    parser.add_argument("--blender", default=None, metavar="PATH",
                        help="Blender executable for .blend (default: on PATH)")
    parser.add_argument("--out", required=True, metavar="FILE.bvh|FILE.blend|DIR",
                        help="output file (a folder for a folder input)")
    parser.add_argument("--skeleton", dest="folder_skeleton", type=Path, default=None, metavar="S.asf",
                        help="for a folder input: the ASF of every .amc (default: NN.asf beside NN_MM.amc)")
    parser.add_argument("--json", action="store_true", help="for a folder input: print the summary as JSON")
    add_folder_arguments(parser)


def run(args: argparse.Namespace) -> int:
    if args.skeleton.is_dir():
        return _folder(args)
    if args.json:
        raise UsageError("--json is for a folder input (the summary of its clips)")
    out = Path(args.out)
    suffix = out.suffix.lower()
    if suffix not in SUFFIXES:
        raise UsageError(f"--out must end in .bvh or .blend, not {args.out!r}")
    if not out.parent.is_dir():
        raise UsageError(f"--out: directory {str(out.parent)!r} does not exist")
    check_out(args.out, args=args)  # the output policy: not an input, not read-only, not a device
    if args.pose is not None and (args.amc is not None or args.frame is not None):
        raise UsageError("--pose excludes --amc and --frame")
    if args.fps is not None and not (math.isfinite(args.fps) and 0 < args.fps <= 10000):
        raise UsageError(f"--fps must be in (0, 10000], not {args.fps}")
    loaded = load_inputs(args)
    skel = loaded.skeleton
    pose = loaded.pose
    if args.pose is not None:
        from ikpose.formats.loading import load_motion

        motion = load_motion(args.pose, skel)
        if len(motion) == 0:
            raise UsageError(f"{args.pose}: the pose file has no frames")
        pose = motion.poses[0]
    scale = skel.metres_per_unit if args.scale == "m" else 1.0
    if suffix == ".bvh":
        from ikpose.formats.bvh import write_bvh
        from ikpose.formats.bvh_export import skeleton_to_bvh

        whole = args.pose is None and args.frame is None and loaded.motion is not None
        poses = loaded.motion.poses if whole else pose
        own = getattr(loaded.motion, "frame_time", 0.0) if whole else 0.0
        fps = args.fps or (1.0 / own if own else 120.0)
        bvh = skeleton_to_bvh(skel, poses, frame_time=1.0 / fps, scale=scale)
        write_bvh(bvh, out)
        print(f"wrote {out}: {bvh.n_joints} joints, {bvh.n_frames} frame{'s' if bvh.n_frames != 1 else ''} "
              f"at {fps:g} fps, {'metres' if args.scale == 'm' else 'file units'}")
        return 0
    from ikpose.jobs.blender.rig import export_rig

    info = export_rig(skel, pose, out, scale=scale, blender=args.blender)
    print(f"wrote {out}: {info['bones']} bones, IK on {', '.join(info['ik']) or 'no limbs'} "
          f"(Blender {info['blender_version']}, {info['seconds']:.1f} s)")
    for w in info.get("warnings", ()):
        print(f"note: {w}")
    return 0


def _folder(args: argparse.Namespace) -> int:
    if args.amc is not None or args.frame is not None or args.pose is not None or args.blender is not None:
        raise UsageError("a folder input exports every clip as BVH: --amc, --frame, --pose and --blender do not apply")
    if Path(args.out).suffix.lower() in SUFFIXES:
        raise UsageError(f"a folder input needs --out FOLDER, not {args.out!r}")
    if args.fps is not None and not (math.isfinite(args.fps) and 0 < args.fps <= 10000):
        raise UsageError(f"--fps must be in (0, 10000], not {args.fps}")
    return run_folder_command("export", args, skeleton=args.folder_skeleton,
                              options={"fps": args.fps, "scale": args.scale})

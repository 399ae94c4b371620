"""Arguments and loading shared by the sub-commands."""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from pathlib import Path

from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import UsageError
from ikpose.formats.amc import Motion, load_amc_frame
from ikpose.formats.loading import load_motion, load_skeleton
from ikpose.formats.resources import default_skeleton_path
from ikpose.formats.textio import check_output, json_dumps


def add_skeleton_argument(parser: argparse.ArgumentParser, *, optional: bool = False) -> None:
    if optional:
        parser.add_argument("skeleton", nargs="?", type=Path, default=None,
                            help="Acclaim .asf or .bvh skeleton (default: the bundled humanoid)")
    else:
        parser.add_argument("skeleton", type=Path, help="Acclaim .asf or .bvh skeleton file (a BVH brings its frames)")


def add_motion_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--amc", type=Path, default=None,
                        help="Acclaim .amc motion for the start pose (a .bvh skeleton has its own frames)")
    parser.add_argument("--frame", type=int, default=None,
                        help="frame number as written in the .amc file, or of the .bvh counted from 1 "
                             "(default: the first frame)")


def add_solve_arguments(parser: argparse.ArgumentParser) -> None:
    """The solve options shared by ``solve``, ``render`` and ``screenshot``."""
    parser.add_argument("--chain", type=chain_spec, default="limb", metavar="limb|root|N",
                        help="what each goal moves: 'limb' (up to the nearest trunk junction: hand to "
                             "clavicle, foot to hip; the default), 'root' (everything up to the root) or N "
                             "bones with dofs from the goal's bone up")
    parser.add_argument("--pin", action="append", default=[], metavar="BONE", nargs="+",
                        help="bones held where they are in the start pose")
    parser.add_argument("--lock", action="append", default=[], metavar="DOF", nargs="+",
                        help="dofs that must not move: a bone name (all its dofs) or bone.rx / bone.ry ...")
    parser.add_argument("--root", choices=[m.value for m in _root_modes()], default=None,
                        help="how the root (hips) may move to help the goals: none (the default: the "
                             "character stays in place), translate, rotate or both")
    parser.add_argument("--move-root", action="store_true", help="the same as --root both")
    parser.add_argument("--max-iterations", type=int, default=100, metavar="K",
                        help="iteration cap of the solve (default 100)")
    parser.add_argument("--tolerance", type=float, default=None, metavar="T",
                        help="max distance to the target (default: 1e-4 x skeleton height)")
    parser.add_argument("--no-limits", action="store_true", help="ignore the ASF joint limits")


def _root_modes():
    from ikpose.posing.handles import RootMotion

    return list(RootMotion)


def chain_spec(text: str):
    """``--chain`` value: ``limb``, ``root`` or a bone count >= 1."""
    t = str(text).strip().lower()
    if t in ("limb", "root"):
        return t
    try:
        n = int(t)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected limb, root or a number of bones, not {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"a chain of {n} bones: give at least 1")
    return n


def root_motion(args: argparse.Namespace):
    """The :class:`~ikpose.posing.handles.RootMotion` of ``--root`` / ``--move-root``."""
    from ikpose.posing.handles import RootMotion

    if getattr(args, "move_root", False):
        if args.root not in (None, "both"):
            raise UsageError(f"--move-root means --root both; it contradicts --root {args.root}")
        return RootMotion.BOTH
    return RootMotion(args.root or "none")


def pinned_bones(args: argparse.Namespace) -> list[str]:
    return [b for group in args.pin for b in group]


def solve_settings(args: argparse.Namespace, **extra):
    """:class:`~ikpose.solvers.IKSettings` from :func:`add_solve_arguments` options."""
    import math

    from ikpose.solvers import IKSettings

    if args.max_iterations < 1:
        raise UsageError(f"--max-iterations must be >= 1, not {args.max_iterations}")
    if args.tolerance is not None and not (math.isfinite(args.tolerance) and args.tolerance > 0):
        raise UsageError(f"--tolerance must be a positive number, not {args.tolerance}")
    locked = tuple(d for group in getattr(args, "lock", []) for d in group)
    root = root_motion(args)
    return IKSettings(max_iterations=args.max_iterations, tolerance=args.tolerance, chain_length=args.chain,
                      limits=not args.no_limits, root_rotation=root.rotation, root_translation=root.translation,
                      locked=locked, **extra)


@dataclass
class Loaded:
    skeleton: Skeleton
    motion: Motion | None
    pose: Pose  # start pose: the AMC (or BVH) frame if there is one, else the rest pose
    frame: int | None


def load_inputs(args: argparse.Namespace, *, whole_motion: bool = True) -> Loaded:
    """Skeleton (the bundled one when ``args.skeleton`` is None), motion, start pose. A BVH
    skeleton's motion is its own frames (``--amc`` replaces them). ``whole_motion=False``:
    read an AMC only as far as the start frame (``motion`` then holds that frame and maybe a
    few after it, not the whole file). The motion's warnings (a frame left out) are kept in
    ``args.warnings``: the command prints them on stderr once it has succeeded (an error stays
    the one line on stderr)."""
    from ikpose.formats.bvh_skeleton import own_motion

    path = args.skeleton if getattr(args, "skeleton", None) is not None else default_skeleton_path()
    skel = load_skeleton(path)
    frame = getattr(args, "frame", None)
    amc = getattr(args, "amc", None)
    pose = skel.rest_pose()
    if amc is not None:
        try:
            if whole_motion or not str(amc).lower().endswith(".amc"):
                motion = load_motion(amc, skel)
                frame = int(motion.frame_numbers[0]) if frame is None else frame
                pose = motion.pose_at(frame)
            else:
                motion, pose, frame = load_amc_frame(amc, skel, frame)
        except IndexError as exc:
            raise UsageError(str(exc)) from None
        args.warnings = list(getattr(motion, "warnings", ()))
        return Loaded(skel, motion, pose, frame)
    motion = own_motion(skel)
    if motion is not None and len(motion) == 0:
        motion = None  # a BVH without frames: its rest pose
    if motion is None and frame is not None:
        raise UsageError("--frame needs --amc (or a .bvh skeleton with frames)")
    if motion is not None:
        frame = int(motion.frame_numbers[0]) if frame is None else frame
        try:
            pose = motion.pose_at(frame)
        except IndexError as exc:
            raise UsageError(str(exc)) from None
    return Loaded(skel, motion, pose, frame)


def print_json(obj) -> None:
    """One line of strict JSON on stdout (non-finite numbers, e.g. unlimited joint limits,
    are ``null``)."""
    sys.stdout.write(json_dumps(obj) + "\n")


#: the options that name files a command reads
INPUT_OPTIONS = ("skeleton", "amc", "pose", "task")


def input_paths(args: argparse.Namespace) -> list[Path]:
    """The files a command reads (its skeleton, ``--amc``, ``--pose``, ``--task``)."""
    return [Path(v) for v in (getattr(args, k, None) for k in INPUT_OPTIONS) if v is not None]


def check_out(value, option: str = "--out", args: argparse.Namespace | None = None, *, folder: bool = False) -> None:
    """Check an output option before any work: :class:`UsageError` for an empty path (``--out ""``
    would write nothing, or into the current folder); the output policy
    (:func:`~ikpose.formats.textio.check_output`, docs/reliability.md: no name over 255 bytes,
    never a read-only or non-regular file, never one of the command's inputs of ``args``)."""
    if value is None:
        return
    if not str(value).strip():
        raise UsageError(f"{option} needs a path, not an empty string")
    check_output(value, input_paths(args) if args is not None else (), option=option, folder=folder)

"""Arguments and loading shared by the sub-commands."""

from __future__ import annotations

import argparse
import json
import sys
from dataclasses import dataclass
from pathlib import Path

from ..amc import Motion, load_amc, pose_values
from ..errors import IkposeError
from ..resources import default_skeleton_path
from ..skeleton import Pose, Skeleton, load_skeleton


class UsageError(IkposeError):
    """A command-line argument that cannot be honoured (exit status 2)."""


def add_skeleton_argument(parser: argparse.ArgumentParser, *, optional: bool = False) -> None:
    if optional:
        parser.add_argument("skeleton", nargs="?", type=Path, default=None,
                            help="Acclaim .asf skeleton (default: the bundled humanoid)")
    else:
        parser.add_argument("skeleton", type=Path, help="Acclaim .asf skeleton file")


def add_motion_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--amc", type=Path, default=None, help="Acclaim .amc motion for the start pose")
    parser.add_argument("--frame", type=int, default=None,
                        help="frame number as written in the .amc file (default: its first frame)")


@dataclass
class Loaded:
    skeleton: Skeleton
    motion: Motion | None
    pose: Pose  # start pose: the AMC frame if given, else the rest pose
    frame: int | None


def load_inputs(args: argparse.Namespace) -> Loaded:
    """Skeleton (the bundled one when ``args.skeleton`` is None), motion, start pose."""
    path = args.skeleton if getattr(args, "skeleton", None) is not None else default_skeleton_path()
    skel = load_skeleton(path)
    motion = None
    frame = getattr(args, "frame", None)
    amc = getattr(args, "amc", None)
    if amc is None and frame is not None:
        raise UsageError("--frame needs --amc")
    pose = skel.rest_pose()
    if amc is not None:
        motion = load_amc(amc, skel)
        if frame is None:
            frame = int(motion.frame_numbers[0])
        try:
            pose = motion.pose_at(frame)
        except IndexError as exc:
            raise UsageError(str(exc)) from None
    return Loaded(skel, motion, pose, frame)


def pose_json(skel: Skeleton, pose: Pose) -> dict:
    """``{"root": [values in root order], "bones": {name: [degrees in ASF dof order]}}``."""
    root, bones = pose_values(skel, pose)
    return {"root": root, "bones": bones}


def print_json(obj) -> None:
    json.dump(obj, sys.stdout, indent=None, separators=(",", ":"))
    sys.stdout.write("\n")

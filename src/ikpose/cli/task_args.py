"""The handle options of ``ikpose solve``: a task file (``--task``) and the repeatable flags
that add to it (``--goal``, ``--pin``, ``--pole``, ``--twist``, ``--orient``, ``--aim``)."""

from __future__ import annotations

import argparse
import math
from dataclasses import replace

import numpy as np

from ikpose.cli.common import pinned_bones, root_motion
from ikpose.core.rotations import euler_to_matrix
from ikpose.errors import IkposeError, TaskFileError, UsageError
from ikpose.posing import Handle, Task, bend_for, pin_handle
from ikpose.posing.build import check_task
from ikpose.posing.taskfile import load_task


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--task", default=None, metavar="FILE.json",
                        help="handles (goals, pins, poles, orientations, chains, stiffness) from a task file; "
                             "the flags below add to it")
    parser.add_argument("--goal", action="append", default=[], nargs=4, metavar=("BONE", "X", "Y", "Z"),
                        help="BONE's end (the root: its position) goes to the point; raw units, world frame; "
                             "repeatable")
    parser.add_argument("--effector", default=None, help="the same as --goal BONE with --target X Y Z")
    parser.add_argument("--target", default=None, nargs=3, type=float, metavar=("X", "Y", "Z"),
                        help="the target of --effector")
    parser.add_argument("--pole", action="append", default=[], nargs=4, metavar=("BONE", "X", "Y", "Z"),
                        help="the knee or elbow of BONE's leg or arm points at this point (BONE: a goal's or "
                             "a pin's bone); repeatable")
    parser.add_argument("--twist", action="append", default=[], nargs=2, metavar=("BONE", "DEG"),
                        help="turn the plane of BONE's leg or arm about its line by DEG degrees")
    parser.add_argument("--orient", action="append", default=[], nargs=4, metavar=("BONE", "RX", "RY", "RZ"),
                        help="hold BONE's world frame at this orientation: XYZ Euler angles in degrees about "
                             "the world axes (x applied first); repeatable")
    parser.add_argument("--aim", action="append", default=[], nargs=4, metavar=("BONE", "X", "Y", "Z"),
                        help="turn BONE so its direction points from its start at the point; repeatable")
    parser.add_argument("--bare", action="store_true",
                        help="no posing aids (preferred angles, automatic poles, posture): the bare method")
    parser.add_argument("--prior", nargs="?", const=1.0, default=None, type=float, metavar="WEIGHT",
                        help="the learned pose prior (CMU mocap) pulls toward poses a person takes (weight, "
                             "default 1); with --chain root: the whole body responds (CMU-named skeletons)")
    parser.add_argument("--save-task", default=None, metavar="FILE.json",
                        help="write the handles of this solve as a task file")


def _numbers(values, option: str, bone: str) -> tuple[float, float, float]:
    try:
        out = tuple(float(v) for v in values)
    except ValueError:
        raise UsageError(f"{option} {bone}: expected three numbers, not {' '.join(map(str, values))}") from None
    if not all(math.isfinite(v) for v in out):
        raise UsageError(f"{option} {bone}: the numbers must be finite, not {' '.join(map(str, values))}")
    return out


def _bone(skel, name: str) -> str:
    skel.index(name)  # SkeletonError (an IkposeError) for an unknown bone
    return name


def task_from_args(args: argparse.Namespace, skel, pose) -> Task:
    """The task of a solve: ``--task`` (if any), then each flag in order of kind."""
    task = load_task(args.task) if args.task else Task()
    if args.task:
        try:  # a bone the skeleton lacks, a point far off: the error names the task file
            check_task(skel, task)
        except IkposeError as exc:
            raise TaskFileError(args.task, None, str(exc)) from None
    task = replace(task, chain=args.chain if args.chain is not None else task.chain)
    if args.root is not None or args.move_root:
        task = replace(task, root=root_motion(args))
    if getattr(args, "prior", None) is not None:
        if not (math.isfinite(args.prior) and args.prior >= 0):
            raise UsageError(f"--prior: the weight must be a finite number >= 0, not {args.prior}")
        task = replace(task, prior=float(args.prior))
    if (args.effector is None) != (args.target is None):
        raise UsageError("--effector and --target go together (or use --goal BONE X Y Z)")
    goals = [(args.effector, list(args.target))] if args.effector is not None else []
    goals += [(b, vals) for b, *vals in args.goal]
    def current(bone):
        h = task.handle(bone)
        return h if h is not None else None

    for bone, vals in goals:
        t = _numbers(vals, "--goal", bone)
        h = current(_bone(skel, bone))
        task = task.with_handle(replace(h, target=t, pinned=False, weight=None) if h else Handle(bone, t))
    for bone in pinned_bones(args):
        if task.handle(_bone(skel, bone)) is not None and not task.handle(bone).pinned:
            raise UsageError(f"--pin {bone}: the bone already has a goal; one goal per bone")
        task = task.with_handle(pin_handle(skel, pose, bone))
    for bone, *vals in args.orient:
        rx, ry, rz = _numbers(vals, "--orient", bone)
        rot = euler_to_matrix(np.radians([rx, ry, rz]), "xyz").tolist()
        h = current(_bone(skel, bone))
        task = task.with_handle(replace(h, orientation=rot) if h else Handle(bone, orientation=rot))
    for bone, *vals in args.aim:
        point = _numbers(vals, "--aim", bone)
        h = current(_bone(skel, bone))
        task = task.with_handle(replace(h, aim=point) if h else Handle(bone, aim=point))
    for bone, *vals in args.pole:
        point = _numbers(vals, "--pole", bone)
        h = current(_bone(skel, bone))
        if h is None:
            raise UsageError(f"--pole {bone}: give {bone} a goal or a pin first (the pole bends its leg or arm)")
        if bend_for(skel, bone) is None:
            raise UsageError(f"--pole {bone}: {bone} is not on a leg or an arm below its knee or elbow")
        task = task.with_handle(replace(h, pole=point))
    for bone, deg in args.twist:
        h = current(_bone(skel, bone))
        try:
            value = float(deg)
        except ValueError:
            raise UsageError(f"--twist {bone}: expected degrees, not {deg!r}") from None
        if h is None or not math.isfinite(value):
            raise UsageError(f"--twist {bone}: needs a goal or a pin on {bone} and a finite angle")
        task = task.with_handle(replace(h, twist=value))
    if not task.handles:
        raise UsageError("nothing to solve: give --goal BONE X Y Z (or --effector/--target, --pin, --orient, "
                         "--aim, --task)")
    return task

"""``ikpose render``: render a solve (or a motion) to video, offscreen (EGL, no display).

With ``--effector`` and ``--target``: the solve from the start pose (rest, or ``--amc`` /
``--frame``) to the target, one solver step of ``--iterations-per-frame`` iterations per
video frame, then ``--hold`` seconds of the result. ``--compare A,B,...`` renders several
methods side by side, each labelled with its name, iteration and error.

Without ``--effector``: plays the ``--amc`` motion, or a ``.bvh`` skeleton's own frames (from
``--frame`` if given), to video.

``ikpose render ANIM.json --out clip.mp4``: the animation baked and played frame by frame at
its own fps (``--fps`` resamples it).

Output by suffix: ``.mp4`` (H.264), ``.gif``, or a directory (PNG sequence). A text progress
bar goes to stderr. Ctrl+C or SIGTERM stops early and still leaves a valid file.
"""

from __future__ import annotations

import argparse
import math
import sys

from ikpose.cli.common import (
    add_motion_arguments,
    add_skeleton_argument,
    add_solve_arguments,
    check_out,
    load_inputs,
    pinned_bones,
    solve_settings,
)
from ikpose.errors import UsageError
from ikpose.formats.textio import parse_size as parse_frame_size
from ikpose.jobs.clips import render_motion, render_solve
from ikpose.jobs.solve_plan import plan_solve
from ikpose.solvers.methods import get_method, method_keys

#: videos up to this many pixels get 4x MSAA by default (--samples overrides)
AUTO_MSAA_PIXELS = 640 * 480 + 1


def parse_size(text: str) -> tuple[int, int]:
    """``--size`` of a render or screenshot."""
    return parse_frame_size(text, what="--size", low=16, high=8192)


def task_of(args: argparse.Namespace, skel, pose):
    """The handles of ``--effector``/``--target`` and ``--pin`` (a pinned foot stays flat),
    with ``--chain`` and ``--root``."""
    from ikpose.cli.common import root_motion
    from ikpose.posing import Handle, Task, pin_handle

    handles = [Handle(skel.names[skel.index(args.effector)], tuple(args.target))]
    for b in pinned_bones(args):
        if skel.index(b) == skel.index(args.effector):
            raise UsageError(f"--pin {b}: the bone already has a goal; one goal per bone")
        handles.append(pin_handle(skel, pose, b))
    return Task(tuple(handles), root=root_motion(args), chain=args.chain)


def add_target_arguments(parser: argparse.ArgumentParser, *, compare: bool) -> None:
    """--effector/--target/--solver/... shared by render and screenshot."""
    parser.add_argument("--effector", default=None, metavar="BONE",
                        help="bone whose end should reach the target")
    parser.add_argument("--target", nargs=3, type=float, default=None, metavar=("X", "Y", "Z"),
                        help="target point, raw file units, world frame")
    names = ", ".join(method_keys())
    parser.add_argument("--solver", default="dls", metavar="NAME", help=f"IK method ({names}; default dls)")
    if compare:
        parser.add_argument("--compare", default=None, metavar="A,B,...",
                            help=f"render several methods side by side (from: {names}; 'all' for every one)")
    parser.add_argument("--jacobian", choices=("analytic", "numeric"), default=None,
                        help="Jacobian of a plain 'jacobian' solver (default analytic)")
    add_solve_arguments(parser)
    parser.add_argument("--bare", action="store_true",
                        help="no posing aids (preferred angles, automatic poles, posture): the bare method")
    add_motion_arguments(parser)
    parser.add_argument("--size", default="1280x720", metavar="WxH", help="image size (default 1280x720)")
    parser.add_argument("--samples", type=int, default=None, metavar="N",
                        help="MSAA samples (0 = off; default 4 for pictures and videos up to 640x480, "
                             "else 0 for speed)")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_skeleton_argument(parser)
    add_target_arguments(parser, compare=True)
    parser.add_argument("--fps", type=float, default=None,
                        help="video frame rate (default 30; an animation's own)")
    parser.add_argument("--iterations-per-frame", type=int, default=1, metavar="K",
                        help="solver iterations per video frame (default 1)")
    parser.add_argument("--hold", type=float, default=1.0, metavar="SECONDS",
                        help="still frames of the result at the end (default 1 s)")
    parser.add_argument("--motion-fps", type=float, default=None,
                        help="frame rate of the motion when playing it (default: a BVH's own, else 120 as CMU)")
    parser.add_argument("--preset", default="superfast", help="libx264 preset for .mp4 (default superfast)")
    parser.add_argument("--crf", type=int, default=23, help="H.264 quality, 0-51, lower is better (default 23)")
    parser.add_argument("--grid", action="store_true", help="--compare panels in a grid (2 x 2 for four), not in a row")
    parser.add_argument("--quiet", action="store_true", help="no progress bar")
    parser.add_argument("--out", required=True, metavar="FILE.mp4|FILE.gif|DIR/", help="output video")


def methods_from_args(args, *, compare: bool = True):
    names = []
    if compare and getattr(args, "compare", None):
        text = args.compare.strip()
        names = method_keys() if text.lower() == "all" else [n for n in text.split(",") if n.strip()]
        if not names:
            raise UsageError("--compare needs solver names separated by commas")
    else:
        names = [args.solver]
    try:
        specs = [get_method(n, jacobian=args.jacobian) for n in names]
    except Exception as exc:
        raise UsageError(str(exc)) from None
    keys = [s.key for s in specs]
    if len(set(keys)) != len(keys):
        raise UsageError(f"--compare names a solver twice: {','.join(keys)}")
    if len(specs) > 8:
        raise UsageError("--compare takes at most 8 solvers")
    return specs


def check_target_args(args) -> bool:
    """True if a solve is asked for; UsageError for half a request."""
    if args.effector is None and args.target is None:
        if getattr(args, "compare", None):
            raise UsageError("--compare needs --effector and --target")
        return False
    if args.effector is None or args.target is None:
        raise UsageError("--effector and --target go together")
    if not all(math.isfinite(v) for v in args.target):
        raise UsageError(f"--target must be three finite numbers, not {args.target}")
    return True


def run(args: argparse.Namespace) -> int:
    size = parse_size(args.size)
    from ikpose.cli.anim_info import is_animation

    if args.fps is None and not is_animation(args.skeleton):
        args.fps = 30.0
    if args.fps is not None and not (math.isfinite(args.fps) and 0 < args.fps <= 240):
        raise UsageError(f"--fps must be in (0, 240], not {args.fps}")
    if args.iterations_per_frame < 1:
        raise UsageError(f"--iterations-per-frame must be >= 1, not {args.iterations_per_frame}")
    if not (math.isfinite(args.hold) and args.hold >= 0):
        raise UsageError(f"--hold must be >= 0 seconds, not {args.hold}")
    # MSAA costs ~25 ms a frame at 1280x720 on llvmpipe (render + resolve): a 300-frame 720p video
    # takes ~7 s without it and ~15 s with it on 2 cores, so by default it is on only for small videos
    samples = (4 if size[0] * size[1] <= AUTO_MSAA_PIXELS else 0) if args.samples is None else args.samples
    if not 0 <= samples <= 16:
        raise UsageError(f"--samples must be 0..16, not {samples}")
    solving = check_target_args(args)
    from ikpose.video.recorder import Format

    check_out(args.out, args=args, folder=True)  # its name and the inputs first: Format looks at the path
    fmt = Format.for_path(args.out)  # RecordError (exit 2) for an unknown suffix, before any work
    if fmt is not Format.PNG_SEQUENCE:
        check_out(args.out, args=args)
    if is_animation(args.skeleton):
        return _render_animation(args, size, samples, solving)
    loaded = load_inputs(args, whole_motion=not solving)
    if not solving and loaded.motion is None:
        raise UsageError("give --effector BONE --target X Y Z to render a solve, or --amc MOTION.amc (or a .bvh "
                         "skeleton) to play a motion")
    skel = loaded.skeleton
    quiet = args.quiet
    if solving:
        specs = methods_from_args(args)
        plan = plan_solve(skel, loaded.pose, None, None, specs, settings=solve_settings(args),
                          iterations_per_frame=args.iterations_per_frame, hold=args.hold, fps=args.fps,
                          task=task_of(args, skel, loaded.pose), aids=not args.bare)
        stats = render_solve(plan, args.out, size=size, samples=samples, preset=args.preset, crf=args.crf,
                             progress=not quiet, grid=args.grid)
        if not quiet:
            for t in plan.tracks:
                print(f"{t.method.key}: {t.reasons[-1]} after {t.iterations[-1]} iterations, error {t.errors[-1]:.4g}",
                      file=sys.stderr)
    else:
        motion_fps = args.motion_fps
        if motion_fps is None:
            frame_time = getattr(loaded.motion, "frame_time", 0.0)
            motion_fps = 1.0 / frame_time if frame_time else 120.0
        stats = render_motion(skel, loaded.motion, args.out, fps=args.fps, motion_fps=motion_fps,
                              start_frame=args.frame, size=size, samples=samples, preset=args.preset,
                              crf=args.crf, progress=not quiet)
    print(f"wrote {args.out}: {stats.frames} frames, {stats.width}x{stats.height} at {stats.fps:g} fps "
          f"({stats.frames / stats.fps:.2f} s of video) in {stats.seconds:.1f} s")
    return 0


def _render_animation(args: argparse.Namespace, size, samples: int, solving: bool) -> int:
    """``ikpose render ANIM.json``: bake it, then one video frame per animation frame."""
    if solving or args.amc is not None or args.frame is not None:
        raise UsageError("an animation file is rendered whole: --effector, --target, --amc and --frame do not apply")
    from ikpose.anim import bake, load_animation
    from ikpose.jobs.anim_export import render_baked

    anim = load_animation(args.skeleton)
    args.warnings = list(anim.warnings)
    baked = bake(anim)
    fps = anim.fps if args.fps is None else args.fps
    if fps > 240:
        raise UsageError(f"the animation's {anim.fps:g} fps is more than video takes (240): give --fps")
    if fps == anim.fps:
        stats = render_baked(baked, args.out, size=size, samples=samples, preset=args.preset, crf=args.crf,
                             progress=not args.quiet)
    else:
        stats = render_motion(anim.skeleton, baked.motion(str(args.skeleton)), args.out, fps=fps,
                              motion_fps=anim.fps, size=size, samples=samples, preset=args.preset, crf=args.crf,
                              progress=not args.quiet)
    print(f"wrote {args.out}: {stats.frames} frames, {stats.width}x{stats.height} at {stats.fps:g} fps "
          f"({stats.frames / stats.fps:.2f} s of video) in {stats.seconds:.1f} s")
    return 0

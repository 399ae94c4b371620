"""``ikpose screenshot``: one frame to a PNG, offscreen (EGL, no display).

The start pose (rest, or ``--amc`` / ``--frame``); with ``--effector`` and ``--target``, the
pose solved by ``--solver`` (to convergence), with the target marked.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from ikpose.cli.common import add_skeleton_argument, check_out, load_inputs, solve_settings
from ikpose.cli.render import add_target_arguments, check_target_args, methods_from_args, parse_size, task_of
from ikpose.errors import UsageError
from ikpose.formats.textio import atomic_write
from ikpose.jobs.clips import render_pose_image
from ikpose.jobs.solve_plan import plan_solve
from ikpose.render.frames import FrameRenderer


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_skeleton_argument(parser)
    add_target_arguments(parser, compare=False)
    parser.add_argument("--out", required=True, metavar="FILE.png", help="output picture (.png)")


def run(args: argparse.Namespace) -> int:
    size = parse_size(args.size)
    check_out(args.out, args=args)
    out = Path(args.out)
    if out.suffix.lower() != ".png":
        raise UsageError(f"--out must end in .png, not {args.out!r}")
    if not out.parent.is_dir():
        raise UsageError(f"--out: directory {str(out.parent)!r} does not exist")
    samples = 4 if args.samples is None else args.samples
    if not 0 <= samples <= 16:
        raise UsageError(f"--samples must be 0..16, not {samples}")
    solving = check_target_args(args)
    loaded = load_inputs(args, whole_motion=False)
    skel, pose = loaded.skeleton, loaded.pose
    title, lines, target, chain, effector = "", [], None, (), None
    if solving:
        spec = methods_from_args(args, compare=False)[0]
        plan = plan_solve(skel, pose, None, None, [spec], settings=solve_settings(args),
                          iterations_per_frame=max(1, args.max_iterations), hold=0,
                          task=task_of(args, skel, pose), aids=not args.bare)
        t = plan.tracks[0]
        pose, target, chain, effector = t.poses[-1], plan.target, plan.chain_bones(), args.effector
        title = spec.short
        lines = [f"{t.reasons[-1].replace('_', ' ')} after {t.iterations[-1]} iterations", f"error {t.errors[-1]:.3g}"]
    elif loaded.motion is not None:
        title, lines = Path(str(loaded.motion.path)).name, [f"frame {loaded.frame}"]
    fr = FrameRenderer(*size, samples=samples)
    try:
        img, _ = render_pose_image(skel, pose, size=size, effector=effector, target=target, chain=chain,
                                   title=title, lines=lines, renderer=fr)
    finally:
        fr.release()
    from PIL import Image

    atomic_write(out, lambda f: Image.fromarray(img).save(f, format="PNG"))  # WriteError: exit 2
    print(f"wrote {args.out}: {size[0]}x{size[1]}")
    return 0

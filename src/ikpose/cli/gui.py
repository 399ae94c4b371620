"""``ikpose gui``: the interactive posing app (also what ``ikpose`` with no arguments runs).
``ikpose gui ANIM.json`` opens an animation (its skeleton, base clip, keys and plants) on the
timeline; a motion (``--amc``, or a BVH's frames) becomes the base clip of a new animation."""

from __future__ import annotations

import argparse

from ikpose.cli.common import add_motion_arguments, add_skeleton_argument, check_out, load_inputs
from ikpose.errors import UsageError
from ikpose.formats.textio import parse_size


def _size(text: str) -> tuple[int, int]:
    try:
        return parse_size(text, what="window size", low=64, high=16384)
    except UsageError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def add_arguments(parser: argparse.ArgumentParser) -> None:
    add_skeleton_argument(parser, optional=True)
    add_motion_arguments(parser)
    parser.add_argument("--state-out", metavar="FILE", default=None,
                        help="write the app state as JSON to FILE (atomically) whenever it changes and on exit")
    parser.add_argument("--size", type=_size, default=(1280, 720), metavar="WxH", help="window size (default 1280x720)")
    parser.add_argument("--frames", type=int, default=None, metavar="N", help="quit after N frames (tests, benchmarks)")
    parser.add_argument("--headless", action="store_true",
                        help="no X server: glfw null platform + EGL (for benchmarks and tests)")
    parser.add_argument("--msaa", type=int, default=None, metavar="N",
                        help="multisample anti-aliasing samples for the 3D view (0: off; default 4 on a GPU, "
                        "off on software OpenGL such as llvmpipe, where it halves the frame rate)")
    parser.add_argument("--vsync", action="store_true", help="wait for vertical sync (default off)")
    from ikpose.solvers.methods import method_keys

    parser.add_argument("--solver", default="dls", metavar="METHOD",
                        help=f"start with this IK method: {', '.join(method_keys())} (default: dls)")
    parser.add_argument("--compare", action="store_true", help="start in compare mode")
    parser.add_argument("--task", metavar="FILE", default=None,
                        help="start with the handles of a task file (the Posing panel's Save; ikpose solve --task)")
    parser.add_argument("--bare", action="store_true",
                        help="start with the posing aids off (the bare methods, as in the solver comparison)")
    parser.add_argument("--screenshot", metavar="PNG", default=None, help="save the last frame as PNG (with --frames)")


def run(args: argparse.Namespace) -> int:
    check_out(args.state_out, "--state-out", args)
    check_out(args.screenshot, "--screenshot", args)
    from ikpose.cli.anim_info import is_animation

    anim = None
    if is_animation(args.skeleton):
        if args.amc is not None or args.frame is not None:
            raise UsageError("an animation file brings its own skeleton and base clip: --amc and --frame do not apply")
        from ikpose.anim import load_animation

        anim = load_animation(args.skeleton)
        args.warnings = list(anim.warnings)
    loaded = load_inputs(args) if anim is None else None
    if args.frames is not None and args.frames < 1:
        raise UsageError("--frames must be >= 1")
    from ikpose.app import commands as C
    from ikpose.errors import IkposeError
    from ikpose.solvers.methods import get_method

    try:
        args.solver = get_method(args.solver).key  # a method key, or a registry name such as 'jacobian'
    except IkposeError as exc:
        raise UsageError(str(exc)) from None
    try:
        from ikpose.app.gui.main import App, AppOptions
        from ikpose.errors import WindowError
    except ImportError as exc:  # pragma: no cover - missing GUI dependencies
        raise UsageError(f"the GUI needs moderngl, glfw and imgui-bundle: {exc}") from None
    from ikpose.app import timeline as T

    if anim is not None:
        state = C.new_state(anim.skeleton, None, skeleton_path=anim.skeleton_path or "", motion=anim.base,
                            motion_path=anim.base_path, frame=anim.first if anim.base is not None else None,
                            window=args.size, method=args.solver)
        T.start(state, anim, path=str(args.skeleton))
    else:
        state = C.new_state(loaded.skeleton, loaded.pose, skeleton_path=str(loaded.skeleton.path),
                            motion=loaded.motion, motion_path=args.amc, frame=loaded.frame, window=args.size,
                            method=args.solver)
        T.animate_motion(state)  # a motion is the base clip of a new animation
    if args.bare:
        C.set_aids(state, False)
    if args.task is not None:
        C.load_handles(state, args.task)  # a bad file or a bone the skeleton lacks: one line, exit 2
        state.history.clear()
    opts = AppOptions(size=args.size, state_out=args.state_out, frames=args.frames, headless=args.headless,
                      msaa=args.msaa, vsync=args.vsync, screenshot=args.screenshot)
    try:
        app = App(state, opts)
    except WindowError as exc:
        raise UsageError(str(exc)) from None
    if args.compare:
        C.compare_start(state)
    C.frame_all(state)
    return app.run()

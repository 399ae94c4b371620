#!/usr/bin/env python
"""Benchmark the real posing app: >= 600 frames at 1280x720 with the panels open while a
scripted drag moves the left hand's target in a circle (through the same commands the mouse
uses), on the glfw null platform + EGL (``--headless``, default) or a real X display.

Prints frame-time median / p95, solver ms per frame (median / p95 / max) and time to the
first frame (from process start, imports included). ``--json`` prints one JSON object.

    python scripts/bench.py gui [--quick] [-- --frames 600 [--msaa 4] [--solver dls]
        --compare --incremental --x11 --screenshot out.png]
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

T_PROCESS = time.perf_counter()

import numpy as np  # noqa: E402

from benchmarks import common  # noqa: E402


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=None, help="default 600 (60 with --quick)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--msaa", type=int, default=None, help="default: the app's (4 on a GPU, 0 on llvmpipe)")
    ap.add_argument("--solver", default="dls")
    ap.add_argument("--compare", action="store_true", help="compare mode (every solver side by side)")
    ap.add_argument("--runs", type=int, default=2, help="compare mode: number of solvers (2-4)")
    ap.add_argument("--overlay", action="store_true", help="compare mode as a ghost overlay")
    ap.add_argument("--incremental", action="store_true", help="one solver step per frame")
    ap.add_argument("--x11", action="store_true", help="use the real display ($DISPLAY) instead of the null platform")
    ap.add_argument("--screenshot", default=None, help="save the last frame as PNG")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the numbers as JSON to FILE")
    args = ap.parse_args(argv)
    args.frames = args.frames or (60 if args.quick else 600)

    from ikpose.app import commands as C
    from ikpose.app.gui.main import App, AppOptions
    from ikpose.app.state import Mode
    from ikpose.core.fk import forward_kinematics
    from ikpose.formats.loading import load_skeleton
    from ikpose.formats.resources import default_skeleton_path
    from ikpose.solvers.methods import method_keys

    w, h = (int(v) for v in args.size.split("x"))
    skel = load_skeleton(default_skeleton_path())
    state = C.new_state(skel, window=(w, h), method=args.solver)
    if args.incremental:
        state.mode = Mode.INCREMENTAL
    drag = {}

    def script(app, i):
        st = app.state
        if i == 1:
            C.frame_all(st)
            C.toggle_pin(st, "rfoot")
            C.toggle_pin(st, "lfoot")
            px, _ = C.bone_pixels(st)
            x, y = px[skel.index("lhand")]
            drag["c"] = (x, y)
            C.begin_drag(st, "lhand", x, y)
        elif i > 1 and st.drag is not None:
            cx, cy = drag["c"]
            a = 2 * math.pi * (i - 1) / 240.0
            r = 90.0
            C.move_drag(st, cx - r + r * math.cos(a), cy - r * math.sin(a))
            if i == args.frames - 2:
                C.end_drag(st)

    opts = AppOptions(size=(w, h), frames=args.frames, headless=not args.x11, msaa=args.msaa, script=script,
                      screenshot=args.screenshot)
    app = App(state, opts)
    if args.compare or args.overlay:
        keys = [args.solver] + [k for k in method_keys() if k != args.solver]
        C.compare_start(state, keys[:max(2, args.runs)])
        C.set_overlay(state, args.overlay)
    C.frame_all(state)
    t_init = time.perf_counter() - T_PROCESS
    app.run()
    ft = np.array(list(app.frame_times)[5:])  # skip warm-up frames (shader compile, font atlas)
    sm = np.array(list(app.solver_ms)[5:])
    first = (app.t_start - T_PROCESS) + (app.first_frame_s or 0.0)
    fk = forward_kinematics(skel, state.pose)
    out = {
        "frames": len(app.frame_times),
        "size": [w, h],
        "msaa": app.msaa,
        "solver": args.solver,
        "mode": state.mode.value,
        "compare": bool(args.compare or args.overlay),
        "platform": "x11" if args.x11 else "null+egl",
        "frame_ms_median": float(np.median(ft)),
        "frame_ms_p95": float(np.percentile(ft, 95)),
        "fps_median": float(1000.0 / np.median(ft)),
        "solver_ms_median": float(np.median(sm)),
        "solver_ms_p95": float(np.percentile(sm, 95)),
        "solver_ms_max": float(sm.max()),
        "time_to_first_frame_s": float(first),
        "startup_s": float(t_init),
        "final_error": state.stats.error,
        "hand_end": [float(v) for v in fk.ends[skel.index("lhand")]],
    }
    stream = sys.stdout
    print(f"{out['frames']} frames {w}x{h}, msaa {out['msaa']}, solver {args.solver}, mode {out['mode']}"
          f"{', compare' if out['compare'] else ''}, on {out['platform']}, a scripted drag with both feet pinned\n",
          file=stream)
    print(common.markdown(["what", "median", "p95", "max"], [
        ["frame time (ms)", out["frame_ms_median"], out["frame_ms_p95"], "-"],
        ["frames per second", out["fps_median"], "-", "-"],
        ["solver per frame (ms)", out["solver_ms_median"], out["solver_ms_p95"], out["solver_ms_max"]],
        ["first frame after process start (s)", out["time_to_first_frame_s"], "-", "-"]]), file=stream)
    if args.json:
        common.write_json(args.json, out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

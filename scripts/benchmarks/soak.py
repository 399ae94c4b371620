#!/usr/bin/env python
"""Soak test of the posing app: run the GUI for N frames with a scripted drag (the left hand
circling, pins on both feet, a new drag every 300 frames so undo steps pile up too) and print
its resident memory (RSS) over time, on the glfw null platform + EGL (``ikpose gui
--headless``) and under Xvfb (a real X window, software GL). RSS must be flat after warm-up.

Each platform runs in its own process (glfw picks its platform once per process). Prints one
table: frame, RSS in MB per platform; then the growth from the warm-up frame to the end.

    python scripts/bench.py soak [--quick] [-- --frames 3000 --every 250 --warmup 500 --platforms headless,xvfb]

(The app runs in child processes of this file, ``python scripts/benchmarks/soak.py --child``.)
"""

from __future__ import annotations

import argparse
import json
import math
import os
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def rss_mb() -> float:
    """This process's resident set size in MB (from /proc)."""
    with open("/proc/self/statm") as f:
        pages = int(f.read().split()[1])
    return pages * os.sysconf("SC_PAGE_SIZE") / 1e6


def child(frames: int, every: int, headless: bool, state_out: str | None) -> dict:
    """Run the app in this process; RSS samples every ``every`` frames."""
    from ikpose.app import commands as C
    from ikpose.app.gui.main import App, AppOptions
    from ikpose.formats.loading import load_skeleton
    from ikpose.formats.resources import default_skeleton_path

    skel = load_skeleton(default_skeleton_path())
    state = C.new_state(skel, window=(1280, 720))
    samples: list[tuple[int, float]] = []
    drag: dict = {}

    def script(app, i):
        st = app.state
        if i % every == 0:
            samples.append((i, rss_mb()))
        if i == 1:
            C.frame_all(st)
            C.toggle_pin(st, "rfoot")
            C.toggle_pin(st, "lfoot")
        if i >= 1 and (i - 1) % 300 == 0:  # a new drag: one more undo step
            if st.drag is not None:
                C.end_drag(st)
            px, _ = C.bone_pixels(st)
            x, y = px[skel.index("lhand")]
            drag["c"] = (x, y)
            C.begin_drag(st, "lhand", x, y)
        elif st.drag is not None:
            cx, cy = drag["c"]
            a = 2 * math.pi * i / 240.0
            C.move_drag(st, cx - 60 + 60 * math.cos(a), cy - 60 * math.sin(a))

    app = App(state, AppOptions(size=(1280, 720), frames=frames, headless=headless, script=script,
                                state_out=state_out))
    C.frame_all(state)
    app.run()
    return {"samples": samples, "frames": app.frame_count, "after_close_mb": rss_mb()}


def start_xvfb() -> tuple[subprocess.Popen, str]:
    """An Xvfb server on a free display; (process, DISPLAY)."""
    r, w = os.pipe()
    proc = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1280x720x24", "-nolisten", "tcp"],
                            pass_fds=(w,), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as f:
        number = f.readline().strip()
    if not number:
        proc.kill()
        raise RuntimeError("Xvfb did not start")
    return proc, f":{number}"


def run_platform(platform: str, args) -> dict:
    env = dict(os.environ)
    xvfb = None
    cmd = [sys.executable, __file__, "--child", "--frames", str(args.frames), "--every", str(args.every)]
    if platform == "headless":
        cmd.append("--headless")
    else:
        xvfb, env["DISPLAY"] = start_xvfb()
    try:
        with tempfile.TemporaryDirectory() as tmp:
            if args.state_out:
                cmd += ["--state-file", str(Path(tmp) / "state.json")]
            out = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=3600)
        if out.returncode != 0:
            raise RuntimeError(f"{platform}: exit {out.returncode}: {out.stderr[-2000:]}")
        return json.loads(out.stdout.strip().splitlines()[-1])
    finally:
        if xvfb is not None:
            xvfb.terminate()
            xvfb.wait(timeout=10)


def growth(samples, warmup: int) -> tuple[float, float]:
    """(MB gained from the first sample at or after ``warmup`` to the last, MB per 1000 frames)."""
    after = [(f, m) for f, m in samples if f >= warmup]
    if len(after) < 2:
        return math.nan, math.nan
    (f0, m0), (f1, m1) = after[0], after[-1]
    return m1 - m0, 1000.0 * (m1 - m0) / max(f1 - f0, 1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--frames", type=int, default=None, help="default 3000 (300 with --quick)")
    ap.add_argument("--every", type=int, default=None, help="sample RSS every N frames (default 250, 50 quick)")
    ap.add_argument("--warmup", type=int, default=None, help="growth is measured from this frame on (500, 100)")
    ap.add_argument("--quick", action="store_true", help="a short run on the null platform only")
    ap.add_argument("--platforms", default="headless,xvfb")
    ap.add_argument("--state-out", action="store_true", help="also write --state-out (as the GUI tests do)")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the numbers as JSON to FILE")
    ap.add_argument("--child", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--headless", action="store_true", help=argparse.SUPPRESS)
    ap.add_argument("--state-file", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    args.frames = args.frames or (300 if args.quick else 3000)
    args.every = args.every or (50 if args.quick else 250)
    args.warmup = args.warmup if args.warmup is not None else (100 if args.quick else 500)
    if args.quick:
        args.platforms = "headless"
    if args.child:
        print(json.dumps(child(args.frames, args.every, args.headless, args.state_file)))
        return 0
    platforms = [p.strip() for p in args.platforms.split(",") if p.strip()]
    results = {p: run_platform(p, args) for p in platforms}
    from benchmarks import common

    stream = sys.stdout
    frames = sorted({f for r in results.values() for f, _ in r["samples"]})
    rows = [[str(f)] + [dict(results[p]["samples"]).get(f) for p in platforms] for f in frames]
    print(common.markdown(["frame"] + [f"{p} RSS MB" for p in platforms], rows), file=stream)
    for p in platforms:
        total, per_k = growth(results[p]["samples"], args.warmup)
        last = results[p]["samples"][-1][0]
        print(f"\n{p}: {total:+.1f} MB from frame {args.warmup} to {last} ({per_k:+.2f} MB per 1000 frames); "
              f"{results[p]['after_close_mb']:.1f} MB after the window closed", file=stream)
    if args.json:
        common.write_json(args.json, {p: {**r, "growth_mb": growth(r["samples"], args.warmup)}
                                      for p, r in results.items()})
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

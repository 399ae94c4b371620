"""Benchmark ikpose.record: encode synthetic frames to MP4 and GIF and print frames/s.

    python scripts/bench.py record [--quick] [-- --frames 240 --preset veryfast]

Frames are 1280x720 and change every frame: a viewport-like scene (vertical
gradient background, a scrolling floor grid, moving filled shapes and a
"skeleton" polyline), plus, with ``--content noise``, a worst case where
every pixel changes (scrolling high-frequency texture).  The time measured
is wall clock from open_recorder() to the end of close(), i.e. including the
final flush, for frames generated up front (generation is not timed).
GIF is encoded from the same frames downscaled with ``size=`` (640x360 by
default).
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from benchmarks import common
from ikpose.video.recorder import DEFAULT_CRF, DEFAULT_PRESET, open_recorder

W, H = 1280, 720


def make_frames(n: int, content: str, distinct: int = 60) -> list[np.ndarray]:
    """``distinct`` different frames, cycled to ``n`` (the frames differ every step)."""
    yy, xx = np.mgrid[0:H, 0:W]
    frames = []
    if content == "noise":
        rng = np.random.default_rng(0)
        tex = rng.integers(0, 256, size=(H, W + 8 * distinct, 3), dtype=np.uint8)
        for k in range(distinct):
            frames.append(np.ascontiguousarray(tex[:, 8 * k : 8 * k + W]))
    else:
        bg = np.empty((H, W, 3), np.uint8)
        bg[..., 0] = 30 + (yy * 40 // H)
        bg[..., 1] = 35 + (yy * 50 // H)
        bg[..., 2] = 60 + (yy * 80 // H)
        for k in range(distinct):
            f = bg.copy()
            grid = (((xx + 7 * k) % 64) < 2) | (((yy + 3 * k) % 48) < 2)
            f[grid & (yy > H // 2)] = (90, 90, 100)
            x = int((k * 19) % (W - 120))
            f[300:420, x : x + 120] = (220, 60, 40)
            cx, cy = int(W / 2 + 400 * np.cos(k / 9)), int(H / 2 + 200 * np.sin(k / 7))
            f[(xx - cx) ** 2 + (yy - cy) ** 2 < 50**2] = (60, 200, 230)
            for j in range(12):  # a "skeleton": thick line segments
                px = int(W * 0.3 + 40 * j + 30 * np.sin(k / 5 + j))
                py = int(H * 0.2 + 35 * j)
                f[py : py + 30, px : px + 8] = (240, 240, 240)
            frames.append(f)
    return [frames[i % distinct] for i in range(n)]


def bench(path: str, frames: list[np.ndarray], fps: float, **kwargs) -> dict:
    t0 = time.perf_counter()
    with open_recorder(path, fps=fps, **kwargs) as rec:
        for f in frames:
            rec.write(f)
    dt = time.perf_counter() - t0
    size = os.path.getsize(path)
    return {
        "frames": len(frames),
        "seconds": round(dt, 3),
        "fps": round(len(frames) / dt, 1),
        "bytes": size,
        "size": list(rec.output_size),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=None, help="default 240 (24 with --quick)")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--preset", default=DEFAULT_PRESET)
    ap.add_argument("--crf", type=int, default=DEFAULT_CRF)
    ap.add_argument("--content", choices=["viewport", "noise"], default="viewport")
    ap.add_argument("--gif-size", default="640x360", help="WIDTHxHEIGHT for the GIF run")
    ap.add_argument("--skip-gif", action="store_true")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the numbers as JSON to FILE")
    args = ap.parse_args(argv)
    args.frames = args.frames or (24 if args.quick else 240)

    frames = make_frames(args.frames, args.content)
    gw, gh = (int(v) for v in args.gif_size.lower().split("x"))
    result: dict = {
        "cpu_count": os.cpu_count(),
        "content": args.content,
        "input_size": [W, H],
        "preset": args.preset,
        "crf": args.crf,
    }
    with tempfile.TemporaryDirectory(prefix="bench_record_") as tmp:
        result["mp4"] = bench(os.path.join(tmp, "b.mp4"), frames, args.fps, preset=args.preset, crf=args.crf)
        if not args.skip_gif:
            result["gif"] = bench(os.path.join(tmp, "b.gif"), frames, args.fps, size=(gw, gh))
    stream = sys.stdout
    print(f"{args.frames} frames of {W}x{H}, content {args.content}, open to close (the final flush included)\n",
          file=stream)
    rows = [[f"mp4 ({args.preset}, crf {args.crf})", result["mp4"]["fps"], result["mp4"]["bytes"] / 1e6]]
    if "gif" in result:
        rows.append([f"gif ({gw}x{gh})", result["gif"]["fps"], result["gif"]["bytes"] / 1e6])
    print(common.markdown(["format", "frames/s", "MB"], rows), file=stream)
    if args.json:
        common.write_json(args.json, result)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

#!/usr/bin/env python
"""Benchmark offscreen rendering (EGL): milliseconds per 1280x720 frame of the bundled
skeleton with markers, with and without MSAA, median over many frames.

    python scripts/bench.py render [--quick] [-- --frames 60 --size 1280x720]
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np

import ikpose
from benchmarks import common
from ikpose.formats.resources import default_skeleton_path
from ikpose.formats.textio import parse_size
from ikpose.render import OffscreenTarget, SkeletonRenderer, create_offscreen_context
from ikpose.render.camera import OrbitCamera, fit_camera
from ikpose.render.scene import draw_skeleton


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--frames", type=int, default=None, help="default 60 (6 with --quick)")
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--json", type=Path, default=None, metavar="FILE", help="write the numbers as JSON to FILE")
    args = ap.parse_args(argv)
    args.frames = args.frames or (6 if args.quick else 60)
    stream = sys.stdout
    w, h = parse_size(args.size)
    skel = ikpose.load_skeleton(default_skeleton_path())
    fk = ikpose.forward_kinematics(skel, skel.rest_pose())
    ctx = create_offscreen_context()
    renderer = SkeletonRenderer(ctx)
    cam = OrbitCamera(yaw=0.5, pitch=0.2)
    fit_camera(cam, skel, np.r_[fk.starts, fk.ends], w / h)
    targets = [(fk.ends[i] + 1.0, "target") for i in range(0, skel.n_bones, 3)]
    print(f"offscreen render, {w}x{h}, {skel.n_bones} bones + {len(targets)} markers, {ctx.info['GL_RENDERER']}\n",
          file=stream)
    rows, data = [], {"size": [w, h], "renderer": ctx.info["GL_RENDERER"]}
    for samples in (0, 4):
        target = OffscreenTarget(ctx, w, h, samples=samples)
        times = []
        for k in range(args.frames + 3):
            t0 = time.perf_counter()
            draw_skeleton(renderer, cam, skel, fk, (0, 0, w, h), effector="lhand", targets=targets,
                          framebuffer=target.fbo)
            target.read()
            if k >= 3:  # the first frames compile shaders
                times.append((time.perf_counter() - t0) * 1e3)
        med, p95 = statistics.median(times), float(np.percentile(times, 95))
        rows.append([f"MSAA {samples}", med, p95, len(times)])
        data[f"msaa_{samples}"] = {"median_ms": med, "p95_ms": p95, "frames": len(times)}
        target.release()
    renderer.release()
    ctx.release()
    print(common.markdown(["samples", "median ms a frame (with read-back)", "p95 ms", "frames"], rows), file=stream)
    if args.json:
        common.write_json(args.json, data)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

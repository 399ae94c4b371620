#!/usr/bin/env python3
"""Make the demonstration video (docs/demo.mp4) and its GIF excerpt (docs/demo.gif).

    python scripts/make_demo_video.py [--out-dir docs] [--size 1280x720] [--fps 30]

The four methods (CCD, the Jacobian pseudoinverse with the analytic and the numeric Jacobian,
damped least squares) side by side in a 2 x 2 grid, each labelled, reaching the same target
from the same start, one solver iteration at a time: every pose shown is an iterate of
``ikpose.jobs.solve_plan.plan_solve`` (the plan ``ikpose render --compare`` draws), eased
into the next one. The clock is the same for all four and runs on iterations: iteration k
is reached at ``T(k) = T_total * log(1 + k/c) / log(1 + K/c)`` (K the most iterations any
method needs), so the first steps, where the methods differ most, are slow enough to follow
and the long tail is quicker. A caption states the problem; the video holds at the start and
the end and closes on a card with each method's iterations, final error and time per solve
(the median of repeated solves). Then a short animated section: the four-pose walk cycle of
docs/animation/walk.json baked by ``ikpose.anim`` and played at its fps, twice round, with
smooth keys (monotone cubic) beside the same keys as steps (blocking). Rendered offscreen
(EGL) with ikpose's own renderer and recorder.
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

import ikpose
from ikpose.formats.resources import default_skeleton_path
from ikpose.jobs.clips import solve_panels
from ikpose.jobs.solve_plan import plan_solve
from ikpose.render.frames import FrameRenderer, clip_camera, panel_viewports, scene_points
from ikpose.video.recorder import open_recorder

ROOT = Path(__file__).resolve().parents[1]

METHODS = ("ccd", "jacobian-analytic", "jacobian-numeric", "dls")
EFFECTOR = "lhand"
#: the target: the rest pose's hand moved inwards, up and forward (raw units of the bundled skeleton)
OFFSET = (-6.0, 8.0, 8.0)
HOLD_START, MOVE, HOLD_END, CARD = 1.5, 8.0, 2.0, 4.5  # seconds
CLOCK_C = 3.0  # iterations: the clock's knee (see the module docstring)
GIF_SECONDS, GIF_FPS, GIF_WIDTH = (1.0, 7.5), 10, 640  # excerpt from the video's time range


def _font(size: int):
    from PIL import ImageFont

    try:
        return ImageFont.load_default(size=size)
    except TypeError:  # Pillow < 10.1
        return ImageFont.load_default()


def caption_height(h: int, n_lines: int) -> int:
    size = max(12, h // 40)
    return 2 * int((n_lines * size * 1.35 + size * 0.8) / 2)


def caption_bar(w: int, h: int, lines: list[str]) -> np.ndarray:
    """The problem, on a dark bar ``(caption_height, w, 3)`` under the panels."""
    from PIL import Image, ImageDraw

    size = max(12, h // 40)
    im = Image.new("RGB", (w, caption_height(h, len(lines))), (14, 15, 18))
    d = ImageDraw.Draw(im)
    f = _font(size)
    for i, line in enumerate(lines):
        tw = d.textlength(line, font=f)
        d.text(((w - tw) / 2, size * 0.4 + i * size * 1.35), line, font=f, fill=(235, 238, 242))
    return np.asarray(im)


def end_card(size, title: str, rows: list[list[str]], colours: list[tuple], note: str) -> np.ndarray:
    """A table of the results on a dark card."""
    from PIL import Image, ImageDraw

    w, h = size
    im = Image.new("RGB", (w, h), (18, 19, 22))
    d = ImageDraw.Draw(im)
    big, mid, small = _font(h // 18), _font(h // 28), _font(h // 40)
    d.text((w * 0.07, h * 0.1), title, font=big, fill=(245, 245, 245))
    head = ["method", "iterations", "final error", "time per solve", "result"]
    xs = [0.07, 0.37, 0.49, 0.71, 0.85]
    y = h * 0.3
    for x, t in zip(xs, head, strict=False):
        d.text((w * x, y), t, font=small, fill=(150, 156, 165))
    for row, col in zip(rows, colours, strict=False):
        y += h * 0.1
        d.rectangle([w * 0.05, y + 2, w * 0.05 + 6, y + h * 0.045], fill=col)
        for x, t in zip(xs, row, strict=False):
            d.text((w * x, y), t, font=mid, fill=(235, 238, 242))
    d.text((w * 0.07, h * 0.86), note, font=small, fill=(150, 156, 165))
    return np.asarray(im)


def clock(k_max: int):
    """Seconds into the movement at which iteration k is reached, and its inverse."""
    norm = math.log1p(k_max / CLOCK_C) if k_max > 0 else 1.0

    def t_of(k: float) -> float:
        return MOVE * math.log1p(k / CLOCK_C) / norm

    def k_of(t: float) -> float:
        return CLOCK_C * math.expm1(min(max(t, 0.0), MOVE) / MOVE * norm)

    return t_of, k_of


def eased(track, k: float):
    """The pose at fractional iteration ``k``: iterate floor(k) eased into the next one."""
    j = min(int(math.floor(k)), len(track.poses) - 1)
    u = k - j
    a = track.poses[j]
    if j + 1 >= len(track.poses) or u <= 0:
        return a, j
    b = track.poses[j + 1]
    s = u * u * (3 - 2 * u)  # smoothstep
    return ikpose.Pose(a.root_translation + s * (b.root_translation - a.root_translation),
                       a.dofs + s * (b.dofs - a.dofs)), j


def time_per_solve(skel, start, target, key, repeats: int = 25) -> float:
    """Median milliseconds of a whole solve (the same problem, warm)."""
    spec = ikpose.get_method(key)
    problem = ikpose.IKProblem.build(skel, [ikpose.Goal(EFFECTOR, tuple(target))], spec.settings())
    solver = ikpose.get_solver(spec.solver)
    solver.solve(problem, start)
    return float(np.median([solver.solve(problem, start).time_ms for _ in range(repeats)]))


def animation_section(rec, w: int, h: int, fps: float, loops: int = 2) -> int:
    """The walk cycle, smooth keys beside step keys, played ``loops`` times at the video's fps
    (the animation's own fps resampled: a video frame shows the animation frame at its time)."""
    from dataclasses import replace

    from ikpose.anim import bake, load_animation

    anim = load_animation(ROOT / "docs" / "animation" / "walk.json")
    stepped = replace(anim, keys=tuple(replace(k, interpolation="step") for k in anim.keys), warnings=())
    smooth, step = bake(anim).states, bake(stepped).states
    lines = ["Animation: four keyed poses of a walk (the first repeated to close the loop), baked by ikpose.anim "
             f"and played at {anim.fps:g} fps",
             "left: smooth keys (monotone cubic, auto-clamped: exact at keys, no overshoot, within the joint limits);"
             " right: the same keys as steps"]
    bar = caption_bar(w, h, lines)
    fr = FrameRenderer(w, h - bar.shape[0], samples=4)
    skel = anim.skeleton
    poses = [ikpose.Pose(q[-3:], q[:-3]) for q in smooth]
    pts = scene_points(skel, poses)
    vp = panel_viewports(fr.width, fr.height, 2)[0]
    cam = clip_camera(skel, pts, vp[2] / vp[3], yaw=0.9, pitch=0.12, margin=1.1)
    fr.set_grid(skel, pts)
    grid_y = float(pts[:, 1].min())
    keys = {k.frame for k in anim.keys}
    n = int(round(loops * (anim.n_frames - 1) / anim.fps * fps))
    from ikpose.render.frames import Panel

    for i in range(n):
        f = anim.first + int(round(i * anim.fps / fps)) % (anim.n_frames - 1)
        k = f - anim.first
        tag = "  (key)" if f in keys else ""
        panels = [Panel(skel, ikpose.Pose(smooth[k, -3:], smooth[k, :-3]), title="smooth keys",
                        lines=[f"frame {f} of {anim.last}{tag}"], accent=(120, 200, 140)),
                  Panel(skel, ikpose.Pose(step[k, -3:], step[k, :-3]), title="step keys (blocking)",
                        lines=[f"frame {f} of {anim.last}{tag}"], accent=(230, 170, 80))]
        rec.write(np.concatenate([fr.render(panels, cam, grid_y=grid_y), bar], axis=0))
    fr.release()
    return n


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out-dir", default=str(ROOT / "docs"))
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--fps", type=float, default=30.0)
    ap.add_argument("--crf", type=int, default=28)
    a = ap.parse_args()
    w, h = (int(v) for v in a.size.lower().split("x"))
    out = Path(a.out_dir)
    out.mkdir(parents=True, exist_ok=True)
    skel = ikpose.load_skeleton(default_skeleton_path())
    start = skel.rest_pose()
    fk0 = ikpose.forward_kinematics(skel, start)
    target = fk0.ends[skel.index(EFFECTOR)] + np.asarray(OFFSET)
    specs = [ikpose.get_method(k) for k in METHODS]
    plan = plan_solve(skel, start, EFFECTOR, target, specs, iterations_per_frame=1, hold=0)
    k_max = max(t.iterations[-1] for t in plan.tracks)
    t_of, k_of = clock(k_max)
    ms = {k: time_per_solve(skel, start, target, k) for k in METHODS}
    height = skel.height
    lines = [f"Reach: the left hand ({EFFECTOR}) to the amber target, {np.linalg.norm(OFFSET) / height:.0%} of the "
             "height away; chain: hand to the root (hips fixed); start: the rest pose; joint limits on",
             f"The same clock for all four: iteration k at T(k) = {MOVE:g} s x log(1 + k/{CLOCK_C:g}) / "
             f"log(1 + {k_max}/{CLOCK_C:g}); poses eased between iterations"]
    bar = caption_bar(w, h, lines)
    fr = FrameRenderer(w, h - bar.shape[0], samples=4)
    n_move = int(round((HOLD_START + MOVE + HOLD_END) * a.fps))
    n_card = int(round(CARD * a.fps))
    gif_frames = []
    t0 = time.perf_counter()
    rec = open_recorder(out / "demo.mp4", fps=a.fps, preset="slow", crf=a.crf)
    try:
        vp = panel_viewports(fr.width, fr.height, len(specs), grid=True)[0]
        poses = [p for t in plan.tracks for p in t.poses]
        pts = np.r_[scene_points(skel, poses), target[None]]
        cam = clip_camera(skel, pts, vp[2] / vp[3], yaw=-0.45, pitch=0.12, margin=1.05, lift=0.0)
        cam.pan(0.2 * vp[2], 0.07 * vp[3], vp[3])  # the figure right of centre and a little low, clear of the labels
        fr.set_grid(skel, pts)
        grid_y = float(fk0.ends[:, 1].min())
        gif_every = a.fps / GIF_FPS
        next_gif = GIF_SECONDS[0] * a.fps
        for f in range(n_move):
            k = k_of(f / a.fps - HOLD_START)
            panels = []
            for i, track in enumerate(plan.tracks):
                pose, j = eased(track, k)
                p = solve_panels(plan, j)[i]
                p.pose, p.fk = pose, None
                if j >= len(track.poses) - 1:
                    done = f"{track.reasons[-1].replace('_', ' ')} at iteration {track.iterations[-1]}"
                    p.lines = list(p.lines[:2]) + [done]
                panels.append(p)
            img = np.concatenate([fr.render(panels, cam, grid_y=grid_y, grid=True), bar], axis=0)
            rec.write(img)
            if GIF_SECONDS[0] * a.fps <= f <= GIF_SECONDS[1] * a.fps and f >= next_gif:
                gif_frames.append(img)
                next_gif += gif_every
        rows, colours = [], []
        for t in plan.tracks:
            err = f"{t.errors[-1]:.2g} ({100 * t.errors[-1] / height:.2g}%)"
            rows.append([t.method.short, str(t.iterations[-1]), err, f"{ms[t.method.key]:.2g} ms",
                         t.reasons[-1].replace("_", " ")])
            colours.append(t.method.colour)
        card = end_card((w, h), "Left hand to the target, from the rest pose", rows, colours,
                        f"error: distance to the target, raw units (% of the {height:.3g}-unit height); tolerance "
                        f"{plan.problem.tolerance:.2g}; time per solve: median of 25 solves on this machine")
        for _ in range(n_card):
            rec.write(card)
        n_anim = animation_section(rec, w, h, a.fps)
    except BaseException:
        rec.abort()
        raise
    rec.close()
    from PIL import Image

    gh = int(round(GIF_WIDTH * h / w / 2)) * 2
    small = [Image.fromarray(g).resize((GIF_WIDTH, gh), Image.LANCZOS) for g in gif_frames]
    pal = [im.quantize(colors=128, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE) for im in small]
    pal[0].save(out / "demo.gif", save_all=True, append_images=pal[1:], duration=int(1000 / GIF_FPS), loop=0,
                optimize=True)
    fr.release()
    for name in ("demo.mp4", "demo.gif"):
        print(f"{out / name}: {(out / name).stat().st_size / 1e6:.2f} MB", file=sys.stderr)
    print(f"{n_move + n_card + n_anim} frames in {time.perf_counter() - t0:.1f} s; iterations "
          + ", ".join(f"{t.method.key} {t.iterations[-1]}" for t in plan.tracks), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

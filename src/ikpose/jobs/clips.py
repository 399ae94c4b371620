"""Headless (offscreen, EGL) rendering of solves and motions to video or to a picture.

One job: turn "a skeleton, a start pose, a target and some IK methods" (or "a motion") into
frames, and hand them to :func:`ikpose.video.recorder.open_recorder`. Used by ``ikpose render``,
``ikpose screenshot``, the comparison report's picture strips and the GUI's recording
controller (for the method names and the solve planning).

A solve video (:func:`ikpose.jobs.solve_plan.plan_solve`, :func:`render_solve`):

* frame 0 shows the start pose; every following frame is one :meth:`Solver.step` call of
  ``iterations_per_frame`` iterations, continuing the same solve (``state=``), so the video
  shows the incremental movement toward the target;
* it runs until every method has stopped (converged, iteration cap, stalled, unreachable),
  then ``hold`` seconds of still frames (``round(hold * fps)`` frames) show the result.
  Frame count = ``1 + max_m ceil(iterations_m / K) + round(hold * fps)``;
* in compare mode each method has its own copy of the skeleton in its own panel (side by
  side), chasing the same target from the same start, labelled with its name, iteration
  count and error; a method that stopped early stays still while the others go on;
* the whole solve is planned first (it is cheap), so the camera is fixed for the whole clip
  and frames everything any panel ever shows (start pose, every intermediate pose, target),
  and the ground grid stays put.

Frames are taken at a fixed time step (frame k is at ``k / fps``), never by wall clock.
A text progress bar goes to stderr.

Methods are the catalogue's (:mod:`ikpose.solvers.methods`), the same keys as the GUI's.
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import IkposeError
from ikpose.jobs.progress import Progress
from ikpose.jobs.solve_plan import SolvePlan
from ikpose.render.frames import FrameRenderer, Panel, clip_camera, panel_viewports, scene_points
from ikpose.solvers.methods import method_colour
from ikpose.video.recorder import MAX_VIDEO_FRAMES


def _fmt_err(err: float, height: float) -> str:
    rel = 100.0 * err / height if height > 0 else float("nan")
    if rel >= 0.1:
        return f"error {err:.3g} ({rel:.1f}% of height)"
    return f"error {err:.2g} ({rel:.2g}% of height)"


def solve_panels(plan: SolvePlan, k: int) -> list[Panel]:
    """The panels of video frame ``k`` of a solve plan (one per method)."""
    skel = plan.skeleton
    chain = plan.chain_bones()
    height = plan.problem.height
    targets = [(plan.target, "target")] + [(np.asarray(g.target), "pin") for g in plan.problem.terms
                                           if getattr(g, "pinned", False) and hasattr(g, "target")]
    out = []
    for i, t in enumerate(plan.tracks):
        j = t.at(k)
        reason = t.reasons[j]
        state = "solving..." if reason == "running" else reason.replace("_", " ")
        lines = [f"iteration {t.iterations[j]}", _fmt_err(t.errors[j], height), state]
        out.append(Panel(skel, t.poses[j], plan.effector, chain, plan.pins, targets, t.method.short, lines,
                         method_colour(t.method.key, i)))
    return out


def _camera_for_plan(plan: SolvePlan, width: int, height: int, *, grid: bool = False, **kw):
    vp = panel_viewports(width, height, len(plan.tracks), grid=grid)[0]
    poses = [p for t in plan.tracks for p in t.poses]
    pts = np.r_[scene_points(plan.skeleton, poses), plan.target[None]]
    return clip_camera(plan.skeleton, pts, vp[2] / vp[3], **kw), pts


# ------------------------------------------------------------------------- clips


@dataclass
class RenderStats:
    """What a render did: ``frames`` written, ``seconds`` wall time, ``path``, the fixed
    ``camera`` and the panel ``viewports`` (GL convention) -- for pixel checks."""

    path: str
    frames: int
    seconds: float
    width: int
    height: int
    fps: float
    camera: object = None
    viewports: list = field(default_factory=list)
    plan: object = None


def _record_frames(out, fps, size, n_frames, frame_at: Callable[[int], np.ndarray], *, preset: str,
                   crf: int, progress: bool, label: str) -> tuple[int, bool]:
    """Write frames 0..n-1 from ``frame_at`` to a recorder; the file is finished even on
    Ctrl+C or SIGTERM (KeyboardInterrupt is re-raised after the file is closed)."""
    from ikpose.video.recorder import open_recorder

    bar = Progress(n_frames, label, enabled=progress)
    rec = open_recorder(out, fps=fps, preset=preset, crf=crf)
    written = 0
    try:
        with sigterm_as_interrupt():
            for k in range(n_frames):
                rec.write(frame_at(k))
                written += 1
                bar.update(written)
    except KeyboardInterrupt:
        bar.finish(f"{label}: interrupted after {written} frames; finishing {out}")
        rec.close()
        raise
    except BaseException:
        rec.abort()
        raise
    rec.close()
    bar.finish()
    return written, False


@contextlib.contextmanager
def sigterm_as_interrupt():
    """While inside, SIGTERM (``kill``, a service manager, a closing terminal session) raises
    KeyboardInterrupt like Ctrl+C does, so a render finishes a valid file instead of dying
    with its temporary file. Only in the main thread (where Python runs signal handlers)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return

    def interrupt(signum, frame):
        raise KeyboardInterrupt(f"signal {signum}")

    old = signal.signal(signal.SIGTERM, interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, old)


def render_solve(plan: SolvePlan, out, *, size=(1280, 720), samples: int = 4, preset: str = "superfast",
                 crf: int = 23, progress: bool = True, renderer: FrameRenderer | None = None,
                 style=None, grid: bool = False) -> RenderStats:
    """Render a :class:`SolvePlan` to ``out`` (.mp4, .gif or a directory of PNGs).
    ``style``: a :class:`~ikpose.render.scene.SceneStyle` (default the GUI's); ``grid``: the
    methods' panels in a grid (2 x 2 for four) instead of side by side."""
    w, h = size
    t0 = time.perf_counter()
    fr = renderer or FrameRenderer(w, h, samples=samples, style=style)
    try:
        cam, pts = _camera_for_plan(plan, w, h, grid=grid)
        fr.set_grid(plan.skeleton, pts)
        grid_y = float(scene_points(plan.skeleton, [plan.tracks[0].poses[0]])[:, 1].min())
        vps = panel_viewports(w, h, len(plan.tracks), grid=grid)

        last: dict = {}

        def frame_at(k: int) -> np.ndarray:
            key = tuple(t.at(k) for t in plan.tracks)
            if last.get("key") != key:  # hold frames and finished solves repeat the previous image
                last["key"], last["img"] = key, fr.render(solve_panels(plan, k), cam, grid_y=grid_y, grid=grid)
            return last["img"]

        written, _ = _record_frames(out, plan.fps, size, plan.n_frames, frame_at, preset=preset, crf=crf,
                                    progress=progress, label="render")
    finally:
        if renderer is None:
            fr.release()
    return RenderStats(str(out), written, time.perf_counter() - t0, w, h, plan.fps, cam, vps, plan)


def motion_frame_indices(n_motion_frames: int, motion_fps: float, fps: float, start: int = 0) -> np.ndarray:
    """Motion frame index of each video frame: video frame k shows the motion at time k/fps
    (nearest motion frame), from motion index ``start`` to the last frame."""
    if n_motion_frames <= 0:
        return np.zeros(0, dtype=np.int64)
    duration = (n_motion_frames - 1 - start) / float(motion_fps)
    n = int(math.floor(duration * fps + 1e-9)) + 1
    idx = start + np.floor(np.arange(n) * motion_fps / fps + 0.5).astype(np.int64)
    return np.minimum(idx, n_motion_frames - 1)


def render_motion(skel: Skeleton, motion, out, *, fps: float = 30.0, motion_fps: float = 120.0,
                  start_frame: int | None = None, size=(1280, 720), samples: int = 4, preset: str = "superfast",
                  crf: int = 23, progress: bool = True) -> RenderStats:
    """Play ``motion`` (an :class:`~ikpose.amc.Motion`) to video at ``fps``, sampling it at
    ``motion_fps`` (CMU files are 120 Hz). The camera frames the whole motion; when the root
    travels farther than the body is tall (a walk, a run) it frames the body instead and
    follows the root across the floor, so the figure stays large."""
    if not (math.isfinite(motion_fps) and motion_fps > 0):
        raise IkposeError(f"motion fps must be positive, not {motion_fps}")
    n_m = len(motion)
    if n_m == 0:
        raise IkposeError(f"{motion.path}: the motion has no frames")
    s = 0 if start_frame is None else int(start_frame) - int(motion.frame_numbers[0])
    if not 0 <= s < n_m:
        raise IkposeError(f"{motion.path}: no frame {start_frame}; frames run "
                          f"{motion.frame_numbers[0]}..{motion.frame_numbers[-1]}")
    n_video = (n_m - 1 - s) / float(motion_fps) * fps + 1
    if not n_video <= MAX_VIDEO_FRAMES:  # refused before the frames' indices or poses are made
        raise IkposeError(f"{motion.path}: {n_m - s} motion frames at {motion_fps:g} fps make a video of "
                          f"{n_video:.3g} frames at {fps:g} fps; the limit is {MAX_VIDEO_FRAMES}")
    idx = motion_frame_indices(n_m, motion_fps, fps, s)
    w, h = size
    t0 = time.perf_counter()
    fk_all = forward_kinematics(skel, motion.poses[idx] if len(idx) > 1 else motion.poses[idx[0]])
    ends = np.asarray(fk_all.ends).reshape(len(idx), -1, 3)
    starts = np.asarray(fk_all.starts).reshape(len(idx), -1, 3)
    pts = np.concatenate([ends.reshape(-1, 3), starts[:, 0]])
    fr = FrameRenderer(w, h, samples=samples)
    root_path = starts[:, 0]  # (F, 3)
    travel = float(np.max(np.ptp(root_path[:, [0, 2]], axis=0)))
    body = float(np.max(np.ptp(ends, axis=1)))
    follow = travel > body
    try:
        if follow:  # frame every pose as if the root stood still at its first position
            local = (ends - root_path[:, None, :]).reshape(-1, 3) + root_path[0]
            cam = clip_camera(skel, local, w / h)
        else:
            cam = clip_camera(skel, pts, w / h)
        base = np.array(cam.target, dtype=float)
        fr.set_grid(skel, pts)
        grid_y = float(ends[..., 1].min())
        name = getattr(motion, "path", "") or "motion"
        import os

        name = os.path.basename(str(name))

        def frame_at(k: int) -> np.ndarray:
            j = int(idx[k])
            pose = motion.poses[j]
            panel = Panel(skel, pose, title=name,
                          lines=[f"frame {int(motion.frame_numbers[j])}  ({j + 1}/{n_m})", f"t = {k / fps:.2f} s"])
            view = cam
            if follow:
                view = cam.copy()
                shift = root_path[k] - root_path[0]
                view.target = base + np.array([shift[0], 0.0, shift[2]])
            return fr.render([panel], view, grid_y=grid_y)

        written, _ = _record_frames(out, fps, size, len(idx), frame_at, preset=preset, crf=crf,
                                    progress=progress, label="render")
    finally:
        fr.release()
    return RenderStats(str(out), written, time.perf_counter() - t0, w, h, fps, cam, [(0, 0, w, h)])


def render_pose_image(skel: Skeleton, pose: Pose, *, size=(1280, 720), effector: str | None = None,
                      target=None, chain=(), title: str = "", lines=(), samples: int = 4,
                      renderer: FrameRenderer | None = None, extra_points=None):
    """One picture ``(h, w, 3)`` uint8 of ``pose`` (with the effector, chain and target
    marked if given) and the camera used."""
    w, h = size
    fr = renderer or FrameRenderer(w, h, samples=samples)
    try:
        fk = forward_kinematics(skel, pose)
        pts = np.r_[fk.ends, fk.starts[:1]]
        targets = []
        if target is not None:
            target = np.asarray(target, float).reshape(3)
            pts = np.r_[pts, target[None]]
            targets = [(target, "target")]
        if extra_points is not None:
            pts = np.r_[pts, np.asarray(extra_points, float).reshape(-1, 3)]
        cam = clip_camera(skel, pts, w / h)
        fr.set_grid(skel, pts)
        panel = Panel(skel, pose, effector, chain, (), targets, title, tuple(lines), fk=fk)
        img = fr.render([panel], cam, grid_y=float(fk.ends[:, 1].min()))
    finally:
        if renderer is None:
            fr.release()
    return img, cam

"""Headless (offscreen, EGL) rendering of solves and motions to video or to a picture.

One job: turn "a skeleton, a start pose, a target and some IK methods" (or "a motion") into
frames, and hand them to :func:`ikpose.record.open_recorder`. Used by ``ikpose render``,
``ikpose screenshot``, the comparison report's picture strips and the GUI's recording
controller (for the method names and the solve planning).

A solve video (:func:`plan_solve`, :func:`render_solve`):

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

Method names (:func:`method_spec`): every name in the solver registry
(:data:`ikpose.solvers.SOLVERS`: ``ccd``, ``jacobian``, ``dls``, ...) plus the Jacobian
variants ``jacobian-analytic`` and ``jacobian-numeric`` (the ``jacobian`` solver with
``IKSettings.jacobian`` set) -- the same keys as the GUI's method list.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass, field, replace
from typing import Callable, Sequence

import numpy as np

from .errors import IkposeError
from .fk import forward_kinematics
from .skeleton import Pose, Skeleton

__all__ = [
    "MethodSpec", "method_spec", "method_keys", "SolveTrack", "SolvePlan", "plan_solve", "FrameRenderer",
    "Panel", "solve_panels", "render_solve", "render_motion", "render_pose_image", "motion_frame_indices",
    "Progress", "RenderStats", "METHOD_COLORS", "clip_camera",
]


# --------------------------------------------------------------------------- methods


@dataclass(frozen=True)
class MethodSpec:
    """A solver choice: ``key`` as typed (``jacobian-numeric``), ``label`` for pictures,
    ``solver`` registry name, ``overrides`` IKSettings fields set for it."""

    key: str
    label: str
    solver: str
    overrides: tuple = ()

    def settings(self, base=None):
        from .solvers import IKSettings

        s = base if base is not None else IKSettings()
        return replace(s, **dict(self.overrides)) if self.overrides else s


_LABELS = {"ccd": "CCD", "dls": "DLS (damped least squares)", "jacobian": "Jacobian pseudoinverse"}


def method_spec(name: str, *, jacobian: str | None = None) -> MethodSpec:
    """The :class:`MethodSpec` for ``name``: a registry name, or ``jacobian-analytic`` /
    ``jacobian-numeric``. ``jacobian`` (``analytic``/``numeric``) picks the Jacobian of a
    plain ``jacobian``. Unknown names raise :class:`IkposeError` listing the choices."""
    from .solvers import SOLVERS

    key = name.strip().lower()
    if key.startswith("jacobian-") and "jacobian" in SOLVERS:
        kind = key.split("-", 1)[1]
        if kind not in ("analytic", "numeric"):
            raise IkposeError(f"unknown solver {name!r}; choose from {', '.join(method_keys())}")
        return MethodSpec(key, f"Jacobian pinv ({kind})", "jacobian", (("jacobian", kind),))
    if key not in SOLVERS:
        raise IkposeError(f"unknown solver {name!r}; choose from {', '.join(method_keys())}")
    if key == "jacobian":
        kind = jacobian or "analytic"
        if kind not in ("analytic", "numeric"):
            raise IkposeError(f"--jacobian must be analytic or numeric, not {jacobian!r}")
        return MethodSpec(f"jacobian-{kind}", f"Jacobian pinv ({kind})", "jacobian", (("jacobian", kind),))
    label = _LABELS.get(key, key.upper() if len(key) <= 4 else key.replace("_", " ").title())
    if key == "dls":
        label = "DLS"
    return MethodSpec(key, label, key)


def method_keys() -> list[str]:
    """Every method name: the registry in order, ``jacobian`` expanded into its two variants."""
    from .solvers import SOLVERS

    out: list[str] = []
    for n in SOLVERS:
        out += ["jacobian-analytic", "jacobian-numeric"] if n == "jacobian" else [n]
    return out


#: accent colour (RGB 0-255) per method key, for labels and plots; others cycle PALETTE
METHOD_COLORS = {
    "ccd": (235, 110, 70),
    "jacobian-analytic": (80, 160, 245),
    "jacobian-numeric": (150, 110, 235),
    "dls": (90, 200, 120),
}
PALETTE = [(235, 190, 60), (220, 90, 160), (70, 200, 200), (180, 180, 180)]


def method_color(key: str, index: int = 0) -> tuple[int, int, int]:
    return METHOD_COLORS.get(key, PALETTE[index % len(PALETTE)])


# ------------------------------------------------------------------------- planning


@dataclass
class SolveTrack:
    """One method's solve, frame by frame: ``poses[k]`` is shown at frame k (0 = start);
    ``iterations[k]`` total iterations done by then, ``errors[k]`` max goal distance,
    ``reasons[k]`` the stop reason (``running`` while it goes on). ``final`` is the last
    :class:`~ikpose.solvers.SolveResult`."""

    method: MethodSpec
    poses: list
    iterations: list
    errors: list
    reasons: list
    final: object
    step_ms: float = 0.0

    def at(self, k: int) -> int:
        """Index into the lists for video frame k (a stopped method holds its last pose)."""
        return min(int(k), len(self.poses) - 1)


@dataclass
class SolvePlan:
    """Everything a solve video shows, computed before any frame is drawn."""

    skeleton: Skeleton
    effector: str
    target: np.ndarray
    tracks: list
    problem: object  # the first method's IKProblem (goals and chain are the same for all)
    iterations_per_frame: int
    solve_frames: int  # frames 0..solve_frames-1 show the movement
    hold_frames: int
    fps: float
    pins: tuple = ()

    @property
    def n_frames(self) -> int:
        return self.solve_frames + self.hold_frames

    def chain_bones(self) -> list[int]:
        """Bones whose dofs the solve moves (for colouring), the effector excluded."""
        skel = self.skeleton
        active = set(int(skel.layout.bone[d]) for d in np.asarray(self.problem.active))
        e = skel.index(self.effector)
        return [int(b) for b in skel.chain(e) if int(b) in active and int(b) != e]


def _goals(skel: Skeleton, pose: Pose, effector: str, target, pins: Sequence[str]):
    from .solvers import Goal, pin

    goals = [Goal(effector, tuple(float(v) for v in np.asarray(target, float).reshape(3)))]
    goals += [pin(skel, pose, b) for b in pins]
    return goals


def plan_solve(skel: Skeleton, start: Pose, effector: str, target, methods: Sequence[MethodSpec], *,
               settings=None, iterations_per_frame: int = 1, hold: float = 1.0, fps: float = 30.0,
               pins: Sequence[str] = (), max_frames: int | None = None) -> SolvePlan:
    """Run every method from ``start`` toward ``target`` with ``step(iterations=K)`` per frame
    until each has stopped; return the frame-by-frame plan. ``max_frames`` caps the solve
    part (then the clip ends mid-solve). Bad input raises IkposeError (IKInputError)."""
    from .solvers import IKProblem, get_solver

    k = int(iterations_per_frame)
    if k < 1:
        raise IkposeError(f"iterations per frame must be >= 1, not {iterations_per_frame}")
    if not (math.isfinite(hold) and hold >= 0):
        raise IkposeError(f"hold must be >= 0 seconds, not {hold}")
    if not methods:
        raise IkposeError("no solver to render")
    skel.index(effector)
    for b in pins:
        skel.index(b)
    goals = _goals(skel, start, effector, target, pins)
    tracks, first_problem = [], None
    for m in methods:
        problem = IKProblem.build(skel, goals, m.settings(settings))
        first_problem = first_problem or problem
        solver = get_solver(m.solver)
        q0 = problem.distances(problem.state(start))
        poses = [problem.pose(problem.state(start))]
        iters, errs = [0], [float(q0.max())]
        res = None
        reasons = ["converged" if errs[0] <= problem.tolerance else "running"]
        t_ms = 0.0
        while reasons[-1] == "running":
            if max_frames is not None and len(poses) >= max_frames:
                break
            res = solver.step(problem, poses[-1], iterations=k, state=res.state if res is not None else None)
            t_ms += res.time_ms
            poses.append(res.pose)
            iters.append(int(res.state.total_iterations) if res.state is not None else iters[-1] + res.iterations)
            errs.append(float(res.error))
            reasons.append(getattr(res.reason, "value", str(res.reason)))
        tracks.append(SolveTrack(m, poses, iters, errs, reasons, res, t_ms))
    solve_frames = max(len(t.poses) for t in tracks)
    return SolvePlan(skel, effector, np.asarray(target, float).reshape(3), tracks, first_problem, k,
                     solve_frames, int(round(hold * fps)), float(fps), tuple(pins))


# ------------------------------------------------------------------------- drawing


@dataclass
class Panel:
    """One viewport's content: a posed skeleton with its roles, targets and label lines.
    ``title`` is drawn large, ``lines`` below it; ``accent`` colours the title bar."""

    skel: Skeleton
    pose: Pose
    effector: str | None = None
    chain: Sequence = ()
    pinned: Sequence = ()
    targets: Sequence = ()
    title: str = ""
    lines: Sequence[str] = ()
    accent: tuple = (200, 200, 200)
    fk: object = None

    def positions(self):
        if self.fk is None:
            self.fk = forward_kinematics(self.skel, self.pose)
        return self.fk


class _FixedGrid:
    """Wraps a SkeletonRenderer so every draw uses one grid spacing / centre / extent: the
    renderer otherwise derives them from the drawn points, and a moving pose would make the
    grid jump between frames."""

    def __init__(self, renderer, spacing: float, centre, extent: float):
        self._r = renderer
        self._kw = {"grid_spacing": spacing, "grid_centre": np.asarray(centre, float), "grid_extent": extent}

    def draw(self, *args, **kwargs):
        for k, v in self._kw.items():
            kwargs.setdefault(k, v)
        return self._r.draw(*args, **kwargs)


def _nice(x: float) -> float:
    if not x > 0:
        return 1.0
    e = math.floor(math.log10(x))
    f = x / 10 ** e
    return (1 if f < 1.5 else 2 if f < 3.5 else 5 if f < 7.5 else 10) * 10 ** e


class FrameRenderer:
    """One offscreen EGL context, render target and :class:`SkeletonRenderer`, reused for
    every frame of a clip. ``samples``: MSAA samples (0 = off; 4 is smoother and costs
    about 25 ms more per 1280x720 frame on llvmpipe)."""

    def __init__(self, width: int, height: int, *, samples: int = 4, ctx=None, style=None):
        from .render import OffscreenTarget, SkeletonRenderer, create_offscreen_context
        from .render.scene import DEFAULT_STYLE

        self.style = style if style is not None else DEFAULT_STYLE

        if width < 16 or height < 16 or width > 8192 or height > 8192:
            raise IkposeError(f"image size must be between 16x16 and 8192x8192, not {width}x{height}")
        self.width, self.height = int(width), int(height)
        self._own_ctx = ctx is None
        try:
            self.ctx = ctx if ctx is not None else create_offscreen_context()
        except Exception as exc:  # RenderError
            raise IkposeError(str(exc)) from exc
        self.target = OffscreenTarget(self.ctx, self.width, self.height, samples=samples)
        self.renderer = SkeletonRenderer(self.ctx)
        self._grid = None
        self._font_cache: dict = {}

    def set_grid(self, skel: Skeleton, points) -> None:
        """Fix the ground grid for a clip from every point it will show ``(n, 3)``."""
        from .render.scene import skeleton_size

        pts = np.asarray(points, float).reshape(-1, 3)
        size = max(float(np.linalg.norm(np.ptp(pts, axis=0))), skeleton_size(skel))
        spacing = _nice(size / 10.0)
        mid = (pts.min(0) + pts.max(0)) / 2.0
        centre = np.round(mid[[0, 2]] / (5 * spacing)) * 5 * spacing
        self._grid = _FixedGrid(self.renderer, spacing, centre, max(2.5 * size, 10 * spacing))

    def render(self, panels: Sequence[Panel], camera, *, grid_y: float | None = None, gap: int = 2,
               labels: bool = True) -> np.ndarray:
        """Draw ``panels`` side by side with one ``camera`` (each panel gets the same view)
        and return the frame ``(height, width, 3)`` uint8, labels drawn on."""
        from .render.scene import draw_skeleton, split_viewports

        n = len(panels)
        vps = split_viewports(self.width, self.height, n, gap=gap if n > 1 else 0)
        fbo = self.target.fbo
        fbo.use()
        if n > 1:
            fbo.clear(0.05, 0.05, 0.06, 1.0, depth=1.0)
        r = self._grid if self._grid is not None else self.renderer
        for p, vp in zip(panels, vps):
            draw_skeleton(r, camera, p.skel, p.positions(), vp, effector=p.effector, chain=p.chain,
                          pinned=p.pinned, targets=p.targets, grid_y=grid_y, framebuffer=fbo,
                          show_axes=(p is panels[0]), style=self.style)
        img = self.target.read()
        if labels:
            self.draw_labels(img, panels, vps)
        return img

    # ---- text
    def font(self, size: int):
        from PIL import ImageFont

        f = self._font_cache.get(size)
        if f is None:
            try:
                f = ImageFont.load_default(size=size)
            except TypeError:  # Pillow < 10.1: a fixed bitmap font
                f = ImageFont.load_default()
            self._font_cache[size] = f
        return f

    def _text_mask(self, text: str, size: int) -> np.ndarray:
        """Coverage mask ``(h, w)`` float32 in [0, 1] of ``text`` (cached: labels repeat)."""
        key = (text, size)
        m = self._font_cache.get(key)
        if m is None:
            from PIL import Image, ImageDraw

            f = self.font(size)
            bb = f.getbbox(text or " ")
            w, h = max(1, bb[2] + 2), max(1, int(size * 1.25))
            im = Image.new("L", (w, h), 0)
            ImageDraw.Draw(im).text((0, 0), text, font=f, fill=255)
            m = np.asarray(im, dtype=np.float32) / 255.0
            if len(self._font_cache) > 4096:
                self._font_cache.clear()
            self._font_cache[key] = m
        return m

    def draw_labels(self, img: np.ndarray, panels: Sequence[Panel], vps) -> None:
        """Title + lines in a darkened box at each panel's top-left (in place). One text
        size for all panels: the largest at which every panel's widest line fits."""
        H = img.shape[0]
        key = ("label_sizes", H, tuple(int(v[2]) for v in vps))
        # sizes only ever shrink within a clip (same frame size and panels): no jumping text
        s_title, s_line = self._font_cache.get(key, (max(11, int(round(H / 26))), max(10, int(round(H / 36)))))
        pad = max(4, max(10, int(round(H / 36))) // 2)

        def masks_at(p, st, sl):
            m = [(self._text_mask(p.title, st), (255, 255, 255), st)] if p.title else []
            return m + [(self._text_mask(t, sl), (215, 220, 228), sl) for t in p.lines]

        for _ in range(3):  # shrink until the widest line of every panel fits its panel
            f = 1.0
            for p, (x, y, w, h) in zip(panels, vps):
                if p.title or p.lines:
                    widest = max(m.shape[1] for m, _, _ in masks_at(p, s_title, s_line))
                    f = min(f, (w - 3 * pad - 6) / max(widest, 1))
            if f >= 1.0 or s_line <= 9:
                break
            s_title, s_line = max(9, int(s_title * f)), max(9, int(s_line * f))
        self._font_cache[key] = (s_title, s_line)
        for p, (x, y, w, h) in zip(panels, vps):
            if not p.title and not p.lines:
                continue
            top = H - (y + h)
            masks = masks_at(p, s_title, s_line)
            bw = max(m.shape[1] for m, _, _ in masks) + 2 * pad + 6
            bh = sum(int(sz * 1.22) for _, _, sz in masks) + 2 * pad
            x0, y0 = x + pad, top + pad
            x1, y1 = min(x0 + bw, x + w), min(y0 + bh, top + h)
            if x1 <= x0 or y1 <= y0:
                continue
            box = img[y0:y1, x0:x1].astype(np.float32) * 0.35 + 8.0
            box[:, :4] = p.accent
            ty = pad - 2
            for m, col, sz in masks:
                tx = pad + 6
                hh = min(m.shape[0], box.shape[0] - ty)
                ww = min(m.shape[1], box.shape[1] - tx)
                if hh > 0 and ww > 0:
                    a = m[:hh, :ww, None]
                    reg = box[ty:ty + hh, tx:tx + ww]
                    box[ty:ty + hh, tx:tx + ww] = reg * (1.0 - a) + np.asarray(col, np.float32) * a
                ty += int(sz * 1.22)
            img[y0:y1, x0:x1] = box.clip(0, 255).astype(np.uint8)

    def release(self) -> None:
        for obj in (self.renderer, self.target):
            try:
                obj.release()
            except Exception:
                pass
        if self._own_ctx:
            try:
                self.ctx.release()
            except Exception:
                pass


def clip_camera(skel: Skeleton, points, aspect: float, *, yaw: float = 0.5, pitch: float = 0.22,
                margin: float = 1.12, lift: float = 0.06):
    """An :class:`~ikpose.app.camera.OrbitCamera` framing ``points (n, 3)`` for ``aspect``,
    from a three-quarter view (``yaw``, ``pitch`` radians). The view is raised by ``lift``
    of its height so the picture sits a little low, clear of the labels at the top."""
    from .app.camera import OrbitCamera
    from .render.scene import fit_camera

    cam = OrbitCamera(yaw=yaw, pitch=pitch)
    fit_camera(cam, skel, np.asarray(points, float).reshape(-1, 3), aspect, margin=margin)
    half_h = cam.distance * math.tan(cam.fov_y / 2.0)
    cam.target = cam.target + cam.up() * (2.0 * lift * half_h)
    return cam


def _points(skel, poses) -> np.ndarray:
    out = []
    for p in poses:
        fk = forward_kinematics(skel, p)
        out.append(fk.ends)
        out.append(fk.starts[:1])
    return np.concatenate(out)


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
    targets = [(plan.target, "target")] + [(np.asarray(g.target), "pin") for g in plan.problem.goals[1:]]
    out = []
    for i, t in enumerate(plan.tracks):
        j = t.at(k)
        reason = t.reasons[j]
        state = "solving..." if reason == "running" else reason.replace("_", " ")
        lines = [f"iteration {t.iterations[j]}", _fmt_err(t.errors[j], height), state]
        out.append(Panel(skel, t.poses[j], plan.effector, chain, plan.pins, targets, t.method.label, lines,
                         method_color(t.method.key, i)))
    return out


def _camera_for_plan(plan: SolvePlan, width: int, height: int, **kw):
    from .render.scene import split_viewports

    n = len(plan.tracks)
    vp = split_viewports(width, height, n, gap=2 if n > 1 else 0)[0]
    poses = [p for t in plan.tracks for p in t.poses]
    pts = np.r_[_points(plan.skeleton, poses), plan.target[None]]
    return clip_camera(plan.skeleton, pts, vp[2] / vp[3], **kw), pts


# ------------------------------------------------------------------------- progress


class Progress:
    """A one-line text progress bar on ``stream`` (stderr), redrawn at most 10 times a
    second on a terminal; on a pipe / file, a line at every 25%."""

    def __init__(self, total: int, label: str = "render", stream=None, width: int = 30, enabled: bool = True,
                 unit: str = "frames"):
        self.unit = unit
        self.total = max(int(total), 1)
        self.label = label
        self.stream = stream if stream is not None else sys.stderr
        self.width = width
        self.enabled = enabled
        self.tty = bool(getattr(self.stream, "isatty", lambda: False)())
        self._last = 0.0
        self._quarter = -1
        self.t0 = time.perf_counter()

    def update(self, done: int) -> None:
        if not self.enabled:
            return
        frac = min(max(done / self.total, 0.0), 1.0)
        now = time.perf_counter()
        if self.tty:
            if now - self._last < 0.1 and done < self.total:
                return
            self._last = now
            fill = int(round(frac * self.width))
            bar = "#" * fill + "-" * (self.width - fill)
            el = now - self.t0
            rate = done / el if el > 0 else 0.0
            self.stream.write(f"\r{self.label} [{bar}] {100 * frac:5.1f}%  {done}/{self.total} {self.unit}  {rate:5.1f}/s")
            self.stream.flush()
        else:
            q = int(frac * 4)
            if q > self._quarter:
                self._quarter = q
                self.stream.write(f"{self.label}: {done}/{self.total} {self.unit} ({100 * frac:.0f}%)\n")
                self.stream.flush()

    def finish(self, message: str = "") -> None:
        if not self.enabled:
            return
        if self.tty:
            self.stream.write("\n")
        if message:
            self.stream.write(message + "\n")
        self.stream.flush()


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
    interrupted: bool = False

    @property
    def render_fps(self) -> float:
        return self.frames / self.seconds if self.seconds > 0 else float("inf")


def _record_frames(out, fps, size, n_frames, frame_at: Callable[[int], np.ndarray], *, preset: str,
                   crf: int, progress: bool, label: str) -> tuple[int, bool]:
    """Write frames 0..n-1 from ``frame_at`` to a recorder; the file is finished even on
    Ctrl+C (KeyboardInterrupt is re-raised after the file is closed)."""
    from .record import open_recorder

    bar = Progress(n_frames, label, enabled=progress)
    rec = open_recorder(out, fps=fps, preset=preset, crf=crf)
    written = 0
    try:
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


def render_solve(plan: SolvePlan, out, *, size=(1280, 720), samples: int = 4, preset: str = "superfast",
                 crf: int = 23, progress: bool = True, renderer: FrameRenderer | None = None,
                 style=None) -> RenderStats:
    """Render a :class:`SolvePlan` to ``out`` (.mp4, .gif or a directory of PNGs).
    ``style``: a :class:`~ikpose.render.scene.SceneStyle` (default the GUI's)."""
    w, h = size
    t0 = time.perf_counter()
    fr = renderer or FrameRenderer(w, h, samples=samples, style=style)
    try:
        cam, pts = _camera_for_plan(plan, w, h)
        fr.set_grid(plan.skeleton, pts)
        grid_y = float(_points(plan.skeleton, [plan.tracks[0].poses[0]])[:, 1].min())
        from .render.scene import split_viewports

        n = len(plan.tracks)
        vps = split_viewports(w, h, n, gap=2 if n > 1 else 0)

        last: dict = {}

        def frame_at(k: int) -> np.ndarray:
            key = tuple(t.at(k) for t in plan.tracks)
            if last.get("key") != key:  # hold frames and finished solves repeat the previous image
                last["key"], last["img"] = key, fr.render(solve_panels(plan, k), cam, grid_y=grid_y)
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

"""Offscreen frames of posed skeletons with text labels: the pictures of ``ikpose render``,
``ikpose screenshot`` and the comparison report (EGL, no window).

:class:`FrameRenderer` owns one offscreen context, render target and
:class:`~ikpose.render.skeleton_renderer.SkeletonRenderer`, reused for every frame of a clip;
:class:`Panel` is one viewport's content; :func:`clip_camera` frames a set of points.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import IkposeError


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
        from ikpose.render import OffscreenTarget, SkeletonRenderer, create_offscreen_context
        from ikpose.render.scene import DEFAULT_STYLE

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
        pts = np.asarray(points, float).reshape(-1, 3)
        size = max(float(np.linalg.norm(np.ptp(pts, axis=0))), skel.height)
        spacing = _nice(size / 10.0)
        mid = (pts.min(0) + pts.max(0)) / 2.0
        centre = np.round(mid[[0, 2]] / (5 * spacing)) * 5 * spacing
        self._grid = _FixedGrid(self.renderer, spacing, centre, max(2.5 * size, 10 * spacing))

    def render(self, panels: Sequence[Panel], camera, *, grid_y: float | None = None, gap: int = 2,
               labels: bool = True, grid: bool = False) -> np.ndarray:
        """Draw ``panels`` side by side (``grid``: in a grid, 2 x 2 for four, see
        :func:`panel_viewports`) with one ``camera`` (each panel gets the same view) and return
        the frame ``(height, width, 3)`` uint8, labels drawn on."""
        from ikpose.render.scene import draw_skeleton

        n = len(panels)
        vps = panel_viewports(self.width, self.height, n, gap=gap, grid=grid)
        fbo = self.target.fbo
        fbo.use()
        if n > 1:
            fbo.clear(0.05, 0.05, 0.06, 1.0, depth=1.0)
        r = self._grid if self._grid is not None else self.renderer
        for p, vp in zip(panels, vps, strict=False):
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
            for p, (_x, _y, w, _h) in zip(panels, vps, strict=False):
                if p.title or p.lines:
                    widest = max(m.shape[1] for m, _, _ in masks_at(p, s_title, s_line))
                    f = min(f, (w - 3 * pad - 6) / max(widest, 1))
            if f >= 1.0 or s_line <= 9:
                break
            s_title, s_line = max(9, int(s_title * f)), max(9, int(s_line * f))
        self._font_cache[key] = (s_title, s_line)
        for p, (x, y, w, h) in zip(panels, vps, strict=False):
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


def panel_viewports(width: int, height: int, n: int, *, gap: int = 2, grid: bool = False) -> list[tuple]:
    """Viewports ``(x, y, w, h)`` (GL convention, origin bottom-left) of ``n`` panels: side by
    side, or with ``grid`` in ``ceil(sqrt(n))`` columns filled row by row from the top (2 x 2
    for four), ``gap`` pixels between them."""
    from ikpose.render.scene import split_viewports

    if not grid or n <= 2:
        return split_viewports(width, height, n, gap=gap if n > 1 else 0)
    cols = int(math.ceil(math.sqrt(n)))
    rows = int(math.ceil(n / cols))
    xs = split_viewports(width, 1, cols, gap=gap)
    ys = split_viewports(height, 1, rows, gap=gap)  # bottom to top
    out = []
    for k in range(n):
        r, c = divmod(k, cols)
        y = ys[rows - 1 - r]
        out.append((xs[c][0], y[0], xs[c][2], y[2]))
    return out


def clip_camera(skel: Skeleton, points, aspect: float, *, yaw: float = 0.5, pitch: float = 0.22,
                margin: float = 1.12, lift: float = 0.06):
    """An :class:`~ikpose.app.camera.OrbitCamera` framing ``points (n, 3)`` for ``aspect``,
    from a three-quarter view (``yaw``, ``pitch`` radians). The view is raised by ``lift``
    of its height so the picture sits a little low, clear of the labels at the top."""
    from ikpose.render.camera import OrbitCamera, fit_camera

    cam = OrbitCamera(yaw=yaw, pitch=pitch)
    fit_camera(cam, skel, np.asarray(points, float).reshape(-1, 3), aspect, margin=margin)
    half_h = cam.distance * math.tan(cam.fov_y / 2.0)
    cam.target = cam.target + cam.up() * (2.0 * lift * half_h)
    return cam


def scene_points(skel: Skeleton, poses) -> np.ndarray:
    """Every bone end and the root position of each pose, ``(n, 3)``: what a camera frames."""
    out = []
    for p in poses:
        fk = forward_kinematics(skel, p)
        out.append(fk.ends)
        out.append(fk.starts[:1])
    return np.concatenate(out)



"""Offscreen GL context (EGL, no display needed) and an MSAA render target."""

from __future__ import annotations

import moderngl
import numpy as np

from ikpose.errors import RenderError


def create_offscreen_context(require: int = 330) -> moderngl.Context:
    """Standalone EGL context (works headless, e.g. Mesa llvmpipe); raises RenderError."""
    try:
        return moderngl.create_context(standalone=True, backend="egl", require=require)
    except Exception as exc:  # moderngl raises plain Exception subclasses
        raise RenderError(f"cannot create an EGL OpenGL {require / 100:.1f} context: {exc}") from exc


class OffscreenTarget:
    """Colour + depth framebuffer of ``width`` x ``height``.

    Drawing goes to ``fbo`` (multisampled when ``samples`` > 0 and supported, else
    plain); :meth:`read` resolves it into ``resolved`` and returns the pixels.
    """

    def __init__(self, ctx: moderngl.Context, width: int, height: int, samples: int = 4):
        self.ctx = ctx
        max_samples = int(getattr(ctx, "max_samples", 0) or 0)
        self.samples = int(min(samples, max_samples)) if samples > 0 else 0
        if self.samples == 1:
            self.samples = 0
        self.fbo = self.resolved = None
        self._objects: list = []
        self._build(int(width), int(height))

    def _build(self, width: int, height: int) -> None:
        if width <= 0 or height <= 0:
            raise ValueError(f"bad target size {width}x{height}")
        self.width, self.height = width, height
        ctx = self.ctx
        color = ctx.renderbuffer((width, height), 4)
        depth = ctx.depth_renderbuffer((width, height))
        self.resolved = ctx.framebuffer(color, depth)
        self._objects = [color, depth, self.resolved]
        self.fbo = self.resolved
        if self.samples:
            try:
                # a multisample texture resolves ~5x faster than a renderbuffer on llvmpipe
                mc = ctx.texture((width, height), 4, samples=self.samples)
                md = ctx.depth_renderbuffer((width, height), samples=self.samples)
                self.fbo = ctx.framebuffer(mc, md)
                self._objects += [mc, md, self.fbo]
            except Exception:  # MSAA unsupported: draw straight into the plain buffer
                self.samples = 0
                self.fbo = self.resolved

    @property
    def size(self) -> tuple[int, int]:
        return self.width, self.height

    def use(self) -> None:
        """Bind for drawing (viewport = whole target)."""
        self.fbo.use()
        self.ctx.viewport = (0, 0, self.width, self.height)

    def resolve(self) -> moderngl.Framebuffer:
        """Resolve MSAA into ``resolved`` (no-op without MSAA) and return it."""
        if self.fbo is not self.resolved:
            self.ctx.copy_framebuffer(self.resolved, self.fbo)
        return self.resolved

    def read(self) -> np.ndarray:
        """Pixels (height, width, 3) uint8, row 0 = top of the image."""
        fb = self.resolve()
        raw = fb.read(viewport=(0, 0, self.width, self.height), components=3, alignment=1)
        img = np.frombuffer(raw, dtype=np.uint8).reshape(self.height, self.width, 3)
        return img[::-1].copy()

    def resize(self, width: int, height: int) -> None:
        if (int(width), int(height)) == (self.width, self.height):
            return
        self._release_objects()
        self._build(int(width), int(height))

    def _release_objects(self) -> None:
        for obj in reversed(self._objects):
            obj.release()
        self._objects = []

    def release(self) -> None:
        self._release_objects()
        self.fbo = self.resolved = None

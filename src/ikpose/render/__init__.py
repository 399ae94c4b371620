"""OpenGL rendering with moderngl (no glfw or imgui here).

``create_offscreen_context`` / ``OffscreenTarget`` render without a window;
``SkeletonRenderer`` draws bones, joints, markers, a ground grid and an axes
indicator into whichever framebuffer is bound (a window's or an offscreen one).

The names are loaded on first use, so the pure numpy parts (``ikpose.render.meshes``)
import without moderngl.
"""

from __future__ import annotations

from ikpose.lazy import lazy_exports

_EXPORTS = {
    "OffscreenTarget": "ikpose.render.context",
    "RenderError": "ikpose.render.context",
    "create_offscreen_context": "ikpose.render.context",
    "SkeletonRenderer": "ikpose.render.skeleton_renderer",
    "default_bone_radii": "ikpose.render.meshes",
}

__all__ = list(_EXPORTS)


__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS, globals())

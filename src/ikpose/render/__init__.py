"""OpenGL rendering with moderngl (no glfw or imgui here).

``create_offscreen_context`` / ``OffscreenTarget`` render without a window;
``SkeletonRenderer`` draws bones, joints, markers, a ground grid and an axes
indicator into whichever framebuffer is bound (a window's or an offscreen one).
"""

from ikpose.render.context import OffscreenTarget, RenderError, create_offscreen_context
from ikpose.render.skeleton_renderer import SkeletonRenderer, default_bone_radii

__all__ = ["OffscreenTarget", "RenderError", "SkeletonRenderer", "create_offscreen_context", "default_bone_radii"]

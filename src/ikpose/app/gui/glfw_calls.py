"""Small glfw helpers of the window: calls whose failure is reported in one line (not as
pyGLFW's warning), the reason glfw gave, and the key names :mod:`ikpose.app.input` uses."""

from __future__ import annotations

import glfw  # after imgui_bundle (imported by ikpose.app.gui)


def quiet_glfw(call, *args):
    """``call(*args)`` with pyGLFW's own warnings off (a failure becomes one clear error line,
    not a GLFWError warning printed before it); the reason stays for :func:`glfw_reason`."""
    previous = glfw.ERROR_REPORTING
    glfw.ERROR_REPORTING = "ignore"
    try:
        return call(*args)
    finally:
        glfw.ERROR_REPORTING = previous


def glfw_reason(default: str) -> str:
    """The description of glfw's last error (``X11: Failed to open display``), or ``default``."""
    try:
        _code, text = glfw.get_error()
    except (AttributeError, TypeError, ValueError):
        return default
    text = text.decode(errors="replace") if isinstance(text, bytes) else str(text or "")
    return text.strip() or default


def glfw_key_names() -> dict[int, str]:
    """glfw key code -> the names :mod:`ikpose.app.input` understands."""
    names = {getattr(glfw, f"KEY_{c.upper()}"): c for c in "zysofpmcrgnix"}
    names.update({glfw.KEY_1: "1", glfw.KEY_3: "3", glfw.KEY_7: "7", glfw.KEY_KP_1: "kp1", glfw.KEY_KP_3: "kp3",
                  glfw.KEY_KP_7: "kp7", glfw.KEY_TAB: "tab", glfw.KEY_ESCAPE: "escape", glfw.KEY_F1: "f1",
                  glfw.KEY_DELETE: "delete",
                  glfw.KEY_LEFT_BRACKET: "[", glfw.KEY_RIGHT_BRACKET: "]", glfw.KEY_BACKSLASH: "\\",
                  glfw.KEY_SPACE: "space", glfw.KEY_LEFT: "left", glfw.KEY_RIGHT: "right", glfw.KEY_UP: "up",
                  glfw.KEY_DOWN: "down"})
    return names

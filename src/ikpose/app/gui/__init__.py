"""The GUI: glfw + imgui on top of the GL-free model in :mod:`ikpose.app`.

``imgui_bundle`` is imported here, before any module of this package imports ``glfw``:
it points pyGLFW at the libglfw it bundles (two different glfw libraries in one process
hand the C++ backend a window pointer from the wrong one).
"""

import imgui_bundle  # noqa: F401

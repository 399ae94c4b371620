"""The core imports no GL, window or GUI module (DESIGN.md): checked with those blocked."""

import subprocess
import sys

from conftest import SRC

CORE = ["ikpose", "ikpose.rotations", "ikpose.asf", "ikpose.amc", "ikpose.skeleton", "ikpose.fk",
        "ikpose.bvh", "ikpose.solvers", "ikpose.app.camera", "ikpose.app.picking", "ikpose.render.viewgeom",
        "ikpose.render.meshes", "ikpose.record", "ikpose.offline", "ikpose.cli"]


def test_core_imports_with_gl_blocked():
    code = f"""
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('moderngl', 'glfw', 'imgui_bundle', 'OpenGL'):
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
sys.path.insert(0, {str(SRC)!r})
import importlib
for m in {CORE!r}:
    importlib.import_module(m)
print('ok')
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr

"""The layering of docs/ARCHITECTURE.md, checked by import-linter (contracts in .importlinter):
imports point down the layers only, no import cycles, and nothing below the GUI imports a
window or GUI library (nothing below render imports GL)."""

import shutil
import subprocess
import sys
from pathlib import Path

from conftest import ROOT


def test_import_contracts_hold():
    exe = shutil.which("lint-imports") or str(Path(sys.executable).parent / "lint-imports")
    p = subprocess.run([exe, "--no-cache"], capture_output=True, text=True,
                       cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stdout[-4000:] + p.stderr[-2000:]


def test_core_formats_solvers_import_with_gl_blocked():
    """The public face and the layers under render import with every GL/window module
    blocked (what import-linter checks statically, checked once at run time)."""
    code = """
import sys
class Block:
    def find_spec(self, name, path=None, target=None):
        if name.split('.')[0] in ('moderngl', 'glfw', 'imgui_bundle', 'OpenGL', 'glcontext'):
            raise ImportError('blocked: ' + name)
sys.meta_path.insert(0, Block())
import ikpose, importlib
for m in ('ikpose.core.fk', 'ikpose.formats.loading', 'ikpose.formats.bvh_parse', 'ikpose.formats.bvh_fk',
          'ikpose.solvers', 'ikpose.video.recorder',
          'ikpose.app.commands', 'ikpose.app.solving', 'ikpose.app.statefile', 'ikpose.cli.main'):
    importlib.import_module(m)
for name in ikpose.__all__:
    getattr(ikpose, name)
print('ok')
"""
    p = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert p.returncode == 0 and p.stdout.strip() == "ok", p.stderr

"""The GUI: a skeleton too big to compute with is refused into the banner (the app
keeps its skeleton), and the headless app's memory stays flat frame after frame."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from conftest import SRC, need_gl
from ikpose.errors import IkposeError
from test_asf import GOOD


def test_loading_a_skeleton_with_1e308_bones_is_refused_into_the_banner(st, tmp_path):
    from ikpose.app.files import load_skeleton_file

    huge = tmp_path / "huge.asf"
    huge.write_text(GOOD.replace("length 2", "length 1e308").replace("length 3", "length 1e308"))
    before = st.skeleton
    with pytest.raises(IkposeError, match="out of range") as err:
        load_skeleton_file(st, huge)
    assert st.skeleton is before and str(huge) in str(err.value)


def test_headless_memory_is_flat_during_a_long_drag(tmp_path):
    """The glfw null platform's swap does not wait for the frame; without a glFinish each frame
    Mesa kept every frame's commands (+0.6 MB a frame). `scripts/bench.py soak` measures it at length."""
    need_gl()
    code = """
import math, os
from ikpose.app import commands as C
from ikpose.app.gui.main import App, AppOptions
from ikpose.formats.loading import load_skeleton
from ikpose.formats.resources import default_skeleton_path
def rss():
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 1e6
skel = load_skeleton(default_skeleton_path())
state = C.new_state(skel, window=(1280, 720))
seen = {}
def hook(app, i):
    st = app.state
    if i == 1:
        px, _ = C.bone_pixels(st)
        seen["c"] = px[skel.index("lhand")]
        C.begin_drag(st, "lhand", *seen["c"])
    elif i > 1:
        x, y = seen["c"]
        C.move_drag(st, x - 40 + 40 * math.cos(i / 20), y - 40 * math.sin(i / 20))
    if i in (60, 299):
        seen[i] = rss()
app = App(state, AppOptions(size=(1280, 720), headless=True, frames=300, msaa=0, script=hook))
C.frame_all(state)
app.run()
print("RSS", seen[60], seen[299])
"""
    env = dict(os.environ, PYTHONPATH=str(SRC))
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-2000:]
    _, early, late = next(line for line in r.stdout.splitlines() if line.startswith("RSS")).split()
    assert float(late) - float(early) < 25.0, (early, late)  # before the fix: +356 MB over these frames

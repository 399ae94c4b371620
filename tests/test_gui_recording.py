"""Recording from the real app (glfw null platform + EGL, no X): Record / Stop, "solve and
record", closing the window mid-recording, and a bad path reported in the window."""

from __future__ import annotations

import os
import subprocess
import sys

import imageio.v3 as iio
import numpy as np

from conftest import SRC


def run_app_script(tmp_path, script: str, frames: int, *extra: str) -> subprocess.CompletedProcess:
    """Run the app headless for ``frames`` frames with ``script(app, frame)`` as its hook."""
    code = f"""
import sys
sys.argv = ["ikpose"]
from ikpose.app import commands as C
from ikpose.app.gui.main import App, AppOptions
from ikpose.formats.resources import default_skeleton_path
from ikpose.formats.loading import load_skeleton
skel = load_skeleton(default_skeleton_path())
state = C.new_state(skel, window=(1000, 560))
{script}
app = App(state, AppOptions(size=(1000, 560), headless=True, frames={frames}, msaa=0, script=hook))
C.frame_all(state)
raise SystemExit(app.run())
"""
    env = dict(os.environ, PYTHONPATH=str(SRC))
    return subprocess.run([sys.executable, "-c", code, *extra], cwd=tmp_path, env=env, capture_output=True,
                          text=True, timeout=180)


def test_solve_and_record_writes_one_video_frame_per_iteration(tmp_path):
    out = tmp_path / "solve.mp4"
    script = f"""
import numpy as np
def hook(app, frame):
    st = app.state
    if frame == 1:
        C.select(st, "lhand")
        C.set_target(st, "lhand", C.end_position(st, "lhand") + np.array([-4.0, -12.0, 6.0]))
        st.solve_pending = False  # nothing solved yet: the recording shows the whole solve
        from ikpose.app.gui.panels.record import solve_and_record
        p = app.ui
        p.rec_path, p.rec_fps, p.rec_ipf, p.rec_hold = {str(out)!r}, 10, 1, 0.5
        solve_and_record(app.ui, st)
    if frame > 1 and not app.rec.active and not getattr(app, "_done", False):
        app._done = True
        print("FRAMES", app.rec.last_frames, "ITER", st.stats.iterations, "ERR", st.stats.error, flush=True)
"""
    r = run_app_script(tmp_path, script, 80)
    assert r.returncode == 0, r.stderr[-2000:]
    line = next(l for l in r.stdout.splitlines() if l.startswith("FRAMES"))
    _, n_frames, _, iters, _, err = line.split()
    frames = np.stack(list(iio.imiter(out)))
    # start frame + one frame per solver iteration + 0.5 s hold at 10 fps
    assert len(frames) == int(n_frames) == 1 + int(iters) + 5
    assert float(err) < 0.05
    from ikpose.app.gui.widgets import panel_widths

    lw, rw = panel_widths(1000)
    assert frames.shape[2] == 1000 - lw - rw  # the 3D view between the side panels
    diffs = [np.abs(frames[k + 1].astype(int) - frames[k]).mean() for k in range(len(frames) - 1)]
    assert max(diffs[: int(iters)]) > 0.5  # the character moves while solving
    assert max(diffs[-4:]) < 0.5  # and holds still at the end


def test_record_then_close_window_mid_recording_leaves_valid_file(tmp_path):
    out = tmp_path / "live.mp4"
    script = f"""
def hook(app, frame):
    if frame == 2:
        from ikpose.app.gui.panels.record import toggle_record
        app.ui.rec_path = {str(out)!r}
        toggle_record(app.ui, app.state)
        assert app.rec.active, app.rec.error
    if frame == 10:
        C.set_view(app.state, "left")
"""
    r = run_app_script(tmp_path, script, 30)  # the app quits at frame 30, still recording
    assert r.returncode == 0, r.stderr[-2000:]
    frames = np.stack(list(iio.imiter(out)))
    assert len(frames) == 28  # frames 2..29
    assert np.abs(frames[-1].astype(int) - frames[0]).mean() > 1.0  # the view changed


def test_bad_record_path_is_reported_and_app_keeps_running(tmp_path):
    script = f"""
def hook(app, frame):
    if frame == 2:
        from ikpose.app.gui.panels.record import toggle_record
        app.ui.rec_path = {str(tmp_path / "no" / "such" / "dir" / "x.mp4")!r}
        toggle_record(app.ui, app.state)
    if frame == 5:
        print("ACTIVE", app.rec.active, "MSG", [m.text for m in app.state.messages if m.kind == "error"], flush=True)
"""
    r = run_app_script(tmp_path, script, 8)
    assert r.returncode == 0, r.stderr[-2000:]
    line = next(l for l in r.stdout.splitlines() if l.startswith("ACTIVE"))
    assert line.startswith("ACTIVE False") and "recording" in line and "x.mp4" in line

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
        C.set_target(st, "lhand", C.end_position(st, "lhand") + np.array([-5.0, -6.0, 4.0]))  # the arm reaches it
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
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("FRAMES"))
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
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("ACTIVE"))
    assert line.startswith("ACTIVE False") and "recording" in line and "x.mp4" in line


def test_solve_and_record_after_a_drag_plays_the_solve_from_where_the_drag_started(tmp_path):
    """Outside compare mode "solve and record" recorded identical frames of the
    solved pose. It plays the solve from the drag's first pose: the frames differ from each
    other, the first shows the start pose and the last the solved pose (pixels of the view)."""
    out = tmp_path / "frames"
    script = f"""
import numpy as np
from PIL import Image
def grab(app):
    if getattr(app, "_grab", None):
        Image.fromarray(app._record_frame()).save(app._grab)
        app._grab = None
def hook(app, frame):
    st = app.state
    if frame == 1:  # a real drag of the hand, solved live (converge mode)
        app.frame_hooks.append(grab)
        app._xy = C.bone_pixels(st)[0][st.skeleton.index("lhand")]
        C.click(st, *app._xy)
        app._grab = {str(tmp_path / "start.png")!r}  # the hand selected, not moved yet
    if frame == 2:
        C.move_drag(st, app._xy[0] - 60, app._xy[1] - 90)
        C.release_click(st)
    if frame == 25 and not st.solve_pending:
        app._grab = {str(tmp_path / "solved.png")!r}
        print("SOLVED", st.stats.reason, flush=True)
    if frame == 26:
        from ikpose.app.gui.panels.record import solve_and_record
        p = app.ui
        p.rec_path, p.rec_fps, p.rec_ipf, p.rec_hold = {str(out) + "/"!r}, 10, 1, 0.3
        solve_and_record(app.ui, st)
        assert app.rec.active, app.rec.error
    if frame > 26 and not app.rec.active and not getattr(app, "_done", False):
        app._done = True
        print("FRAMES", app.rec.last_frames, flush=True)
"""
    r = run_app_script(tmp_path, script, 90)
    assert r.returncode == 0, r.stderr[-2000:]
    assert "SOLVED converged" in r.stdout, r.stdout[-2000:]
    n = int(next(line for line in r.stdout.splitlines() if line.startswith("FRAMES")).split()[1])
    frames = [iio.imread(p) for p in sorted(out.glob("*.png"))]
    assert len(frames) == n > 3 + 3  # the start, at least a few solver steps, 3 hold frames
    frames = np.stack(frames).astype(int)
    start, solved = iio.imread(tmp_path / "start.png").astype(int), iio.imread(tmp_path / "solved.png").astype(int)
    moving = [np.abs(frames[k + 1] - frames[k]).mean() for k in range(len(frames) - 4)]
    assert min(moving) > 0.0 and max(moving) > 0.3, moving  # every solve frame shows a new pose
    assert np.abs(solved - start).mean() > 0.2  # the drag moved the arm visibly
    assert np.abs(frames[-1] - frames[0]).mean() > 0.5 * np.abs(solved - start).mean()
    # the first frame is the start pose: nearer the picture before the drag than the last frame
    # is (both differ from it by the goal marker, its tether and the pole marker)
    assert np.abs(frames[0] - start).mean() < 0.8 * np.abs(frames[-1] - start).mean()  # (the goal marker differs)
    assert np.abs(frames[-1] - solved).mean() < 0.05, np.abs(frames[-1] - solved).mean()

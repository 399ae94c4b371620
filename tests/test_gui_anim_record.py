"""Record the animation from the real app (glfw null platform + EGL, no X): every frame of
the animation once, at its fps, whatever the machine's frame rate."""

from __future__ import annotations

from pathlib import Path

import pytest

from test_gui_recording import run_app_script

WALK = Path(__file__).resolve().parents[1] / "docs" / "animation" / "walk.json"


@pytest.mark.gui
def test_record_the_animation_writes_each_of_its_frames_once(tmp_path):
    out = tmp_path / "frames"
    out.mkdir()
    script = f"""
from ikpose.anim import load_animation
from ikpose.app import timeline as T
anim = load_animation({str(WALK)!r})
state = C.new_state(anim.skeleton, skeleton_path=anim.skeleton_path, window=(1000, 560))
T.start(state, anim)
shown = []
def hook(app, frame):
    st = app.state
    if frame == 1:
        from ikpose.app.gui.panels.timeline import record_animation
        app.ui.rec_path = {str(out) + "/"!r}
        record_animation(app.ui, st)
    if app.rec.active:
        shown.append(st.timeline.frame)
    if frame > 3 and not app.rec.active and not getattr(app, "_done", False):
        app._done = True
        print("FRAMES", app.rec.last_frames, "FPS", app.rec.fps, "SHOWN", shown[0], shown[-1], len(shown), flush=True)
"""
    r = run_app_script(tmp_path, script, 70)
    assert r.returncode == 0, r.stderr[-2000:]
    line = next(ln for ln in r.stdout.splitlines() if ln.startswith("FRAMES"))
    parts = line.split()
    assert int(parts[1]) == 41  # frames 1..41, each once
    assert len(list(out.glob("*.png"))) == 41

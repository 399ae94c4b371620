"""The learned prior's whole-body mode in the real app under Xvfb (real X input events): with both
feet pinned, the right hand dragged down to the floor bends the knees and the back; a screenshot
is kept in ``artifacts/prior_gui.png``."""

from __future__ import annotations

import shutil
import subprocess
import time

import numpy as np
import pytest

from conftest import ARTIFACTS
from ikpose.formats.loading import load_skeleton
from ikpose.formats.resources import default_skeleton_path
from ikpose.posing import RootMotion, Task, pin_handle
from ikpose.posing.taskfile import save_task
from test_gui_e2e import read_state, start_app, stop_app, xdo

missing = [t for t in ("Xvfb", "xdotool", "import") if shutil.which(t) is None]
pytestmark = [pytest.mark.gui,
              pytest.mark.skipif(bool(missing), reason=f"needs {' and '.join(missing)} (xvfb xdotool imagemagick)")]


def test_whole_body_hand_dragged_to_the_floor_with_feet_pinned(display, tmp_path):
    skel = load_skeleton(default_skeleton_path())
    rest = skel.rest_pose()
    task = Task((pin_handle(skel, rest, "lfoot"), pin_handle(skel, rest, "rfoot")), root=RootMotion.BOTH,
                chain="root", prior=1.0)
    save_task(tmp_path / "feet.json", task, str(default_skeleton_path()))
    app, env, state_file = start_app(display, tmp_path, "--task", str(tmp_path / "feet.json"))
    try:
        s = read_state(state_file, cond=lambda s: s["frame_count"] >= 2 and s["solvers_ready"], timeout=300)
        assert s["posing"]["prior"] is True
        px, py = s["bones"]["rhand"]["pixel"]
        _, fy = s["bones"]["rfoot"]["pixel"]
        feet = np.array([s["bones"][b]["end"] for b in ("lfoot", "rfoot")])
        xdo(env, "mousemove", int(px), int(py))
        time.sleep(0.3)
        xdo(env, "mousedown", 1)
        time.sleep(0.2)
        for k in range(1, 21):
            xdo(env, "mousemove", int(px + 30 * k / 20), int(py + (fy - py) * k / 20))
            time.sleep(0.08)
        time.sleep(0.5)
        xdo(env, "mouseup", 1)
        s = read_state(state_file, cond=lambda s: not s["dragging"] and s["effector"] == "rhand", timeout=30)
        time.sleep(1.0)
        s = read_state(state_file)
        ARTIFACTS.mkdir(exist_ok=True)
        shot = ARTIFACTS / "prior_gui.png"
        xdo(env, "mousemove", 1000, 650)
        time.sleep(0.4)
        subprocess.run(["import", "-window", "root", str(shot)], env=env, check=True, timeout=20)
        hand = np.array(s["bones"]["rhand"]["end"])
        assert hand[1] < feet[:, 1].min() + 0.12 * skel.height, hand  # down at the floor
        np.testing.assert_allclose([s["bones"][b]["end"] for b in ("lfoot", "rfoot")], feet, atol=1e-2)
        bones = s["pose"]["bones"]
        assert bones["ltibia"][0] > 15 and bones["rtibia"][0] > 15, (bones["ltibia"], bones["rtibia"])
        assert bones["lowerback"][0] > 5 and bones["upperback"][0] > 5
        assert shot.stat().st_size > 10_000
    finally:
        stop_app(app, tmp_path)

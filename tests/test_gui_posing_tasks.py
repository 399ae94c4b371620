"""The posing-task suite by the GUI: each task saved as a handles file, opened
with ``ikpose gui --task`` in a real window under Xvfb, the pose the app solves read back
from its ``--state-out`` file and measured like the CLI's. The app and ``ikpose solve`` pose
the character the same way, and the pose is natural (knees and elbows bent their way, the
spine and head still, the root not turned, pinned feet unmoved and flat)."""

from __future__ import annotations

import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import MOCAP, need_mocap
from ikpose.formats.amc import pose_from_json
from ikpose.formats.bvh_skeleton import own_motion
from ikpose.formats.loading import load_skeleton
from ikpose.jobs.posing_tasks import TASKS, measure_pose, task_for
from ikpose.posing import solve_task
from ikpose.posing.taskfile import save_task
from test_gui_e2e import missing, read_state

ROOT = Path(__file__).resolve().parents[1]
SKELETONS = [
    ROOT / "assets" / "asf" / "ikpose_humanoid.asf",
    MOCAP / "cmu" / "16.asf",
    MOCAP / "bvh" / "imusim_16_15.bvh",
]

pytestmark = pytest.mark.skipif(bool(missing), reason=f"the GUI suite needs {' and '.join(missing)}")


@pytest.mark.parametrize("path", SKELETONS, ids=lambda p: p.name)
def test_every_posing_task_in_the_gui_is_natural_and_as_the_cli_poses_it(display, tmp_path, path):
    if not path.exists():
        need_mocap(str(path.relative_to(MOCAP)))
    skel = load_skeleton(path)
    motion = own_motion(skel)  # a BVH opens at its first frame
    start = motion.pose_at(int(motion.frame_numbers[0])) if motion is not None and len(motion) else skel.rest_pose()
    env = dict(__import__("os").environ, DISPLAY=display, PYTHONPATH=str(ROOT / "src"))
    for name in TASKS:
        made = task_for(skel, name, start)
        if made is None:
            continue
        task, _ = made
        task_file, state_file = tmp_path / f"{name}.json", tmp_path / f"{name}.state.json"
        save_task(task_file, task)
        log = open(tmp_path / f"{name}.log", "w")
        app = subprocess.Popen([sys.executable, "-m", "ikpose", "gui", str(path), "--task", str(task_file),
                                "--state-out", str(state_file), "--msaa", "0"],
                               env=env, cwd=tmp_path, stdout=log, stderr=subprocess.STDOUT)
        log.close()
        try:
            s = read_state(state_file, cond=lambda s: s["solvers_ready"] and s["stats"]["reason"] != ""
                           and s["frame_count"] > 5, timeout=120)
            time.sleep(0.3)
            s = read_state(state_file)
        finally:
            app.terminate()
            assert app.wait(15) == 0, (tmp_path / f"{name}.log").read_text()[-2000:]
        pose = pose_from_json(skel, s["pose"])
        st = s["stats"]
        m = measure_pose(
            skel,
            name,
            task,
            pose,
            method="dls",
            aids=True,
            reached=bool(st["converged"]),
            error=float(st["error"]),
            iterations=int(st["iterations"]),
            loop=float("nan"),
            start=start,
        )  # the loop: test_app_posing
        assert m.natural() == [], (path.name, name, m)
        cli, _ = solve_task(skel, start, task, "dls", reference=start, base=_gui_settings())
        rot = skel.layout.kind <= 2
        # the state file holds degrees to JSON precision: the same solve, the same pose
        assert np.degrees(np.max(np.abs(cli.pose.dofs[rot] - pose.dofs[rot]))) < 1e-6, (path.name, name)


def _gui_settings():
    from ikpose.app.commands import GUI_SETTINGS

    return GUI_SETTINGS

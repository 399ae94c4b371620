"""End to end: the real app under Xvfb, driven by real X input events (xdotool).

Starts ``python -m ikpose gui --state-out S.json``, clicks the left hand at the pixel the
state file reports, drags it, switches the solver with a real click on the Solver combo,
undoes with Ctrl+Z, and keeps a screenshot in ``artifacts/``.
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
ARTIFACTS = ROOT / "artifacts"

missing = [t for t in ("Xvfb", "xdotool") if shutil.which(t) is None]
pytestmark = pytest.mark.skipif(
    bool(missing), reason=f"end-to-end GUI test needs {' and '.join(missing)} (apt install xvfb xdotool)"
)


def xdo(env, *args):
    subprocess.run(["xdotool", *map(str, args)], env=env, check=True, timeout=10)


def read_state(path: Path, *, cond=lambda s: True, timeout=15.0):
    deadline = time.time() + timeout
    last = None
    while time.time() < deadline:
        try:
            last = json.loads(path.read_text())
            if cond(last):
                return last
        except (OSError, ValueError):
            pass
        time.sleep(0.05)
    raise AssertionError(
        f"state file condition not met within {timeout}s; last state: "
        f"{ {k: last.get(k) for k in ('effector', 'solver', 'goals', 'frame_count')} if last else None }"
    )


def settle(path: Path, frames: int = 6, timeout=10.0):
    """Wait until the app has drawn ``frames`` more frames (so input has been handled)."""
    s0 = read_state(path)
    n0 = s0["frame_count"]
    t0 = time.time()
    while time.time() - t0 < timeout:
        time.sleep(0.05)
        # the file is rewritten when something changes; poke a no-op by reading fps-driven frame counts
        s = read_state(path)
        if s["frame_count"] >= n0 + frames or time.time() - t0 > 1.0:
            return s
    return read_state(path)


def start_app(display, tmp_path, *args):
    env = dict(os.environ, DISPLAY=display, PYTHONPATH=str(ROOT / "src"))
    state_file = tmp_path / "S.json"
    log = open(tmp_path / "app.log", "w")
    app = subprocess.Popen(
        [sys.executable, "-m", "ikpose", "gui", "--state-out", str(state_file), "--msaa", "0", *args],
        env=env,
        cwd=tmp_path,
        stdout=log,
        stderr=subprocess.STDOUT,
    )
    log.close()
    return app, env, state_file


def stop_app(app, tmp_path):
    app.terminate()
    try:
        rc = app.wait(15)
    except subprocess.TimeoutExpired:
        app.kill()
        rc = None
    assert rc == 0, (tmp_path / "app.log").read_text()[-3000:]


def test_drag_switch_undo_screenshot(display, tmp_path):
    app, env, state_file = start_app(display, tmp_path)
    try:
        s = read_state(state_file, cond=lambda s: s["frame_count"] >= 0, timeout=30)
        assert s["window"] == [1280, 720]
        assert s["effector"] is None
        rest_pose = s["pose"]
        px, py = s["bones"]["lhand"]["pixel"]
        end0 = np.array(s["bones"]["lhand"]["end"])
        vx, vy, vw, vh = s["viewport"]
        assert vx <= px < vx + vw and vy <= py < vy + vh

        # --- click the hand and drag it up and to the side, in steps
        xdo(env, "mousemove", int(px), int(py))
        time.sleep(0.3)
        xdo(env, "mousedown", 1)
        time.sleep(0.2)
        dx, dy = -60, -90
        for k in range(1, 11):
            xdo(env, "mousemove", int(px + dx * k / 10), int(py + dy * k / 10))
            time.sleep(0.05)
        time.sleep(0.3)
        xdo(env, "mouseup", 1)
        s = read_state(state_file, cond=lambda s: s["effector"] is not None and not s["dragging"])
        picked = s["effector"]
        assert picked == "lhand", picked  # a click on the joint at a bone's end picks that bone
        end1 = np.array(s["bones"][picked]["end"])
        pix1 = np.array(s["bones"][picked]["pixel"])
        # on screen, the hand's end is where the mouse let go (the target is reachable)
        assert np.linalg.norm(pix1 - np.array([px + dx, py + dy])) < 8, (pix1.tolist(), px + dx, py + dy)
        assert np.linalg.norm(end1 - end0) > 1.0
        assert any(g["bone"] == picked and not g["pinned"] for g in s["goals"])
        assert s["pose"] != rest_pose

        # --- switch the solver with real clicks on the Solver panel's combo
        assert s["solver"] == "dls"
        # the combo is the first widget under the "Solver" header of the right panel
        xdo(env, "mousemove", 1100, 70)
        time.sleep(0.2)
        xdo(env, "click", 1)
        time.sleep(0.4)
        # the popup lists the methods; CCD is the first entry, just below the combo
        xdo(env, "mousemove", 1000, 95)
        time.sleep(0.2)
        xdo(env, "click", 1)
        s = read_state(state_file, cond=lambda s: s["solver"] == "ccd")
        assert s["method"] == "ccd"

        # --- Ctrl+Z restores the pose from before the drag
        xdo(env, "mousemove", 700, 600)
        time.sleep(0.3)
        xdo(env, "key", "ctrl+z")
        s = read_state(state_file, cond=lambda s: s["pose"] == rest_pose)
        assert np.allclose(s["bones"]["lhand"]["end"], end0)
        # Ctrl+Shift+Z redoes it
        xdo(env, "key", "ctrl+shift+z")
        s = read_state(state_file, cond=lambda s: s["pose"] != rest_pose)
        assert np.allclose(s["bones"][picked]["end"], end1, atol=0.05)
        # --- screenshot of the posed character after redo (kept as an artefact)
        ARTIFACTS.mkdir(exist_ok=True)
        shot = ARTIFACTS / "gui_e2e.png"
        xdo(env, "mousemove", 700, 600)
        time.sleep(0.4)
        subprocess.run(["import", "-window", "root", str(shot)], env=env, check=True, timeout=20)
        assert shot.stat().st_size > 10_000

    finally:
        stop_app(app, tmp_path)
    # the state file is written on exit too
    assert json.loads(state_file.read_text())["window"] == [1280, 720]


def test_ctrl_r_records_and_ctrl_c_in_the_terminal_leaves_a_valid_video(display, tmp_path):
    """Ctrl+R in the window starts recording (to ikpose-<time>.mp4 in the working folder);
    SIGINT to the app, as Ctrl+C in its terminal sends, ends it cleanly with a valid file."""
    import signal

    import imageio.v3 as iio

    env = dict(os.environ, DISPLAY=display, PYTHONPATH=str(ROOT / "src"))
    state_file = tmp_path / "S.json"
    app = subprocess.Popen([sys.executable, "-m", "ikpose", "gui", "--state-out", str(state_file), "--msaa", "0"],
                           env=env, cwd=tmp_path, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        s = read_state(state_file, cond=lambda s: s["frame_count"] >= 0, timeout=30)
        vx, vy, vw, vh = s["viewport"]
        xdo(env, "mousemove", vx + vw // 2, vy + vh - 60)  # over the view, off the skeleton
        time.sleep(0.3)
        xdo(env, "key", "ctrl+r")
        t0 = time.time()
        while not list(tmp_path.glob("ikpose-*.mp4")) and not list(tmp_path.glob("ikpose-*.partial-*")):
            assert time.time() - t0 < 10, "no recording started"
            time.sleep(0.1)
        time.sleep(1.5)
        xdo(env, "mousemove", vx + vw // 2 + 80, vy + vh // 2)  # something moves: hover
        time.sleep(0.5)
        app.send_signal(signal.SIGINT)
        out, _ = app.communicate(timeout=30)
    finally:
        if app.poll() is None:
            app.kill()
    assert app.returncode == 0, out[-2000:]
    videos = list(tmp_path.glob("ikpose-*.mp4"))
    assert len(videos) == 1 and not list(tmp_path.glob("*.partial-*")), list(tmp_path.iterdir())
    frames = list(iio.imiter(videos[0]))
    assert len(frames) > 10 and frames[0].shape[0] > 100


def test_tab_changes_the_method_and_never_moves_focus_into_a_field(display, tmp_path):
    """After using the Solver panel, Tab (next solver) then "3" (side view) typed
    "3" into max iterations. Tab must not reach imgui, and every field keeps its value."""
    from ikpose.solvers.methods import method_keys

    app, env, state_file = start_app(display, tmp_path)
    try:
        s0 = read_state(state_file, cond=lambda s: s["frame_count"] >= 0 and "ui" in s, timeout=30)
        # pick a solver in the Solver panel as a user does: open the method list and close it
        # again (the Inspector now has imgui's keyboard focus, on the combo)
        xdo(env, "mousemove", 1100, 70)
        time.sleep(0.3)
        xdo(env, "click", 1)
        time.sleep(0.4)
        xdo(env, "click", 1)
        time.sleep(0.4)
        vx, vy, vw, vh = s0["viewport"]
        xdo(env, "mousemove", vx + vw // 2, vy + vh - 60)  # over the view, off the skeleton
        time.sleep(0.3)
        xdo(env, "key", "Tab")
        time.sleep(0.4)
        xdo(env, "key", "3")
        time.sleep(0.3)
        xdo(env, "key", "Return")  # what commits a field being typed into
        time.sleep(0.4)
        keys = method_keys()
        after = keys[(keys.index(s0["method"]) + 1) % len(keys)]
        read_state(state_file, cond=lambda s: s["method"] == after)
        time.sleep(0.5)  # a field that took the "3" shows it by now, and the side view is on
        s = read_state(state_file)
        assert s["settings"] == s0["settings"]  # max iterations, restarts, tolerance, chain, ...
        assert s["ui"] == s0["ui"]  # steps per frame, frame number, record fps / iterations / hold, paths
        assert s["method"] == after and s["goals"] == s0["goals"] == []
        assert s["bones"]["lhand"]["pixel"] != s0["bones"]["lhand"]["pixel"]  # "3" was the side-view hotkey
    finally:
        stop_app(app, tmp_path)


def test_click_on_the_hand_from_the_front_then_again_cycles_then_drag(display, tmp_path):
    """From the front the thumb covered the hand. A click on the hand's middle picks
    the hand; clicking again at the same spot steps through the bones under it and back; a
    press there and a drag moves the bone that is selected."""
    from ikpose.formats.loading import load_skeleton
    from ikpose.formats.resources import default_skeleton_path

    skel = load_skeleton(default_skeleton_path())
    parent = skel.names[int(skel.parents[skel.index("lhand")])]
    app, env, state_file = start_app(display, tmp_path)
    try:
        s = read_state(state_file, cond=lambda s: s["frame_count"] >= 0, timeout=30)
        vx, vy, vw, vh = s["viewport"]
        xdo(env, "mousemove", vx + vw // 2, vy + vh - 60)
        time.sleep(0.3)
        xdo(env, "key", "1")  # front view
        s = read_state(state_file, cond=lambda t: t["bones"]["lhand"]["pixel"] != s["bones"]["lhand"]["pixel"])
        mid = (np.array(s["bones"][parent]["pixel"]) + np.array(s["bones"]["lhand"]["pixel"])) / 2
        x, y = int(round(mid[0])), int(round(mid[1]))
        xdo(env, "mousemove", x, y)
        time.sleep(0.3)
        picked = []
        for _ in range(6):
            xdo(env, "click", 1)
            n = len(picked)
            s = read_state(
                state_file,
                cond=lambda t: (
                    t["effector"] is not None and (n == 0 or t["effector"] != picked[-1]) and not t["dragging"]
                ),
            )
            picked.append(s["effector"])
            if n and picked[-1] == "lhand":
                break
        assert picked[0] == "lhand", picked
        assert picked[1] != "lhand" and picked[-1] == "lhand" and len(picked) > 2, picked  # round and back
        assert s["goals"] == [] and s["undo"]["undo"] == 0  # clicks change nothing but the selection
        # press at the same spot and drag: the selected hand moves, no other bone is taken
        xdo(env, "mousedown", 1)
        time.sleep(0.2)
        for k in range(1, 9):
            xdo(env, "mousemove", x + 5 * k, y - 6 * k)
            time.sleep(0.05)
        time.sleep(0.3)
        xdo(env, "mouseup", 1)
        s = read_state(state_file, cond=lambda t: not t["dragging"] and t["goals"])
        assert s["effector"] == "lhand" and [g["bone"] for g in s["goals"]] == ["lhand"]
    finally:
        stop_app(app, tmp_path)


def _knee_side(s, upper: str, lower: str) -> np.ndarray:
    """Unit direction the knee points, from the state file's bone ends: the knee's offset
    from the hip-to-ankle line."""
    b = s["bones"]
    ends = {k: np.array(v["end"]) for k, v in b.items()}
    parent_end = {"lfemur": ends["lhipjoint"]}  # the bundled skeleton: lhipjoint -> lfemur -> ltibia
    hip, knee, ankle = parent_end[upper], ends[upper], ends[lower]
    u = (ankle - hip) / np.linalg.norm(ankle - hip)
    off = (knee - hip) - ((knee - hip) @ u) * u
    return off / np.linalg.norm(off)


def _mouse_drag(env, x0, y0, dx, dy, steps=12):
    xdo(env, "mousemove", int(x0), int(y0))
    time.sleep(0.3)
    xdo(env, "mousedown", 1)
    time.sleep(0.2)
    for k in range(1, steps + 1):
        xdo(env, "mousemove", int(x0 + dx * k / steps), int(y0 + dy * k / steps))
        time.sleep(0.05)
    time.sleep(0.3)
    xdo(env, "mouseup", 1)


def test_dragging_a_pole_marker_across_turns_the_knee(display, tmp_path):
    """Raise the left foot with the right one pinned: the knee bends forward and its pole
    marker shows in front of it; drag that marker out to the character's left: the knee
    swings round to point that way, the foot stays on its target."""
    app, env, state_file = start_app(display, tmp_path)
    try:
        s = read_state(state_file, cond=lambda s: s["frame_count"] >= 0 and s["solvers_ready"], timeout=120)
        rx, ry = s["bones"]["rfoot"]["pixel"]
        xdo(env, "mousemove", int(rx), int(ry))
        time.sleep(0.3)
        xdo(env, "key", "p")  # pin the hovered right foot
        s = read_state(state_file, cond=lambda s: any(g["bone"] == "rfoot" and g["pinned"] for g in s["goals"]))
        fx, fy = s["bones"]["lfoot"]["pixel"]
        _mouse_drag(env, fx, fy, 0, -110)
        s = read_state(state_file, cond=lambda s: s["effector"] == "lfoot" and not s["dragging"]
                       and s["stats"]["converged"])
        goal = next(g for g in s["goals"] if g["bone"] == "lfoot")
        assert goal["pole"] is not None and goal["pole_auto"] and goal["pole_pixel"] is not None
        before = _knee_side(s, "lfemur", "ltibia")
        assert before[2] > 0.8, before.tolist()  # forward (the character faces +z)
        foot = np.array(s["bones"]["lfoot"]["end"])
        px, py = goal["pole_pixel"]
        _mouse_drag(env, px, py, 260, 0, steps=20)  # screen right: the character's left (+x)
        s = read_state(state_file, cond=lambda s: not s["dragging"] and s["stats"]["converged"]
                       and not next(g for g in s["goals"] if g["bone"] == "lfoot")["pole_auto"])
        after = _knee_side(s, "lfemur", "ltibia")
        goal = next(g for g in s["goals"] if g["bone"] == "lfoot")
        assert goal["pole"][0] > foot[0]
        assert after[0] > 0.5 and after[0] - before[0] > 0.4, (before.tolist(), after.tolist())
        assert np.linalg.norm(np.array(s["bones"]["lfoot"]["end"]) - foot) < 0.01 * 30  # the foot held
        ARTIFACTS.mkdir(exist_ok=True)
        subprocess.run(["import", "-window", "root", str(ARTIFACTS / "gui_pole_drag.png")], env=env, check=True,
                       timeout=20)
    finally:
        stop_app(app, tmp_path)

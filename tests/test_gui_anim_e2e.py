"""End to end: the timeline of the real app under Xvfb, driven by X input events (xdotool)
and read through ``--state-out``: open an animation, scrub, I adds a key, Alt+I removes it,
Space plays at the fps and the four-pose walk loops; an IK edit of a clip's frame, keyed,
fades into the clip."""

from __future__ import annotations

import time

import numpy as np
import pytest

from conftest import need_mocap
from test_gui_e2e import ROOT, read_state, start_app, stop_app, xdo
from test_gui_e2e import pytestmark as needs_x

pytestmark = [pytest.mark.gui, needs_x]
WALK = ROOT / "docs" / "animation" / "walk.json"


def track_x(s: dict, frame: float) -> float:
    x0, x1, _ = s["ui"]["track"]
    t = s["timeline"]
    return x0 + (x1 - x0) * (frame - t["first"]) / (t["last"] - t["first"])


def scrub_to(env, state_file, frame: int) -> dict:
    s = read_state(state_file, cond=lambda s: len(s["ui"].get("track", [])) == 3)
    y = s["ui"]["track"][2]
    xdo(env, "mousemove", int(round(track_x(s, frame))), int(y) - 12)
    time.sleep(0.2)
    xdo(env, "mousedown", 1)
    time.sleep(0.3)
    xdo(env, "mouseup", 1)
    return read_state(state_file, cond=lambda s: abs(s["timeline"]["frame"] - frame) <= 1)


def test_open_scrub_key_delete_play_loop(display, tmp_path):
    app, env, state_file = start_app(display, tmp_path, str(WALK))
    try:
        s = read_state(state_file, cond=lambda s: s.get("timeline") is not None and s["frame_count"] > 2, timeout=40)
        t = s["timeline"]
        assert (t["first"], t["last"], t["fps"], t["keys"]) == (1, 41, 30.0, [1, 11, 21, 31, 41])
        assert t["frame"] == 1 and not t["playing"]
        # --- scrub: a press on the track at frame 16 shows frame 16
        x0, x1, _ = s["ui"]["track"]
        s = scrub_to(env, state_file, 16)
        f = s["timeline"]["frame"]
        pose16 = s["pose"]
        assert 15 <= f <= 17
        # --- I keys it, Alt+I deletes it (keyboard focus follows the pointer: keep it over the view)
        vx, vy, vw, vh = s["viewport"]
        xdo(env, "mousemove", vx + vw // 2, vy + 40)
        time.sleep(0.2)
        xdo(env, "key", "i")
        s = read_state(state_file, cond=lambda s: f in s["timeline"]["keys"])
        assert s["timeline"]["keys"] == sorted([1, 11, 21, 31, 41, f]) and s["pose"] == pose16
        xdo(env, "key", "alt+i")
        s = read_state(state_file, cond=lambda s: f not in s["timeline"]["keys"])
        assert s["timeline"]["keys"] == [1, 11, 21, 31, 41]
        # --- Right / Up step a frame and jump to the next key
        xdo(env, "key", "Right")
        s = read_state(state_file, cond=lambda s: s["timeline"]["frame"] == f + 1)
        xdo(env, "key", "Up")
        s = read_state(state_file, cond=lambda s: s["timeline"]["frame"] == 21)
        # --- Space plays at 30 fps: the frame advances with the clock, and loops past 41
        xdo(env, "key", "space")
        s1 = read_state(state_file, cond=lambda s: s["timeline"]["playing"])
        t1 = time.time()
        seen, wrapped, last = [], False, s1["timeline"]["frame"]
        while time.time() - t1 < 2.5:
            s = read_state(state_file)
            fr = s["timeline"]["frame"]
            wrapped |= fr < last
            last = fr
            seen.append((time.time(), fr))
            time.sleep(0.05)
        assert wrapped, seen[-10:]  # the four-pose cycle looped round
        # frames advanced in 2.5 s (unwrapped): about 75 at 30 fps
        steps = sum((b - a) % 41 for (_, a), (_, b) in zip(seen, seen[1:], strict=False))
        rate = steps / (seen[-1][0] - seen[0][0])
        assert 18 <= rate <= 42, rate
        xdo(env, "key", "space")
        s = read_state(state_file, cond=lambda s: not s["timeline"]["playing"])
        paused = s["timeline"]["frame"]
        time.sleep(0.5)
        assert read_state(state_file)["timeline"]["frame"] == paused
        # --- a screenshot of the timeline (kept as an artefact)
        shot = ROOT / "artifacts" / "gui_timeline.png"
        shot.parent.mkdir(exist_ok=True)
        import subprocess

        subprocess.run(["import", "-window", "root", str(shot)], env=env, check=True, timeout=20)
        assert shot.stat().st_size > 10_000
    finally:
        stop_app(app, tmp_path)


def test_an_ik_edit_of_a_clip_frame_keyed_fades_into_the_clip(display, tmp_path):
    from ikpose.core.fk import forward_kinematics
    from ikpose.formats.loading import load_motion, load_skeleton

    asf, amc = need_mocap("cmu/16.asf"), need_mocap("cmu/16_15.amc")
    skel = load_skeleton(asf)
    motion = load_motion(amc, skel)
    base_ends = np.asarray(forward_kinematics(skel, motion.poses).ends)
    hand = skel.index("lhand")
    app, env, state_file = start_app(display, tmp_path, str(asf), "--amc", str(amc))
    try:
        s = read_state(state_file, cond=lambda s: s.get("timeline") is not None and s["frame_count"] > 2, timeout=40)
        assert s["timeline"]["last"] == len(motion) and s["timeline"]["keys"] == []
        s = scrub_to(env, state_file, 240)
        f = s["timeline"]["frame"]
        vx, vy, vw, vh = s["viewport"]
        xdo(env, "mousemove", vx + vw // 2, vy + 40)
        time.sleep(0.2)
        v0 = s["version"]
        xdo(env, "key", "f")  # the walk has left the first frame's view: frame the character
        s = read_state(state_file, cond=lambda s: s["version"] > v0 or s["bones"]["lhand"]["pixel"][0] > vx)
        time.sleep(0.3)
        s = read_state(state_file)
        # --- drag the left hand up with IK
        px, py = s["bones"]["lhand"]["pixel"]
        xdo(env, "mousemove", int(px), int(py))
        time.sleep(0.3)
        xdo(env, "mousedown", 1)
        time.sleep(0.2)
        for k in range(1, 11):
            xdo(env, "mousemove", int(px), int(py - 6 * k))
            time.sleep(0.05)
        time.sleep(0.3)
        xdo(env, "mouseup", 1)
        s = read_state(state_file, cond=lambda s: s["effector"] == "lhand" and not s["dragging"])
        moved = np.linalg.norm(np.array(s["bones"]["lhand"]["end"]) - base_ends[f - 1, hand])
        assert moved > 1.0
        xdo(env, "key", "i")
        s = read_state(state_file, cond=lambda s: s["timeline"]["keys"] == [f])
        blend = s["timeline"]["blends"][0]
        assert blend > 2
        # --- step away: the edit eases out over the key's blend, then the clip is untouched
        offsets = []
        for k in range(1, blend + 3):
            xdo(env, "key", "Right")
            s = read_state(state_file, cond=lambda s, k=k: s["timeline"]["frame"] == f + k)
            offsets.append(float(np.linalg.norm(np.array(s["bones"]["lhand"]["end"]) - base_ends[f + k - 1, hand])))
        assert offsets[0] > 0.5 * moved  # right after the key: most of the edit
        assert all(b <= a + 1e-6 for a, b in zip(offsets, offsets[1:], strict=False))  # fading, never jumping back
        assert offsets[-1] < 1e-6 and offsets[-2] < 1e-6  # past the blend: the clip's own frame
        assert max(np.diff([moved] + offsets) * -1) < 0.6 * moved  # no frame drops most of it at once
    finally:
        stop_app(app, tmp_path)


def test_drag_a_key_marker_and_use_its_context_menu(display, tmp_path):
    app, env, state_file = start_app(display, tmp_path, str(WALK))
    try:
        s = read_state(state_file, cond=lambda s: s.get("timeline") is not None and len(s["ui"].get("track", [])) == 3,
                       timeout=40)
        assert s["timeline"]["keys"] == [1, 11, 21, 31, 41]
        y = int(round(s["ui"]["track"][2]))
        # --- press on the marker of frame 11 and drag it to frame 14
        xdo(env, "mousemove", int(round(track_x(s, 11))), y)
        time.sleep(0.3)
        xdo(env, "mousedown", 1)
        time.sleep(0.2)
        for f in (12, 13, 14):
            xdo(env, "mousemove", int(round(track_x(s, f))), y)
            time.sleep(0.1)
        time.sleep(0.2)
        xdo(env, "mouseup", 1)
        s = read_state(state_file, cond=lambda s: 11 not in s["timeline"]["keys"])
        assert s["timeline"]["keys"] == [1, 14, 21, 31, 41]

        def menu_on(frame: int) -> dict:
            xdo(env, "mousemove", int(round(track_x(s, frame))), y)
            time.sleep(0.3)
            xdo(env, "click", 3)
            first = read_state(state_file, cond=lambda s: "step" in s["ui"]["key_menu"])
            # a popup settles its size and place over its first frames: read it again, later
            return read_state(state_file, cond=lambda s: s["frame_count"] > first["frame_count"] + 2
                              and "step" in s["ui"]["key_menu"])

        # --- right-click the marker of frame 21: its menu; "step" sets its interpolation
        m = menu_on(21)
        assert m["timeline"]["interpolations"][2] != "step"
        x, yy = m["ui"]["key_menu"]["step"]
        xdo(env, "mousemove", int(x), int(yy))
        time.sleep(0.3)
        xdo(env, "click", 1)
        s = read_state(state_file, cond=lambda s: s["timeline"]["interpolations"][2] == "step"
                       and not s["ui"]["key_menu"])  # set, and the menu closed
        assert s["timeline"]["keys"] == [1, 14, 21, 31, 41]
        # --- the menu of frame 31: Delete key
        m = menu_on(31)
        x, yy = m["ui"]["key_menu"]["Delete key"]
        xdo(env, "mousemove", int(x), int(yy))
        time.sleep(0.3)
        xdo(env, "click", 1)
        s = read_state(state_file, cond=lambda s: 31 not in s["timeline"]["keys"])
        assert s["timeline"]["keys"] == [1, 14, 21, 41]
    finally:
        stop_app(app, tmp_path)

"""Pure app layer (no GL): undo stack, commands, drag math, solver runner, state file."""

from __future__ import annotations

import json
import os

import numpy as np
import pytest

from ikpose.app import commands as C
from ikpose.app import solving
from ikpose.app.state import Mode
from ikpose.app.statefile import state_dict, write_atomic, write_state
from ikpose.app.undo import UndoStack
from ikpose.errors import AsfError, IkposeError
from ikpose.solvers.methods import method_keys


def hand_pixel(st, bone="lhand"):
    px, depth = C.bone_pixels(st)
    i = st.skeleton.index(bone)
    assert depth[i] > 0
    return px[i]


def drag(st, bone, dx, dy, steps=8):
    x, y = hand_pixel(st, bone)
    C.begin_drag(st, bone, x, y)
    for k in range(1, steps + 1):
        C.move_drag(st, x + dx * k / steps, y + dy * k / steps)
        for _ in range(10):
            solving.advance(st)
    C.end_drag(st)
    for _ in range(50):
        if not solving.advance(st):
            break


def test_undo_stack_semantics():
    u = UndoStack(limit=3)
    assert u.undo("now") is None and not u.can_undo
    u.push("a")
    u.push("b")
    assert u.undo("c") == "b" and u.can_redo
    assert u.redo("b") == "c"
    assert u.undo("c") == "b"
    u.push("x")  # a new change drops the redo branch
    assert not u.can_redo
    for s in "defg":
        u.push(s)
    assert len(u) == 3  # limit


def test_pick_each_hand_and_foot_by_its_end_pixel(st):
    for bone in ("lhand", "lfoot", "head", "ltibia", "rfemur"):
        assert C.pick(st, *hand_pixel(st, bone)) == bone
    # a point half way along a bone's body picks it too (capsule, not tip)
    fk = st.fk()
    i = st.skeleton.index("lfemur")
    mid = (fk.starts[i] + fk.ends[i]) / 2
    x, y, w, h = st.viewport
    p, _ = st.camera.project(mid[None], w, h)
    assert C.pick(st, p[0, 0] + x, p[0, 1] + y) == "lfemur"
    assert C.pick(st, x + 5, y + 5) is None


def test_drag_keeps_target_under_cursor_and_pose_follows(st):
    x, y = hand_pixel(st)
    C.begin_drag(st, "lhand", x, y)
    assert st.effector == "lhand" and st.drag is not None
    C.move_drag(st, x - 40, y - 60)
    g = st.handle_for("lhand")
    vx, vy, vw, vh = st.viewport
    p, _ = st.camera.project(np.array([g.target]), vw, vh)
    assert np.allclose(p[0] + [vx, vy], [x - 40, y - 60], atol=1e-6)  # the target is under the cursor
    # the plane faces the camera: the target's depth did not change
    e0 = C.end_position(st, "lhand")
    assert abs((np.asarray(g.target) - e0) @ st.camera.forward()) < 1e-6
    for _ in range(30):
        solving.advance(st)
    assert np.linalg.norm(C.end_position(st, "lhand") - g.target) < 0.05
    C.end_drag(st)
    assert len(st.history) == 1


def test_depth_modifier_moves_along_line_of_sight(st):
    x, y = hand_pixel(st)
    C.begin_drag(st, "lhand", x, y)
    t0 = np.asarray(st.handle_for("lhand").target)
    C.move_drag(st, x, y - 30, depth=True)
    t1 = np.asarray(st.handle_for("lhand").target)
    eye = st.camera.eye()
    v0, v1 = (t0 - eye) / np.linalg.norm(t0 - eye), (t1 - eye) / np.linalg.norm(t1 - eye)
    assert np.allclose(v0, v1, atol=1e-9)  # same line of sight
    assert np.linalg.norm(t1 - eye) > np.linalg.norm(t0 - eye)  # up = away


def test_undo_redo_per_drag_pin_reset(st, skel):
    rest = st.pose.copy()
    drag(st, "lhand", -50, -80)
    posed = st.pose.copy()
    assert not np.allclose(posed.dofs, rest.dofs)
    assert C.toggle_pin(st, "rfoot") is True
    C.reset_rest(st)
    assert np.allclose(st.pose.dofs, rest.dofs) and not st.handles
    assert C.undo(st)  # reset
    assert np.allclose(st.pose.dofs, posed.dofs) and st.pinned == ["rfoot"]
    assert C.undo(st)  # pin
    assert st.pinned == []
    assert C.undo(st)  # drag
    assert np.allclose(st.pose.dofs, rest.dofs)
    assert not C.undo(st)
    assert C.redo(st)
    assert np.allclose(st.pose.dofs, posed.dofs)


def test_click_without_motion_selects_but_records_nothing(st):
    x, y = hand_pixel(st)
    C.click(st, x, y)
    C.end_drag(st)
    assert st.effector == "lhand" and len(st.history) == 0 and not st.handles


def test_pins_hold_while_dragging_another_goal(st):
    C.toggle_pin(st, "lhand")
    foot0 = C.end_position(st, "lhand")
    drag(st, "head", 30, 40)
    assert st.effector == "head"
    assert np.linalg.norm(C.end_position(st, "lhand") - foot0) < 0.05
    assert {g.bone for g in st.handles} == {"lhand", "head"}


@pytest.mark.parametrize("key", method_keys())
def test_every_method_moves_the_hand(skel, key):
    st = C.new_state(skel)
    C.set_method(st, key)
    drag(st, "lhand", -40, -60)
    g = st.handle_for("lhand")
    assert np.linalg.norm(C.end_position(st, "lhand") - np.asarray(g.target)) < 0.2, key
    assert state_dict(st)["method"] == key


def test_switch_method_mid_drag_and_incremental_mode(st):
    x, y = hand_pixel(st)
    C.begin_drag(st, "lhand", x, y)
    C.move_drag(st, x - 30, y - 30)
    C.set_method(st, "ccd")
    C.set_mode(st, Mode.INCREMENTAL)
    solving.advance(st)
    assert st.stats.solver == "ccd" and st.stats.iterations == 1
    C.move_drag(st, x - 60, y - 60)
    C.end_drag(st)


def test_chain_length_limits_moving_bones(st, skel):
    C.set_chain_length(st, 2)
    drag(st, "lhand", -40, -60)
    moved = {skel.names[int(b)] for b in skel.layout.bone[np.flatnonzero(st.pose.dofs != 0)]}
    assert moved and moved <= {"lhand", "lwrist", "lradius"}, moved
    assert set(st.chain_bones()) <= {skel.index(n) for n in ("lhand", "lwrist", "lradius")}


def test_fk_slider_within_limits_and_one_undo(st, skel):
    C.select(st, "ltibia")
    d = skel.dof_slice("ltibia").start
    C.begin_edit(st, "edit")
    for v in np.linspace(0, 10, 5):
        C.set_dof(st, d, v)  # far beyond the limit
    assert st.pose.dofs[d] == skel.limits[d, 1]
    assert len(st.history) == 1
    C.undo(st)
    assert st.pose.dofs[d] == 0


def test_bad_asf_load_keeps_state_and_reports_file_line(st, tmp_path):
    bad = tmp_path / "bad.asf"
    bad.write_text(":version 1.10\n:name x\n:units\n  mass 1\n:root\n   order BOGUS\n")
    before = st.snapshot()
    drag(st, "lhand", -30, -30)
    pose = st.pose.copy()
    n_hist = len(st.history)
    with pytest.raises(AsfError) as err:
        C.load_skeleton_file(st, bad)
    assert st.skeleton is before.skeleton and np.array_equal(st.pose.dofs, pose.dofs)
    assert len(st.history) == n_hist
    msg = str(err.value)
    assert msg.startswith(f"{bad}:") and msg.split(":")[1].strip().isdigit(), msg
    with pytest.raises(IkposeError, match="missing.amc"):
        C.load_amc_file(st, tmp_path / "missing.amc")
    assert np.array_equal(st.pose.dofs, pose.dofs)
    assert C.attempt(st, C.load_skeleton_file, bad, kept=True) is None  # the keys' and panels' way: the banner
    assert st.messages[-1].text == msg and st.messages[-1].kind == "error" and st.messages[-1].kept


def test_load_amc_and_save_round_trip(st, tmp_path):
    drag(st, "lhand", -30, -50)
    out = tmp_path / "pose.amc"
    assert C.save_pose(st, out) == str(out)
    posed = st.pose.copy()
    C.reset_rest(st)
    C.load_amc_file(st, out, 1)
    assert np.allclose(st.pose.dofs, posed.dofs, atol=1e-9)
    C.select(st, "lhand")
    C.set_dof(st, st.skeleton.dof_slice("lhand").start, 0.3)
    C.reset_frame(st)
    assert np.allclose(st.pose.dofs, posed.dofs, atol=1e-9)


def test_compare_mode_runs_each_method(st):
    C.compare_start(st, ["dls", "ccd"])
    assert len(C.view_rects(st)) == 2
    drag(st, "lhand", -40, -60)
    for _ in range(60):
        solving.advance(st)
    runs = st.compare.runs
    assert [r.method for r in runs] == ["dls", "ccd"]
    assert all(r.stats.total_iterations > 0 and len(r.stats.history) > 1 for r in runs)
    d = state_dict(st)
    assert d["compare"]["enabled"] and len(d["compare"]["runs"]) == 2
    C.compare_stop(st)
    assert len(C.view_rects(st)) == 1


def test_state_file_contract_and_atomic_write(st, tmp_path):
    drag(st, "lhand", -30, -40)
    C.toggle_pin(st, "rfoot")
    path = tmp_path / "s.json"
    write_state(path, st, frame_count=3)
    d = json.loads(path.read_text())
    for key in ("window", "effector", "solver", "settings", "goals", "pose", "bones"):
        assert key in d
    assert d["window"] == [1280, 720] and d["effector"] == "lhand" and d["solver"] == "dls"
    assert {g["bone"]: g["pinned"] for g in d["goals"]} == {"lhand": False, "rfoot": True}
    assert set(d["pose"]) == {"root", "bones"} and len(d["pose"]["bones"]["lhumerus"]) == 3
    assert set(d["bones"]) == set(st.skeleton.names)
    px = d["bones"]["lhand"]["pixel"]
    assert np.allclose(px, hand_pixel(st))
    assert C.pick(st, *px) == "lhand"
    # atomic: a failed write leaves the old file and no temporary behind
    class Boom:
        pass
    with pytest.raises(TypeError):
        write_atomic(path, {"x": Boom()})
    assert json.loads(path.read_text())["effector"] == "lhand"
    assert [p.name for p in tmp_path.iterdir()] == ["s.json"] or sorted(os.listdir(tmp_path)) == ["pose.amc", "s.json"]


def test_pure_app_modules_import_no_gl():
    import subprocess
    import sys
    from pathlib import Path

    code = (
        "import builtins, sys\n"
        "real = builtins.__import__\n"
        "def imp(name, *a, **k):\n"
        "    if name.split('.')[0] in ('moderngl', 'glfw', 'imgui_bundle'):\n"
        "        raise ImportError('blocked ' + name)\n"
        "    return real(name, *a, **k)\n"
        "builtins.__import__ = imp\n"
        "import ikpose.app.commands, ikpose.app.solving, ikpose.app.statefile, ikpose.app.input\n"
        "import ikpose.render.viewgeom\n"
    )
    src = Path(__file__).resolve().parents[1] / "src"
    r = subprocess.run([sys.executable, "-c", code], env={**os.environ, "PYTHONPATH": str(src)},
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr

"""The GUI's posing (pure, no GL): limb handles by default, poles that turn the knee, the
hips, orientation holds and the gizmo's FK rotation, stiffness, preferred angles, mirror and
symmetric drags, the handles file, the state file's goals, the aids switch."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import drag, settle
from ikpose.app import commands as C
from ikpose.app.statefile import state_dict
from ikpose.core.fk import forward_kinematics
from ikpose.core.rotations import axis_angle_matrix, rotation_angle
from ikpose.errors import IkposeError
from ikpose.posing import RootMotion, bend_for
from ikpose.posing.preferred import bend_angle, knee_side


def raised_left_foot(st):
    """Right foot pinned, left foot dragged up in the front view: the left knee bends."""
    C.toggle_pin(st, "rfoot")
    drag(st, "lfoot", 0, -110)
    assert st.stats.converged, st.stats


def test_a_handle_moves_its_limb_only_and_the_knee_bends_forward(st):
    skel = st.skeleton
    rest = forward_kinematics(skel, skel.rest_pose())
    raised_left_foot(st)
    fk = st.fk()
    moved = [skel.names[b] for b in range(skel.n_bones) if np.linalg.norm(fk.ends[b] - rest.ends[b]) > 1e-6]
    assert set(moved) <= {"lfemur", "ltibia", "lfoot", "ltoes"}, moved  # the spine and the other leg stay
    side = knee_side(fk, bend_for(skel, "lfoot"))
    assert side[2] > 0.8  # forward: the bundled character faces +z
    goal = next(g for g in state_dict(st)["goals"] if g["bone"] == "lfoot")
    assert goal["kind"] == "position" and goal["chain"] == "limb" and goal["pole_auto"]


def test_a_pole_moved_to_the_side_turns_the_knee_and_the_foot_stays(st):
    skel = st.skeleton
    raised_left_foot(st)
    bd = bend_for(skel, "lfoot")
    foot = st.fk().ends[skel.index("lfoot")].copy()
    before = knee_side(st.fk(), bd)
    knee = st.fk().starts[bd.lower]
    C.set_pole(st, "lfoot", knee + np.array([0.6 * skel.height, 0.0, 0.0]))
    settle(st)
    after = knee_side(st.fk(), bd)
    assert after[0] - before[0] > 0.3 and after[0] > 0.5, (before, after)
    assert np.linalg.norm(st.fk().ends[skel.index("lfoot")] - foot) <= st.stats.error + 1e-3 * skel.height
    C.undo(st)
    np.testing.assert_allclose(knee_side(st.fk(), bd), before, atol=1e-9)
    C.redo(st)
    C.set_pole(st, "lfoot", None)  # back to the automatic pole
    assert st.handle_for("lfoot").pole is None


def test_a_pole_drag_with_the_mouse_swivels_the_knee(st):
    skel = st.skeleton
    raised_left_foot(st)
    bd = bend_for(skel, "lfoot")
    before = knee_side(st.fk(), bd)
    x, y, w, h = C.view_rects(st)[0]
    p, _ = st.camera.project(np.asarray(st.poles["lfoot"])[None], w, h)
    px, py = p[0, 0] + x, p[0, 1] + y
    assert C.click(st, px, py) == "lfoot" and st.drag.kind == "pole"
    for k in range(1, 16):
        C.move_drag(st, px + 16 * k, py)
        settle(st, 3)
    C.release_click(st)
    settle(st)
    assert st.effector == "lfoot"  # grabbing the pole never changes the selection
    assert knee_side(st.fk(), bd)[0] > before[0] + 0.3


def test_the_hips_placed_with_both_feet_pinned_crouch(st):
    skel = st.skeleton
    C.set_view(st, "front")  # screen down is straight down
    C.frame_all(st)
    C.toggle_pin(st, "lfoot")
    C.toggle_pin(st, "rfoot")
    feet = {b: st.fk().ends[skel.index(b)].copy() for b in ("lfoot", "rfoot")}
    root0 = st.fk().R_world[0].copy()
    drag(st, "root", 0, 50)  # down, a fifth of the leg and more
    fk = st.fk()
    leg = float(skel.lengths[skel.index("lfemur")] + skel.lengths[skel.index("ltibia")])
    drop = forward_kinematics(skel, skel.rest_pose()).starts[0][1] - fk.starts[0][1]
    assert drop > 0.2 * leg, (drop, leg)
    assert st.stats.converged, st.stats
    for b, p in feet.items():
        assert np.linalg.norm(fk.ends[skel.index(b)] - p) < 1e-3 * skel.height
        assert knee_side(fk, bend_for(skel, b))[2] > 0.5  # the knees bend forward
    np.testing.assert_allclose(fk.R_world[0], root0, atol=1e-9)


def test_root_motion_modes_set_the_solver_settings(st):
    C.set_root_motion(st, "both")
    assert st.settings.root_translation and st.settings.root_rotation and st.root_motion is RootMotion.BOTH
    C.set_root_motion(st, RootMotion.ROTATE)
    assert not st.settings.root_translation and st.settings.root_rotation
    assert state_dict(st)["posing"]["root"] == "rotate"


def test_hold_orientation_and_turning_a_handle(st):
    skel = st.skeleton
    C.select(st, "lhand")
    drag(st, "lhand", -40, -40)
    C.hold_orientation(st, "lhand", True)
    b = skel.index("lhand")
    held = st.fk().R_world[b].copy()
    settle(st)
    start = st.pose.copy()
    C.begin_turn(st, "lhand")  # the gizmo grabbed
    for deg in (10, 20, 30):
        turned = axis_angle_matrix(np.array([0.0, 0.0, 1.0]), np.radians(deg)) @ held
        C.turn_handle(st, "lhand", turned)
        settle(st)
    assert rotation_angle(st.fk().R_world[b].T @ turned) < np.radians(2)
    C.turn_handle(st, "lhand", held)  # turned back: the pose it began with
    settle(st)
    assert np.degrees(np.max(np.abs(st.pose.dofs - start.dofs))) < 1.0
    assert state_dict(st)["goals"][0]["orientation"] is not None


def test_the_gizmo_rotates_a_bone_without_a_handle_by_fk(st):
    skel = st.skeleton
    C.select(st, "lhumerus")
    b = skel.index("lhumerus")
    want = axis_angle_matrix(np.array([0.0, 0.0, 1.0]), np.radians(-40)) @ st.fk().R_world[b]
    C.rotate_bone(st, "lhumerus", want)
    assert rotation_angle(st.fk().R_world[b].T @ want) < 1e-9  # exact: the Euler fit in its axis order
    lo, hi = skel.limits.T
    assert np.all(st.pose.dofs >= lo - 1e-12) and np.all(st.pose.dofs <= hi + 1e-12)


def test_stiffness_and_posture_are_undoable_settings_of_the_task(st):
    C.set_stiffness(st, "lowerback", 8.0)
    assert st.task().stiffness == {"lowerback": 8.0} and C.stiffness_of(st, "lowerback") == 8.0
    C.set_stiffness(st, "lowerback", None)
    assert C.stiffness_of(st, "lowerback") > C.stiffness_of(st, "lfemur")  # spine stiffer by default
    C.set_posture(st, 0.0)
    assert st.task().posture == 0.0


def test_set_and_assume_preferred_angle(st):
    skel = st.skeleton
    raised_left_foot(st)
    bd = bend_for(skel, "lfoot")
    bent = bend_angle(st.fk(), bd)
    assert bent > np.radians(30)
    assert C.set_preferred_angle(st) >= 1
    assert any(k.startswith("ltibia") for k in st.preferred)
    C.clear_handles(st)
    C.reset_rest(st)
    C.assume_preferred_angle(st)
    assert abs(bend_angle(st.fk(), bd) - bent) < np.radians(1)


def test_mirror_swaps_the_pose_and_the_handles(st):
    skel = st.skeleton
    raised_left_foot(st)
    left = st.fk().ends[skel.index("lfoot")].copy()
    C.mirror(st)
    fk = st.fk()
    right = fk.ends[skel.index("rfoot")]
    np.testing.assert_allclose([-right[0], right[1], right[2]], left, atol=1e-6)  # the plane is x = 0 here
    assert st.effector == "rfoot"
    assert {(g.bone, g.pinned) for g in st.handles} == {("lfoot", True), ("rfoot", False)}
    C.undo(st)
    np.testing.assert_allclose(st.fk().ends[skel.index("lfoot")], left)


def test_symmetric_mode_moves_the_other_hand_mirrored(st):
    skel = st.skeleton
    C.set_symmetric(st, True)
    drag(st, "lhand", -40, -60)
    fk = st.fk()
    lh, rh = fk.ends[skel.index("lhand")], fk.ends[skel.index("rhand")]
    np.testing.assert_allclose([-rh[0], rh[1], rh[2]], lh, atol=2e-3 * skel.height)
    assert np.linalg.norm(lh - forward_kinematics(skel, skel.rest_pose()).ends[skel.index("lhand")]) > 1.0


def test_handles_file_round_trip_and_errors(st, tmp_path):
    raised_left_foot(st)
    C.set_pole(st, "lfoot", st.fk().starts[st.skeleton.index("ltibia")] + np.array([3.0, 0.0, 5.0]))
    C.set_root_motion(st, "translate")
    path = tmp_path / "handles.json"
    C.save_handles(st, path)
    saved = json.loads(path.read_text())
    assert saved["root"] == "translate" and {h["bone"] for h in saved["handles"]} == {"lfoot", "rfoot"}
    task = st.task()
    C.clear_handles(st)
    C.set_root_motion(st, "none")
    C.load_handles(st, path)
    assert st.task().handles == task.handles and st.root_motion is RootMotion.TRANSLATE
    bad = tmp_path / "bad.json"
    bad.write_text(path.read_text().replace('"lfoot"', '"nosuchbone"'))
    with pytest.raises(IkposeError, match="nosuchbone"):
        C.load_handles(st, bad)
    assert st.task().handles == task.handles  # nothing changed
    with pytest.raises(IkposeError, match=r"missing\.json: cannot read file: No such file"):
        C.load_handles(st, tmp_path / "missing.json")
    with pytest.raises(IkposeError, match="nofolder"):
        C.save_handles(st, tmp_path / "nofolder" / "h.json")
    assert C.save_handles(st, path) == str(path)


def test_without_the_aids_there_are_no_automatic_poles(st):
    C.set_aids(st, False)
    C.toggle_pin(st, "rfoot")
    drag(st, "lfoot", 0, -110)  # the bare method from a straight knee: it may not get there
    assert st.stats.reason and st.poles == {} and state_dict(st)["posing"]["aids"] is False


def test_a_drag_loop_in_the_app_returns_the_pose_it_began_with(st):
    """Drag the hand round a circle and back (one drag, as a user would): every dof is
    back within a degree, the spine and the head never moved."""
    skel = st.skeleton
    rest = st.pose.copy()
    px, _ = C.bone_pixels(st)
    x, y = px[skel.index("lhand")]
    C.begin_drag(st, "lhand", x, y)
    for k in range(1, 25):
        th = 2 * np.pi * k / 24
        C.move_drag(st, x + 60 * (np.cos(th) - 1), y - 60 * np.sin(th))
        settle(st, 5)
    C.end_drag(st)
    settle(st)
    assert np.degrees(np.max(np.abs(st.pose.dofs - rest.dofs))) < 1.0
    head = skel.index("head")
    np.testing.assert_allclose(st.fk().ends[head], forward_kinematics(skel, rest).ends[head], atol=1e-9)


def test_compare_runs_one_method_with_and_without_the_aids(st):
    """Compare mode can race a method against its bare self, and says which is which."""
    C.compare_start(st, ["dls", "dls"])
    C.set_run_aids(st, 1, False)
    assert C.run_label(st, 0) == "DLS" and C.run_label(st, 1) == "DLS (bare)"
    drag(st, "lhand", -150, 0)  # across the chest: the straight elbow has to fold
    a, b = st.compare.runs
    assert not np.allclose(a.pose.dofs, b.pose.dofs)
    assert [r["aids"] for r in state_dict(st)["compare"]["runs"]] == [True, False]


def test_the_twist_turns_the_knee_about_the_hip_to_foot_line(st):
    skel = st.skeleton
    raised_left_foot(st)
    bd = bend_for(skel, "lfoot")
    before = knee_side(st.fk(), bd)
    foot = st.fk().ends[skel.index("lfoot")].copy()
    C.set_twist(st, "lfoot", 40.0)
    settle(st)
    after = knee_side(st.fk(), bd)
    assert np.degrees(np.arccos(np.clip(before @ after, -1, 1))) > 20.0
    assert np.linalg.norm(st.fk().ends[skel.index("lfoot")] - foot) <= 1e-3 * skel.height


def test_opening_another_skeleton_starts_its_posing_afresh(st):
    """Preferred angles and stiffness name the old skeleton's dofs and bones: a new skeleton
    does not inherit them (its first drag would fail on a dof it does not have)."""

    raised_left_foot(st)
    C.set_preferred_angle(st)
    C.set_stiffness(st, "lowerback", 6.0)
    from conftest import need_mocap

    other = need_mocap("bvh/imusim_16_15.bvh")
    C.load_skeleton_file(st, str(other))
    assert st.preferred == {} and st.stiffness == {} and st.poles == {}
    bone = next(n for n in st.skeleton.names if "hand" in n.lower() or "wrist" in n.lower())
    drag(st, bone, -30, -30)
    assert st.stats.reason and not [m for m in st.messages if m.kind == "error"]
    C.undo(st)  # the drag
    C.undo(st)  # the load: back to the first skeleton with its posing options
    assert st.stiffness == {"lowerback": 6.0} and st.preferred


def test_the_default_file_names_follow_the_skeleton(st, tmp_path):
    from ikpose.app.gui.ui import UiState, default_save_path
    from ikpose.app.recording import RecordingController

    ui = UiState.for_state(st, RecordingController())
    assert ui.save_path.endswith("ikpose_humanoid_pose.amc") and ui.task_path.endswith("ikpose_humanoid_handles.json")
    st.skeleton_path = str(tmp_path / "other.asf")
    ui.follow_skeleton(st)
    assert ui.save_path == default_save_path(st) and ui.task_path.endswith("other_handles.json")
    ui.save_path = str(tmp_path / "mine.amc")  # typed by the user: kept
    st.skeleton_path = str(tmp_path / "third.asf")
    ui.follow_skeleton(st)
    assert ui.save_path == str(tmp_path / "mine.amc") and ui.task_path.endswith("third_handles.json")


def test_esc_cancels_a_drag_with_nothing_to_redo(st):
    from ikpose.app import input as I

    before = st.pose.copy()
    px, _ = C.bone_pixels(st)
    x, y = px[st.skeleton.index("lhand")]
    C.begin_drag(st, "lhand", x, y)
    C.move_drag(st, x - 40, y - 40)
    settle(st)
    assert not np.allclose(st.pose.dofs, before.dofs)
    held = I.InputFrame(pos=(x - 40, y - 40), down=(True, False, False), keys=(I.KeyPress("escape"),))
    I.handle(st, held, I.InputState())  # Esc with the button still down
    assert st.drag is None and np.array_equal(st.pose.dofs, before.dofs)
    assert st.history.redo_count == 0 and len(st.history) == 0


def test_selecting_another_bone_keeps_a_handle_with_a_placed_pole_and_says_so(st):
    raised_left_foot(st)
    pole = st.poles["lfoot"] + np.array([2.0, 0.0, 0.0])
    C.set_pole(st, "lfoot", pole)
    settle(st)
    C.select(st, "lhand")
    g = st.handle_for("lfoot")
    assert "lfoot" in st.status and g is not None and g.pinned and np.allclose(g.pole, pole)

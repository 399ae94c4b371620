"""The first session's interaction faults, in the GUI's model (no GL):
one slider drag is one undo step, handles stay until deleted, the gizmo pivots at the joint,
a pole drag keeps the foot's turn, incremental restarts do not fling the limb, a crouch keeps
the feet planted, and the polish list's model parts."""

from __future__ import annotations

import numpy as np

from conftest import drag, settle
from ikpose.app import commands as C
from ikpose.app import solving


def _slide(st, set_value, values, *, held=True):
    """A slider dragged through ``values``: the GUI's frames (the widget changes the value, the
    frame's solve runs, the app says whether a widget is held)."""
    for v in values:
        set_value(v)
        C.hold_widget(st, held)
        settle(st, 3)
    C.hold_widget(st, False)
    settle(st)


def test_one_slider_drag_is_one_undo_step_for_every_slider(st):
    """Twist, posture, stiffness, a solver option and a handle's weight: ten changes of one held
    slider leave one undo step, and one Ctrl+Z gives back the pose from before the grab."""
    drag(st, "lhand", -40, -60)
    sliders = [
        ("twist", lambda v: C.set_twist(st, "lhand", v), np.linspace(8, 80, 10)),
        ("posture", lambda v: C.set_posture(st, v), np.linspace(0.9, 0.0, 10)),
        ("stiffness", lambda v: C.set_stiffness(st, "lhumerus", v), np.linspace(2.0, 9.0, 10)),
        ("damping", lambda v: C.set_settings(st, damping=v), np.geomspace(0.05, 2.0, 10)),
        ("weight", lambda v: C.set_handle_weight(st, "lhand", v), np.geomspace(2.0, 0.02, 10)),
    ]
    for name, set_value, values in sliders:
        before, steps = st.pose.copy(), len(st.history)
        _slide(st, set_value, values)
        assert len(st.history) <= steps + 1, f"{name}: {len(st.history) - steps} undo steps for one drag"
        if not np.allclose(st.pose.dofs, before.dofs, atol=1e-6):
            assert len(st.history) == steps + 1, name
            C.undo(st)
            assert np.allclose(st.pose.dofs, before.dofs, atol=1e-9), name
    # not held (a typed value, a key), each change is its own step as before
    steps = len(st.history)
    for v in (20.0, 40.0):
        C.set_twist(st, "lhand", v)
        settle(st)
    assert len(st.history) == steps + 2


def test_selecting_another_bone_keeps_the_previous_limbs_handle_until_deleted(st):
    """A hand dragged, its pole twisted, then the other hand dragged: the first hand's handle
    stays (pinned, its twist kept) and its hand does not move; Delete takes it away (one undo
    step), and R deletes every handle."""
    drag(st, "lhand", -40, -60)
    C.set_twist(st, "lhand", 30.0)
    settle(st)
    held = st.fk().ends[st.skeleton.index("lhand")].copy()
    drag(st, "rhand", 40, -60)
    g = st.handle_for("lhand")
    assert g is not None and g.pinned and g.twist == 30.0
    assert np.linalg.norm(st.fk().ends[st.skeleton.index("lhand")] - held) < 1e-3 * st.skeleton.height
    assert st.handle_for("rhand") is not None
    steps = len(st.history)
    assert C.delete_handle(st, "lhand") and st.handle_for("lhand") is None and len(st.history) == steps + 1
    C.undo(st)
    assert st.handle_for("lhand") is not None
    assert not C.delete_handle(st, "lfemur")  # no handle there: nothing happens, the status says so
    assert "no handle" in st.status
    C.reset_rest(st)
    assert st.handles == []


def test_delete_and_x_keys_delete_the_hovered_handle(st):
    from ikpose.app import input as I

    drag(st, "lhand", -40, -60)
    drag(st, "rhand", 40, -60)
    px, _ = C.bone_pixels(st)
    ist = I.InputState()
    at_hand = tuple(float(v) for v in px[st.skeleton.index("lhand")])
    I.handle(st, I.InputFrame(pos=at_hand, keys=(I.KeyPress("x", False, False),)), ist)
    assert st.handle_for("lhand") is None and st.handle_for("rhand") is not None
    I.handle(st, I.InputFrame(pos=(260.0, 30.0), keys=(I.KeyPress("delete", False, False),)), ist)
    assert st.handle_for("rhand") is None


def test_the_gizmo_turns_a_held_hand_about_its_wrist(st):
    """A held hand turned 40 degrees by the rotate gizmo (begin_turn, turn_handle) pivots about
    its joint: the wrist stays (the issue saw the elbow and wrist shift: it pivoted about the
    hand's far end) and the hand takes the turn."""
    from ikpose.core.rotations import axis_angle_matrix, rotation_angle

    skel = st.skeleton
    b = skel.index("lhand")
    drag(st, "lhand", -30, -50)
    C.hold_orientation(st, "lhand", True)
    settle(st)
    fk0 = st.fk()
    wrist0, elbow0 = fk0.starts[b].copy(), fk0.starts[skel.index("lradius")].copy()
    C.begin_turn(st, "lhand")
    for k in range(1, 9):  # the ring dragged round in steps
        r = axis_angle_matrix(np.array([0.0, 0.0, 1.0]), np.radians(5.0 * k)) @ fk0.R_world[b]
        C.turn_handle(st, "lhand", r)
        settle(st, 5)
    settle(st)
    fk = st.fk()
    h = skel.height
    assert np.linalg.norm(fk.starts[b] - wrist0) < 2e-3 * h, np.linalg.norm(fk.starts[b] - wrist0) / h
    assert np.linalg.norm(fk.starts[skel.index("lradius")] - elbow0) < 5e-3 * h
    assert np.degrees(rotation_angle(fk.R_world[b] @ r.T)) < 4.0  # it turned with the ring


def _toes(st):
    """The left foot's direction (unit, world): where its toes point."""
    fk = st.fk()
    b = st.skeleton.index("lfoot")
    d = fk.ends[b] - fk.starts[b]
    return d / np.linalg.norm(d)


def test_dragging_a_legs_pole_keeps_the_foot_turned_as_it_was(st):
    """The pole marker of a raised leg dragged 200 px sideways: the knee swings round (about 30
    degrees), the foot's target holds, and its toes keep their way as far as the two-dof ankle
    can: before, they swung 15 degrees with it; now about 5."""
    from ikpose.posing import bend_for
    from ikpose.posing.preferred import knee_side

    C.toggle_pin(st, "rfoot")
    drag(st, "lfoot", 0, -110)
    skel = st.skeleton
    bd = bend_for(skel, "lfoot")
    knee0, toes0 = knee_side(st.fk(), bd), _toes(st)
    x, y, w, h = C.view_rects(st)[0]
    p, _ = st.camera.project(np.asarray(st.poles["lfoot"])[None], w, h)
    px, py = p[0, 0] + x, p[0, 1] + y
    assert C.click(st, px, py) == "lfoot" and st.drag.kind == "pole"
    for k in range(1, 21):
        C.move_drag(st, px + 10 * k, py)
        settle(st, 3)
    C.end_drag(st)
    settle(st)
    swung = np.degrees(np.arccos(np.clip(knee_side(st.fk(), bd) @ knee0, -1, 1)))
    turned = np.degrees(np.arccos(np.clip(_toes(st) @ toes0, -1, 1)))
    assert swung > 25.0, swung  # the knee follows the pole first
    assert turned < 0.25 * swung, (swung, turned)  # before: 15.2 degrees of toes for 32.2 of knee
    assert st.handle_for("lfoot").orientation is None  # the handle itself is unchanged: only the drag kept the turn


def test_incremental_mode_never_shows_a_restart_jump(st):
    """A hand sent in front of the chest in incremental mode (one step a frame) stalls short of
    its target; the kernel then nudges or restarts from a perturbed pose. The issue saw the
    error go 1.8 -> 18 -> 8.8 -> 1.8 on screen; the shown pose never jumps away from the best
    one so far (its error at most 1.25x the best), and the pose that stays is the best."""
    from ikpose.app.state import Mode

    C.set_mode(st, Mode.INCREMENTAL)
    C.select(st, "lhand")
    C.set_target(st, "lhand", np.array([0.0, 12.0, 12.0]))
    shown = []
    for _ in range(300):
        if not solving.advance(st):
            break
        shown.append(st.stats.error)
    shown = np.array(shown)
    assert len(shown) > 10
    best = np.minimum.accumulate(shown)
    assert (shown <= 1.25 * best + 1e-9).all(), shown.round(3).tolist()
    assert shown[-1] <= 1.05 * shown.min()


def test_a_deep_crouch_with_both_feet_pinned_keeps_them_flat_and_in_place(st):
    """Both feet pinned, the hips dragged down 150 px (two thirds of a leg): the issue saw the
    feet slide 0.15 units and the toes lift under an upright trunk. The pins hold (in place
    and flat), the hips go back and the trunk leans forward over the feet, and the status
    says what gave way."""
    from ikpose.core.fk import forward_kinematics
    from ikpose.core.rotations import rotation_angle

    skel = st.skeleton
    C.set_view(st, "left")
    C.frame_all(st)
    C.toggle_pin(st, "lfoot")
    C.toggle_pin(st, "rfoot")
    fk0 = st.fk()
    feet = {b: (fk0.ends[skel.index(b)].copy(), fk0.R_world[skel.index(b)].copy()) for b in ("lfoot", "rfoot")}
    drag(st, "root", 0, 150)
    fk = st.fk()
    leg = float(skel.lengths[skel.index("lfemur")] + skel.lengths[skel.index("ltibia")])
    drop = forward_kinematics(skel, skel.rest_pose()).starts[0][1] - fk.starts[0][1]
    assert drop > 0.4 * leg, drop / leg
    for b, (end, rot) in feet.items():
        i = skel.index(b)
        assert np.linalg.norm(fk.ends[i] - end) < 1e-3 * skel.height, (b, np.linalg.norm(fk.ends[i] - end))
        assert np.degrees(rotation_angle(fk.R_world[i] @ rot.T)) < 1.0, b
    # the character faces +z: the hips went back, the chest is ahead of them
    assert fk.starts[0][2] < fk0.starts[0][2] - 0.05 * leg
    chest = fk.ends[skel.index("upperback")]
    assert chest[2] > fk.starts[0][2] + 0.1 * leg
    assert "pinned feet hold" in st.status


# -- the polish list (item 25) ----------------------------------------------------------------

def _motion(st, path, first, frames=3):
    """A small AMC of ``st``'s skeleton numbered from ``first``."""
    import ikpose

    poses = ikpose.Pose(np.tile(st.skeleton.rest.root_translation, (frames, 1)),
                        np.zeros((frames, st.skeleton.n_dofs)))
    poses.dofs[:, st.skeleton.dof_index("ltibia.rx")] = np.linspace(0.1, 0.5, frames)
    ikpose.save_motion(path, st.skeleton, poses)
    text = path.read_text().splitlines()
    n = 0
    for i, line in enumerate(text):  # renumber the frames from `first`
        if line.strip().isdigit():
            text[i] = str(first + n)
            n += 1
    path.write_text("\n".join(text) + "\n")
    return path


def test_a_new_motion_starts_at_its_first_frame_and_loads_say_what_they_loaded(st, tmp_path):
    a, b = _motion(st, tmp_path / "a.amc", 1, 40), _motion(st, tmp_path / "b.amc", 100, 3)
    C.load_motion_field(st, a, 30, typed=True)  # frame 30 typed for a
    assert st.frame == 30 and "40 frames" in st.messages[-1].text and "showing frame 30" in st.messages[-1].text
    C.load_motion_field(st, b, 30)  # another file, the field still at a's 30: b's own first frame
    assert st.frame == 100 and "b.amc" in st.messages[-1].text


def test_return_in_the_path_field_then_a_click_loads_once(st, tmp_path):
    a = _motion(st, tmp_path / "a.amc", 1, 5)
    C.load_motion_field(st, a, 2, typed=True)
    drag(st, "lhand", -30, -40)
    steps, pose = len(st.history), st.pose.copy()
    C.load_motion_field(st, a, 2)  # the click after Return: not a second load over the edit
    assert len(st.history) == steps and np.array_equal(st.pose.dofs, pose.dofs)
    assert "loaded already" in st.messages[-1].text
    C.load_motion_field(st, a, 3)
    assert st.frame == 3  # another frame loads


def test_a_bvh_skeleton_fills_the_motion_field_with_its_file(st, tmp_path):
    from ikpose.app.gui.ui import UiState
    from ikpose.app.recording import RecordingController
    from ikpose.formats.bvh import write_bvh
    from ikpose.formats.bvh_export import skeleton_to_bvh

    path = tmp_path / "walk.bvh"
    write_bvh(skeleton_to_bvh(st.skeleton, st.skeleton.rest_pose()), path)
    ui = UiState.for_state(st, RecordingController())
    C.load_skeleton_file(st, path)
    assert "walk.bvh" in st.messages[-1].text
    ui.follow_motion(st)
    assert ui.amc_path == str(path) and ui.amc_frame == st.frame


def test_a_mirrored_handle_keeps_its_pole_marker(st):
    drag(st, "lfoot", 0, -80)
    assert "lfoot" in st.poles
    C.mirror(st)
    assert "rfoot" in st.poles and "lfoot" not in st.poles
    assert st.poles["rfoot"][0] * st.fk().ends[st.skeleton.index("rfoot")][0] > 0  # on the right side now


def test_no_minus_zero_degrees_and_a_zero_max_angle_says_no_limit():
    from ikpose.app.gui.widgets import TWIST_DEG_PER_PX, shown_value
    from ikpose.solvers.methods import MAX_ANGLE, STEP

    assert f"{shown_value(-0.0):.1f} deg" == "0.0 deg" and f"{shown_value(-0.04):.1f} deg" == "0.0 deg"
    assert shown_value(-0.2) == -0.2
    assert MAX_ANGLE.widget_format(0.0) == "no limit" and MAX_ANGLE.widget_format(10.0) == MAX_ANGLE.fmt
    assert STEP.widget_format(0.0) == STEP.fmt
    assert 60 * TWIST_DEG_PER_PX <= 20.0  # the twist was 80 degrees for 60 pixels


def test_open_skeleton_opens_bvh_too():
    from ikpose.app.gui.panels.dialogs import FILTERS
    from ikpose.app.gui.panels.skeleton import OPEN_LABEL

    assert OPEN_LABEL == "Open skeleton" and "*.bvh" in FILTERS["asf"][1]


def test_every_method_drags_in_both_modes(st):
    """Each catalogue method solves a hand drag in converge and in incremental mode (the
    Jacobian methods' solver was built with a keyword the registry does not take)."""
    from ikpose.app.state import Mode
    from ikpose.solvers.methods import method_keys

    for mode in (Mode.CONVERGE, Mode.INCREMENTAL):
        for key in method_keys():
            C.set_mode(st, mode)
            st.method = key
            C.select(st, "lhand")
            C.set_target(st, "lhand", C.end_position(st, "lhand") + np.array([-2.0, 2.0, 1.0]))
            settle(st, 20)
            assert not [m for m in st.messages if m.kind == "error"], (mode, key, st.messages[-1].text)
            C.reset_rest(st)

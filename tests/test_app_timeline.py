"""The app's timeline model (GL-free): keys from the pose on screen, scrubbing, playback at the
animation's fps, loops, auto-key, plants from the Constraints list, undo, the state file."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import need_mocap
from ikpose.anim import load_animation
from ikpose.app import commands as C
from ikpose.app import timeline as T
from ikpose.app import timeline_files as TF
from ikpose.app.statefile import state_dict
from ikpose.errors import IkposeError, WriteError
from ikpose.formats.loading import load_skeleton
from ikpose.posing.handles import Handle

WALK = Path(__file__).resolve().parents[1] / "docs" / "animation" / "walk.json"


@pytest.fixture()
def walk():
    anim = load_animation(WALK)
    st = C.new_state(anim.skeleton, skeleton_path=anim.skeleton_path)
    T.start(st, anim, path=str(WALK))
    return st


@pytest.fixture()
def clip_state():
    skel = load_skeleton(need_mocap("cmu/16.asf"))
    st = C.new_state(skel, skeleton_path=str(skel.path))
    C.load_amc_file(st, need_mocap("cmu/16_15.amc"))
    return st


def q(pose):
    return np.concatenate([pose.dofs, pose.root_translation])


def test_opening_a_motion_makes_it_the_base_of_a_new_animation(clip_state):
    st = clip_state
    tl = st.timeline
    assert tl is not None and tl.anim.base is st.motion and (tl.anim.first, tl.anim.last) == (1, 471)
    assert tl.anim.fps == 120.0 and not tl.anim.keys
    T.show(st, 200)
    assert np.array_equal(q(st.pose), q(st.motion.poses[199]))  # no keys: the clip's own frame
    C.show_motion_frame(st, 300)
    assert tl.frame == 300


def test_keys_scrub_and_delete(walk):
    st = walk
    tl = st.timeline
    T.show(st, 6)
    p6 = st.pose.copy()
    st.pose.dofs[st.skeleton.dof_index("lhumerus.rx")] += 0.3
    edited = q(st.pose)
    T.insert_key(st)
    assert 6 in tl.key_frames
    T.show(st, 1)
    T.show(st, 6)
    assert np.allclose(q(st.pose), edited, atol=1e-12)  # the key is exact at its frame
    C.undo(st)  # back to before the key: the edit on screen, not keyed
    assert 6 not in st.timeline.key_frames
    T.show(st, 6)
    assert np.allclose(q(st.pose), q(p6))
    C.redo(st)
    assert 6 in st.timeline.key_frames
    T.delete_key(st)
    assert 6 not in st.timeline.key_frames


def test_shift_i_keys_only_the_selected_bone(walk):
    st = walk
    T.show(st, 15)
    with pytest.raises(IkposeError, match="select one first"):  # nothing selected: says so
        T.insert_key(st, bone_only=True)
    C.select(st, "lhumerus")
    st.pose.dofs[st.skeleton.dof_index("lhumerus.rx")] += 0.2
    T.insert_key(st, bone_only=True)
    k = st.timeline.anim.key_at(15)
    assert k.bones == frozenset({"lhumerus"})


def test_playback_advances_at_the_fps_and_loops(walk):
    st = walk
    tl = st.timeline
    T.toggle_play(st)
    for _ in range(30):
        T.tick(st, 1 / 60)  # 30 frames of a 60 Hz app: 15 animation frames at 30 fps
    assert tl.frame == 1 + 15
    for _ in range(60):
        T.tick(st, 1 / 60)
    assert tl.frame == 1 + (45 % 41)  # past the last frame it loops to the first
    T.set_option(st, loop=False)
    for _ in range(200):
        T.tick(st, 1 / 60)
    assert tl.frame == 41 and not tl.playing


def test_keys_jump_and_frames_step(walk):
    st = walk
    T.jump_key(st, 1)
    assert st.timeline.frame == 11
    T.jump_key(st, 1)
    T.jump_key(st, -1)
    assert st.timeline.frame == 11
    T.step(st, -3)
    assert st.timeline.frame == 8
    T.to_end(st, True)
    assert st.timeline.frame == 41
    T.step(st, 5)
    assert st.timeline.frame == 41


def test_auto_key_keys_an_edit_once_it_rests(walk):
    st = walk
    T.set_option(st, auto_key=True)
    T.show(st, 26)
    T.tick(st, 0.0)
    assert 26 not in st.timeline.key_frames  # nothing edited: no key
    st.pose.dofs[st.skeleton.dof_index("rfemur.rx")] -= 0.2
    st.solve_pending = True
    T.tick(st, 0.0)
    assert 26 not in st.timeline.key_frames  # still solving
    st.solve_pending = False
    T.tick(st, 0.0)
    assert 26 in st.timeline.key_frames


def test_move_key_and_interpolation(walk):
    st = walk
    T.move_key(st, 11, 13)
    assert st.timeline.key_frames == [1, 13, 21, 31, 41]
    with pytest.raises(IkposeError, match="frame 21 has a key already"):  # onto another key: refused
        T.move_key(st, 13, 21)
    assert st.timeline.key_frames == [1, 13, 21, 31, 41]
    with pytest.raises(IkposeError, match="key 13"):
        T.set_key(st, 13, interpolation="bouncy")
    T.set_key(st, 13, interpolation="step")
    T.show(st, 17)
    assert np.array_equal(q(st.pose), st.timeline.anim.key_at(13).state)  # step holds


def test_plant_from_the_constraints_list_and_the_state_file(clip_state):
    st = clip_state
    T.show(st, 10)
    T.add_plant(st, "lfoot", 45, 8)
    tl = st.timeline
    assert [(c.bone, c.frames, c.blend) for c in tl.anim.constraints] == [("lfoot", (10, 45), 8)]
    T.show(st, 30)
    end = st.fk().ends[st.skeleton.index("lfoot")]
    T.show(st, 10)
    assert np.linalg.norm(st.fk().ends[st.skeleton.index("lfoot")] - end) <= 1e-4 * st.skeleton.height
    d = state_dict(st)["timeline"]
    assert d["frame"] == 10 and d["first"] == 1 and d["last"] == 471 and d["fps"] == 120.0
    assert d["playing"] is False and d["keys"] == []
    assert d["constraints"] == [{"kind": "plant", "bone": "lfoot", "frames": [10, 45], "blend": 8}]
    with pytest.raises(IkposeError, match="overlaps"):  # overlapping the first on one bone: refused
        T.add_plant(st, "lfoot", 50)
    assert len(st.timeline.anim.constraints) == 1


def test_an_edit_of_the_clip_fades_in_and_rebakes_only_its_reach(clip_state, tmp_path):
    st = clip_state
    tl = st.timeline
    tl.cache.all()
    before = tl.cache.rebaked
    T.show(st, 250)
    st.pose.root_translation[1] -= 2.0  # the hips lowered on frame 250
    T.insert_key(st)
    T.show(st, 251)
    assert tl.cache.rebaked - before <= 2 * 12 + 1  # the key's fades, not the whole clip
    base = st.motion.poses
    for f in (230, 237, 238, 263, 270):  # outside its blend: the clip, bit for bit
        T.show(st, f)
        assert np.array_equal(st.pose.root_translation, base.root_translation[f - 1])
    ys = []
    for f in range(236, 265):
        T.show(st, f)
        ys.append(st.pose.root_translation[1] - base.root_translation[f - 1, 1])
    assert min(ys) == pytest.approx(-2.0) and np.max(np.abs(np.diff(ys))) < 0.3  # eases in and out
    assert TF.export_baked(st, tmp_path / "out.bvh") == str(tmp_path / "out.bvh")
    assert (tmp_path / "out.bvh").stat().st_size > 1000
    assert TF.save_animation(st, tmp_path / "a.json") == str(tmp_path / "a.json")
    again = load_animation(tmp_path / "a.json")
    assert again.key_at(250) is not None and again.base_path.endswith("16_15.amc")


def test_animation_file_commands_raise_typed_errors_and_change_nothing(st, tmp_path):
    with pytest.raises(IkposeError, match="no animation to save"):
        TF.save_animation(st, tmp_path / "a.json")
    with pytest.raises(IkposeError, match="no animation to export"):
        TF.export_baked(st, tmp_path / "a.bvh")
    with pytest.raises(IkposeError, match="missing.json"):
        TF.open_animation(st, tmp_path / "missing.json")
    assert st.timeline is None and not st.messages and len(st.history) == 0
    TF.new_animation(st)
    (tmp_path / "dir.json").mkdir()
    with pytest.raises(WriteError, match="dir.json"):
        TF.save_animation(st, tmp_path / "dir.json")
    assert st.timeline.path is None


def test_hold_a_bone_at_its_handle_target_from_the_constraints_list(clip_state):
    st = clip_state
    T.show(st, 100)
    hand = st.skeleton.index("rhand")
    start = st.fk().ends[hand].copy()
    target = start + np.array([0.0, 0.15, 0.1]) * st.skeleton.height  # raised and forward
    st.put(Handle("rhand", target=tuple(target)))
    T.add_goal(st, "rhand", 140, 6)
    (c,) = st.timeline.anim.constraints
    assert (c.kind.value, c.bone, c.frames, c.blend) == ("goal", "rhand", (100, 140), 6)
    assert np.allclose(c.target, target)
    moved = []
    for f in (100, 120, 140):  # held inside its range, whatever the clip does with the hand
        T.show(st, f)
        moved.append(np.linalg.norm(st.fk().ends[hand] - target))
    assert max(moved) <= 1e-3 * st.skeleton.height
    T.show(st, 160)  # after the fade: the clip's hand again
    assert np.linalg.norm(st.fk().ends[hand] - target) > 0.05 * st.skeleton.height
    assert state_dict(st)["timeline"]["constraints"][0]["target"] == pytest.approx(list(target))
    st.handles.clear()
    T.add_goal(st, "lhand", 220)  # no handle: held where it is now
    assert np.allclose(st.timeline.anim.constraints[1].target, st.fk().ends[st.skeleton.index("lhand")], atol=1e-6)

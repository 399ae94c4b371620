"""The app and BVH: opening a BVH (hierarchy and frames), "Export BVH" of the pose or the
motion, from the commands and from a real click in the File menu (headless app)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

import ikpose
from conftest import MOCAP, SRC
from ikpose.app import commands as C
from ikpose.core.fk import forward_kinematics
from ikpose.errors import IkposeError, WriteError
from ikpose.formats.bvh_export import bvh_joint_points
from ikpose.formats.bvh_fk import bvh_fk
from ikpose.formats.bvh_parse import read_bvh


def test_open_a_bvh_in_the_app(st):
    bvh = MOCAP / "bvh" / "imusim_16_15.bvh"
    if not bvh.is_file():
        pytest.skip(f"shared mocap data not found at {MOCAP}")
    C.load_skeleton_file(st, bvh)
    assert st.skeleton.n_bones == 31 and len(st.motion) == 471 and st.frame == 1
    src = st.skeleton.source
    fk = forward_kinematics(st.skeleton, st.pose)
    ours = np.array([(fk.ends if e else fk.starts)[b] for b, e in zip(src.joint_bone, src.joint_at_end, strict=False)])
    np.testing.assert_allclose(ours, bvh_fk(src.bvh, 0)[0], atol=1e-9)
    C.load_amc_file(st, bvh, 200)  # its frames are also its motion file
    np.testing.assert_allclose(st.pose.dofs, st.motion.pose_at(200).dofs)
    bad = st.skeleton
    with pytest.raises(IkposeError, match="16_15.amc.bvh"):  # missing: nothing changes
        C.load_skeleton_file(st, MOCAP / "cmu" / "16_15.amc.bvh")
    assert st.skeleton is bad


def test_export_bvh_of_the_pose_and_the_motion(st, tmp_path, monkeypatch, default_asf):
    monkeypatch.chdir(tmp_path)
    st.pose.dofs[st.skeleton.dof_index("lfemur.rx")] = -0.7
    first = C.export_bvh(st)
    second = C.export_bvh(st)
    # the second export never overwrites the first
    assert first.endswith("ikpose_humanoid_pose.bvh") and second.endswith("ikpose_humanoid_pose_2.bvh")
    bvh = read_bvh(first)
    assert bvh.n_frames == 1
    fk = forward_kinematics(st.skeleton, st.pose)
    ours = np.array([(fk.ends if e else fk.starts)[b] for b, e in bvh_joint_points(st.skeleton)])
    np.testing.assert_allclose(bvh_fk(bvh)[0], ours, atol=1e-9)
    with pytest.raises(IkposeError, match="no motion"):
        C.export_bvh(st, motion=True)
    amc = tmp_path / "m.amc"
    poses = ikpose.Pose(np.tile(st.pose.root_translation, (5, 1)), np.tile(st.pose.dofs, (5, 1)))
    poses.dofs[:, 0] = np.linspace(0, 1, 5)
    ikpose.save_motion(amc, st.skeleton, poses)
    C.load_amc_file(st, amc)
    out = C.export_bvh(st, motion=True)
    assert out.endswith("m.bvh") and read_bvh(out).n_frames == 5
    (tmp_path / "dir.bvh").mkdir()
    with pytest.raises(WriteError, match="not a regular file"):
        C.export_bvh(st, tmp_path / "dir.bvh")


def test_export_bvh_from_the_file_menu(tmp_path):
    """A real click: File > Export BVH > Current pose, in the headless app."""
    code = """
import sys
sys.argv = ["ikpose"]
from imgui_bundle import imgui
from ikpose.app import commands as C
from ikpose.app.gui.main import App, AppOptions
from ikpose.formats.resources import default_skeleton_path
from ikpose.formats.loading import load_skeleton
state = C.new_state(load_skeleton(default_skeleton_path()), window=(1000, 560))
# File (18, 10) > Export BVH (60-70, 98) > Current pose (290, 99), pixels of the 15 px UI font
steps = {3: (18, 10), 4: "down", 5: "up", 7: (60, 98), 8: (70, 98), 11: (200, 98), 12: (290, 99), 14: "down", 15: "up"}
def hook(app, frame):
    import glfw
    s = steps.get(frame)
    if isinstance(s, tuple):
        glfw.set_cursor_pos(app.window, *s)
        imgui.get_io().add_mouse_pos_event(*s)
    elif s is not None:
        imgui.get_io().add_mouse_button_event(0, s == "down")
    if frame == 19:
        print("MESSAGE", app.state.messages[-1].text if app.state.messages else None, flush=True)
app = App(state, AppOptions(size=(1000, 560), headless=True, frames=20, msaa=0, script=hook))
C.frame_all(state)
raise SystemExit(app.run())
"""
    r = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=dict(os.environ, PYTHONPATH=str(SRC)),
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr[-2000:]
    out = tmp_path / "ikpose_humanoid_pose.bvh"
    assert out.is_file(), r.stdout + r.stderr[-1000:]
    assert f"exported the pose as BVH to {out}" in r.stdout
    assert read_bvh(out).n_frames == 1

"""BVH both ways: ASF/AMC -> BVH (formats/bvh_export) and BVH -> Skeleton + poses
(formats/bvh_skeleton), each checked against the other side's forward kinematics."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

import ikpose
from conftest import AMC_PAIRS, MOCAP, mocap_params, need_mocap
from ikpose.core.fk import forward_kinematics
from ikpose.errors import BvhError, IkposeError
from ikpose.formats.bvh import format_bvh
from ikpose.formats.bvh_export import bvh_joint_points, skeleton_to_bvh
from ikpose.formats.bvh_fk import bvh_fk
from ikpose.formats.bvh_parse import parse_bvh
from ikpose.formats.bvh_skeleton import BvhMotion, bvh_poses, compile_bvh

SHARED_BVH = MOCAP / "bvh" / "imusim_16_15.bvh"


def _points(fk, pairs):
    """FK positions ``(F, n_points, 3)`` at (bone, at_end) pairs."""
    starts = np.asarray(fk.starts).reshape(-1, fk.starts.shape[-2], 3)
    ends = np.asarray(fk.ends).reshape(-1, fk.ends.shape[-2], 3)
    return np.stack([(ends if at_end else starts)[:, b] for b, at_end in pairs], axis=1)


def _random_poses(skel, n, seed):
    rng = np.random.default_rng(seed)
    lo = np.clip(skel.limits[:, 0], -math.pi, math.pi)
    hi = np.clip(skel.limits[:, 1], -math.pi, math.pi)
    dofs = lo + (hi - lo) * rng.uniform(size=(n, skel.n_dofs))
    root = skel.rest.root_translation + rng.normal(size=(n, 3)) * skel.height * 0.1
    return ikpose.Pose(root, dofs)


# ----------------------------------------------------------------------------- BVH -> skeleton


def test_shared_bvh_opens_as_skeleton_and_motion_with_its_own_fk():
    need_mocap()
    skel = ikpose.load_skeleton(SHARED_BVH)
    motion = ikpose.load_motion(SHARED_BVH, skel)
    assert isinstance(motion, BvhMotion) and len(motion) == 471
    assert motion.frame_numbers[0] == 1 and motion.frame_time == pytest.approx(1 / 120, rel=1e-4)
    src = skel.source
    ours = _points(forward_kinematics(skel, motion.poses), zip(src.joint_bone, src.joint_at_end, strict=False))
    theirs = bvh_fk(src.bvh)
    assert ours.shape == theirs.shape == (471, src.bvh.n_joints, 3)
    assert np.abs(ours - theirs).max() <= 1e-9 * skel.height
    # every channel is a dof: 3 rotation dofs per joint (applied order = listing reversed), root translation
    lay = skel.layout
    assert skel.dof_tokens[skel.index("ltibia")] == ("ry", "rx", "rz")  # CHANNELS Zrotation Xrotation Yrotation
    assert np.isinf(skel.limits).all()
    assert skel.n_dofs == sum(len([c for c in j.channels if c.endswith("rotation")]) for j in src.bvh.joints)
    assert len(lay.trans_dof) == 0
    # units are not in the file: centimetres is the guess that makes the CMU subject ~1.77 m tall
    assert skel.metres_per_unit == 0.01


def test_suffix_dispatch_is_case_insensitive(tmp_path):
    text = "HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n" \
           " JOINT b\n {\n  OFFSET 0 1 0\n  CHANNELS 1 Zrotation\n  End Site\n  {\n   OFFSET 1 0 0\n  }\n }\n}\n" \
           "MOTION\nFrames: 2\nFrame Time: 0.5\n0 0 0 0\n1 2 3 90\n"
    p = tmp_path / "UPPER.BVH"
    p.write_text(text)
    skel = ikpose.load_skeleton(p)
    motion = ikpose.load_motion(p, skel)
    fk = forward_kinematics(skel, motion.pose_at(2))
    # b hangs at (1, 3, 3) and turns 90 degrees about z: its end site (1, 0, 0) goes to +y
    np.testing.assert_allclose(fk.starts[skel.index("b")], [1, 3, 3], atol=1e-12)
    np.testing.assert_allclose(fk.ends[skel.index("b")], [1, 4, 3], atol=1e-12)


def test_joint_with_children_at_different_offsets_gets_connectors_and_position_channels_are_dofs():
    text = """HIERARCHY
ROOT hips
{
  OFFSET 1 2 3
  CHANNELS 6 Xposition Yposition Zposition Yrotation Xrotation Zrotation
  JOINT legL
  {
    OFFSET 1 -0.5 0
    CHANNELS 6 Xposition Yposition Zposition Zrotation Yrotation Xrotation
    End Site
    {
      OFFSET 0 -2 0
    }
  }
  JOINT legR
  {
    OFFSET -1 -0.5 0
    CHANNELS 2 Zrotation Xposition
    JOINT foot
    {
      OFFSET 0 -2 0
      CHANNELS 3 Xrotation Yrotation Zrotation
      End Site
      {
        OFFSET 0 0 1
      }
      End Site
      {
        OFFSET 0 0 2
      }
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.1
0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0 0
5 1 -2 30 20 10 1 -0.4 0.2 15 -25 35 40 -0.7 10 20 30
-3 4 5 -90 89 -170 0.3 0.1 -0.2 170 -89 5 -120 2.5 -45 60 -80
"""
    bvh = parse_bvh(text)
    skel = compile_bvh(bvh)
    assert "hips>legL" in skel.names and "hips>legR" in skel.names  # the root is zero-length
    assert skel.dof_tokens[skel.index("legL")] == ("tx", "ty", "tz", "rx", "ry", "rz")
    assert skel.dof_tokens[skel.index("legR")] == ("tx", "rz")
    assert skel.lengths[skel.index("foot")] == 0  # two end sites at different offsets: connectors
    poses = bvh_poses(skel, bvh)
    src = skel.source
    ours = _points(forward_kinematics(skel, poses), zip(src.joint_bone, src.joint_at_end, strict=False))
    np.testing.assert_allclose(ours, bvh_fk(bvh), atol=1e-12)


def test_bvh_motion_for_another_skeleton_is_a_typed_error(default_asf, tmp_path):
    asf = ikpose.load_skeleton(default_asf)
    bvh = skeleton_to_bvh(asf)
    with pytest.raises(BvhError, match="skeleton read from BVH"):
        bvh_poses(asf, bvh)
    other = compile_bvh(parse_bvh(format_bvh(bvh).replace("JOINT lhand", "JOINT lpalm")))
    with pytest.raises(BvhError, match="differ"):
        bvh_poses(other, bvh)


# ----------------------------------------------------------------------------- skeleton -> BVH


@pytest.mark.parametrize("pair", mocap_params(AMC_PAIRS))
def test_export_is_faithful_on_every_shared_pair(pair):
    """BVH FK of the written text equals ikpose FK of the AMC for every joint and frame, and
    the BVH read back as a skeleton gives the same bones and positions."""
    asf, amc = pair
    skel = ikpose.load_skeleton(MOCAP / asf)
    poses = ikpose.load_motion(MOCAP / amc, skel).poses[:120]
    bvh = parse_bvh(format_bvh(skeleton_to_bvh(skel, poses)))
    ours = _points(forward_kinematics(skel, poses), bvh_joint_points(skel))
    assert np.abs(bvh_fk(bvh) - ours).max() <= 1e-10 * skel.height
    back = compile_bvh(bvh)
    assert set(skel.names) <= set(back.names)
    fk_a, fk_b = forward_kinematics(skel, poses), forward_kinematics(back, bvh_poses(back, bvh))
    idx = [back.index(n) for n in skel.names]
    assert np.abs(np.asarray(fk_a.ends) - np.asarray(fk_b.ends)[:, idx]).max() <= 1e-10 * skel.height


def test_export_channels_and_offsets(default_asf):
    skel = ikpose.load_skeleton(default_asf)
    bvh = skeleton_to_bvh(skel)
    root = bvh.joints[0]
    assert root.name == "root" and root.channels[:3] == ("Xposition", "Yposition", "Zposition")
    assert np.all(root.offset == 0)
    for j in bvh.joints:
        if j.is_end_site:
            continue
        b = skel.index(j.name)
        rot = [c for c in j.channels if c.endswith("rotation")]
        has_rot = any(t.startswith("r") for t in skel.dof_tokens[b])
        assert len(rot) == (3 if has_rot else 0)  # Blender's importer needs all three
        if j.parent >= 0:  # OFFSET = the parent bone's vector
            p = int(skel.parents[b])
            np.testing.assert_allclose(j.offset, skel.lengths[p] * skel.directions[p], atol=1e-12)
    # the rest pose is frame 0 and is the ASF rest pose
    rest = _points(forward_kinematics(skel, skel.rest_pose()), bvh_joint_points(skel))[0]
    np.testing.assert_allclose(bvh_fk(bvh)[0], rest, atol=1e-12)


def test_export_random_poses_metres_and_continuous_curves(default_asf):
    skel = ikpose.load_skeleton(default_asf)
    poses = _random_poses(skel, 50, 3)
    scale = skel.metres_per_unit
    bvh = skeleton_to_bvh(skel, poses, scale=scale, frame_time=1 / 30)
    ours = _points(forward_kinematics(skel, poses), bvh_joint_points(skel)) * scale
    assert np.abs(bvh_fk(bvh) - ours).max() <= 1e-12
    assert bvh.frame_time == pytest.approx(1 / 30)
    # a slow swing through +-180 degrees keeps every channel continuous (no wrap jumps)
    t = np.linspace(0, 1, 200)
    slow = ikpose.Pose(np.tile(skel.rest.root_translation, (200, 1)), np.zeros((200, skel.n_dofs)))
    d = skel.dof_index("lhumerus.ry")
    slow.dofs[:, d] = np.radians(-170 + 340 * t)
    slow.dofs[:, skel.dof_index("lhumerus.rz")] = np.radians(80 * np.sin(6 * t))
    motion = skeleton_to_bvh(skel, slow).motion
    assert np.abs(np.diff(motion[:, 3:], axis=0)).max() < 20.0


def test_export_translation_and_stretch_dofs(tmp_path):
    asf = """:version 1.10
:name t
:units
  length 1
  angle deg
:root
  order TX TY TZ RX RY RZ
  axis XYZ
  position 0 0 0
  orientation 0 0 0
:bonedata
  begin
    id 1
    name slider
    direction 0 1 0
    length 2
    axis 10 20 30 XYZ
    dof tx ty rz l
  end
  begin
    id 2
    name tip
    direction 1 0 0
    length 1
    axis 0 0 45 XYZ
    dof rx l
  end
:hierarchy
  begin
    root slider
    slider tip
  end
"""
    p = tmp_path / "t.asf"
    p.write_text(asf)
    skel = ikpose.load_skeleton(p)
    poses = _random_poses(skel, 20, 5)
    poses.dofs[:] = np.random.default_rng(1).uniform(-1, 1, poses.dofs.shape)
    bvh = parse_bvh(format_bvh(skeleton_to_bvh(skel, poses)))
    ours = _points(forward_kinematics(skel, poses), bvh_joint_points(skel))
    np.testing.assert_allclose(bvh_fk(bvh), ours, atol=1e-12)


def test_names_bvh_cannot_hold_are_refused(default_asf):
    from dataclasses import replace

    base = ikpose.load_skeleton(default_asf)
    bad = replace(base, names=("root", "l{hip") + base.names[2:])
    with pytest.raises(IkposeError, match="cannot be written to BVH"):
        skeleton_to_bvh(bad)


def test_info_fk_solve_accept_a_bvh(capsys):
    need_mocap()
    from ikpose.cli.main import main

    assert main(["info", str(SHARED_BVH), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["format"] == "bvh" and info["frames"] == 471 and info["version"] is None
    assert main(["fk", str(SHARED_BVH), "--frame", "5", "--json"]) == 0
    fk = json.loads(capsys.readouterr().out)
    skel = ikpose.load_skeleton(SHARED_BVH)
    bvh = skel.source.bvh
    pos = bvh_fk(bvh, 4)[0]  # frame 5 counted from 1
    k = fk["bones"].index("lradius")
    np.testing.assert_allclose(fk["frames"][0]["start"][k], pos[bvh.joint_index("lradius")], atol=1e-9)
    assert main(["fk", str(SHARED_BVH), "--all-frames", "--json"]) == 0
    assert len(json.loads(capsys.readouterr().out)["frames"]) == 471
    assert main(["solve", str(SHARED_BVH), "--effector", "lhand", "--target", "10", "100", "-140", "--json"]) == 0
    res = json.loads(capsys.readouterr().out)
    assert res["converged"] and np.linalg.norm(np.subtract(res["effector"], [10, 100, -140])) <= res["tolerance"]
    assert main(["fk", str(SHARED_BVH), "--frame", "472"]) == 2
    assert "frames run 1..471" in capsys.readouterr().err


def test_export_command_bvh(tmp_path, default_asf, capsys):
    from ikpose.cli.main import main
    from ikpose.formats.bvh_parse import read_bvh

    skel = ikpose.load_skeleton(default_asf)
    poses = _random_poses(skel, 6, 9)
    amc = tmp_path / "m.amc"
    ikpose.save_motion(amc, skel, poses)
    out = tmp_path / "all.bvh"
    assert main(["export", str(default_asf), "--amc", str(amc), "--out", str(out), "--fps", "30"]) == 0
    bvh = read_bvh(out)
    assert bvh.n_frames == 6 and bvh.frame_time == pytest.approx(1 / 30)
    ours = _points(forward_kinematics(skel, ikpose.load_motion(amc, skel).poses), bvh_joint_points(skel))
    assert np.abs(bvh_fk(bvh) - ours).max() <= 1e-9 * skel.height  # AMC's 15 digits, then BVH's repr
    one = tmp_path / "one.bvh"
    assert main(["export", str(default_asf), "--amc", str(amc), "--frame", "3", "--out", str(one), "--scale", "m"]) == 0
    b1 = read_bvh(one)
    assert b1.n_frames == 1 and b1.frame_time == pytest.approx(1 / 120)
    np.testing.assert_allclose(bvh_fk(b1)[0], ours[2] * skel.metres_per_unit, atol=1e-9)
    pose = tmp_path / "pose.bvh"
    assert main(["export", str(default_asf), "--pose", str(amc), "--out", str(pose)]) == 0
    np.testing.assert_allclose(bvh_fk(read_bvh(pose))[0], ours[0], atol=1e-9)  # a pose file's first frame
    capsys.readouterr()
    for args, needle in [(["--pose", str(amc), "--amc", str(amc)], "--pose excludes"),
                         (["--out", str(tmp_path / "x.fbx")], "must end in .bvh or .blend"),
                         (["--out", str(tmp_path / "no" / "x.bvh")], "does not exist"),
                         (["--fps", "0"], "--fps must be")]:
        argv = ["export", str(default_asf)] + (["--out", str(out)] if "--out" not in args else []) + args
        assert main(argv) == 2
        assert needle in capsys.readouterr().err
    (tmp_path / "d.bvh").mkdir()
    assert main(["export", str(default_asf), "--out", str(tmp_path / "d.bvh")]) == 2
    assert "not a regular file" in capsys.readouterr().err


def test_export_command_reexports_a_bvh_at_its_own_rate(tmp_path):
    need_mocap()
    from ikpose.cli.main import main
    from ikpose.formats.bvh_parse import read_bvh

    out = tmp_path / "again.bvh"
    assert main(["export", str(SHARED_BVH), "--out", str(out)]) == 0
    again, orig = read_bvh(out), read_bvh(SHARED_BVH)
    assert again.n_frames == orig.n_frames and again.frame_time == pytest.approx(orig.frame_time)
    skel = ikpose.load_skeleton(SHARED_BVH)
    ours = _points(forward_kinematics(skel, ikpose.load_motion(SHARED_BVH, skel).poses), bvh_joint_points(skel))
    assert np.abs(bvh_fk(again) - ours).max() <= 1e-9 * skel.height
    assert np.abs(bvh_fk(again)[:, [again.joint_index(n) for n in ("lhand", "rfoot")]]
                  - bvh_fk(orig)[:, [orig.joint_index(n) for n in ("lhand", "rfoot")]]).max() <= 1e-9 * skel.height


def test_render_and_screenshot_play_a_bvh(tmp_path, capsys):
    need_mocap()
    from conftest import gl_error

    if gl_error():
        pytest.skip(gl_error())
    from ikpose.cli.main import main

    out = tmp_path / "frames"
    assert main(["render", str(SHARED_BVH), "--frame", "400", "--fps", "10", "--size", "64x48", "--quiet",
                 "--out", str(out)]) == 0
    # frames 400..471 at the file's 120 fps, sampled at 10 fps: 0.59 s of video
    assert len(list(out.glob("*.png"))) == int((471 - 400) / 120 * 10) + 1
    shot = tmp_path / "shot.png"
    assert main(["screenshot", str(SHARED_BVH), "--frame", "10", "--size", "64x48", "--out", str(shot)]) == 0
    assert shot.is_file()

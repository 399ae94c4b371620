"""Forward kinematics against an independent BVH conversion, a hand-worked pose and rest facts."""

import math

import numpy as np
import pytest

from conftest import need_mocap
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose
from ikpose.formats.amc import load_amc
from ikpose.formats.asf import parse_asf
from ikpose.formats.asf_skeleton import compile_skeleton
from ikpose.formats.bvh_fk import bvh_fk
from ikpose.formats.bvh_parse import read_bvh
from ikpose.formats.loading import load_skeleton

CM_PER_RAW = 2.54 / 0.45  # imusim's BVH is in cm; CMU raw units are inches * 0.45


def test_fk_matches_motionbuilder_bvh_conversion():
    """imusim's 16_15.bvh (MotionBuilder) vs our ASF/AMC FK: every 4th frame is exact.

    BVH frame k (0-based) is AMC frame k + 1; a BVH joint b sits at the start of ASF bone
    b, its End Site at the end of b (SOURCES.md).
    """
    m = need_mocap()
    skel = load_skeleton(m / "cmu/16.asf")
    motion = load_amc(m / "cmu/16_15.amc", skel)
    bvh = read_bvh(m / "bvh/imusim_16_15.bvh")
    assert bvh.n_frames == len(motion) == 471
    frames = np.arange(0, bvh.n_frames, 4)
    ref = bvh_fk(bvh, frames) / CM_PER_RAW
    ours = forward_kinematics(skel, motion.poses[frames])
    diffs = []
    for j, name in enumerate(bvh.names):
        if bvh.joints[j].is_end_site:
            got = ours.ends[:, skel.index(name[: -len("_end")])]
        else:
            got = ours.starts[:, skel.index(name)]
        diffs.append(np.abs(got - ref[:, j]))
    diffs = np.stack(diffs)
    assert len(bvh.names) == 36
    # the BVH prints ~6 significant digits of cm values up to ~200: ~1e-4 raw units
    assert diffs.max() < 2e-4, diffs.max()
    assert diffs.mean() < 3e-5, diffs.mean()


def test_hand_worked_pose_on_cmu_skeleton():
    """A pose worked out on paper from A_i = A_p C M C^-1, with the file's numbers.

    Root at (1, 2, 3) turned +90 deg about y (R_y maps (x, y, z) to (z, y, -x));
    ltibia rx = +90 deg (knee bent); lowerback rx = 90 deg.
    - lhipjoint (no dof): end = root + R_y (2.47672 * (0.635348, -0.713158, 0.296208))
    - lfemur at rest: its end = lhipjoint end + R_y (7.03469 * (0.34202, -0.939693, 0))
    - ltibia: axis 0 0 20 so C = Rz(20); its direction (sin 20, -cos 20, 0) = C (0, -1, 0).
      C Rx(90) C^-1 d = C Rx(90) (0, -1, 0) = C (0, 0, -1) = (0, 0, -1): the shin points
      straight back, then R_y turns it to (-1, 0, 0).
    - lowerback: C = I, d = (-0.000160986, 0.992898, -0.118971); Rx(90) maps (x, y, z) to
      (x, -z, y), then R_y: (x, y, z) -> (z, y, -x).
    """
    m = need_mocap()
    skel = load_skeleton(m / "cmu/16.asf")
    pose = skel.zero_pose()
    pose.root_translation[:] = (1.0, 2.0, 3.0)
    pose.dofs[1] = math.radians(90)  # root order RX RY RZ -> dofs 0, 1, 2
    pose.dofs[skel.dof_slice("ltibia")] = [math.radians(90)]
    pose.dofs[skel.dof_slice("lowerback").start] = math.radians(90)
    fk = forward_kinematics(skel, pose)

    def ry(v):
        x, y, z = v
        return np.array([z, y, -x])

    root = np.array([1.0, 2.0, 3.0])
    hip = root + ry(2.47672 * np.array([0.635348, -0.713158, 0.296208]))
    knee = hip + ry(7.03469 * np.array([0.34202, -0.939693, 0]))
    ankle = knee + ry(7.78223 * np.array([0.0, 0.0, -1.0]))
    d = np.array([-0.000160986, 0.992898, -0.118971])
    d = d / np.linalg.norm(d)
    back = root + ry(2.13918 * np.array([d[0], -d[2], d[1]]))
    np.testing.assert_allclose(fk.ends[skel.index("lhipjoint")], hip, atol=1e-5)
    np.testing.assert_allclose(fk.ends[skel.index("lfemur")], knee, atol=1e-5)
    np.testing.assert_allclose(fk.ends[skel.index("ltibia")], ankle, atol=1e-5)
    np.testing.assert_allclose(fk.ends[skel.index("lowerback")], back, atol=1e-5)
    np.testing.assert_allclose(fk.starts[skel.index("ltibia")], knee, atol=1e-5)


@pytest.mark.parametrize("which", ["bundled", "cmu"])
def test_rest_pose_is_an_upright_human_facing_plus_z(which, default_asf):
    if which == "cmu":
        path = need_mocap() / "cmu/09.asf"
    else:
        path = default_asf
    skel = load_skeleton(path)
    e = forward_kinematics(skel, skel.rest_pose()).ends
    y = lambda name: e[skel.index(name), 1]  # noqa: E731
    hips = e[skel.index("root"), 1]
    assert y("lfoot") < y("ltibia") < hips and y("rfoot") < y("rtibia") < hips
    assert y("head") > y("upperneck") > y("thorax") > hips
    # left limbs on +x, right on -x (CMU convention); toes point forward, +z
    assert e[skel.index("lhumerus"), 0] > 0 > e[skel.index("rhumerus"), 0]
    assert e[skel.index("lfoot"), 0] > 0 > e[skel.index("rfoot"), 0]
    assert e[skel.index("ltoes"), 2] > e[skel.index("ltibia"), 2]
    assert (np.ptp(e[:, 1]) * skel.metres_per_unit) == pytest.approx(1.7, abs=0.25)


def test_batched_fk_equals_single_pose_fk():
    m = need_mocap()
    skel = load_skeleton(m / "cmu/16.asf")
    motion = load_amc(m / "cmu/16_15.amc", skel)
    batch = forward_kinematics(skel, motion.poses[:40])
    for k in (0, 17, 39):
        single = forward_kinematics(skel, motion.poses[k])
        np.testing.assert_allclose(batch.ends[k], single.ends, atol=1e-12)
        np.testing.assert_allclose(batch.R_world[k], single.R_world, atol=1e-12)
    two_d = forward_kinematics(
        skel, Pose(motion.poses.root_translation[:6].reshape(2, 3, 3), motion.poses.dofs[:6].reshape(2, 3, -1))
    )
    np.testing.assert_allclose(two_d.ends.reshape(6, -1, 3), batch.ends[:6], atol=1e-12)


def test_world_rotations_are_rotations_and_bones_keep_length():
    m = need_mocap()
    skel = load_skeleton(m / "other/vicon_fullbody5_B0035.asf")
    rng = np.random.default_rng(3)
    pose = Pose(rng.normal(size=(5, 3)), rng.uniform(-2, 2, size=(5, skel.n_dofs)))
    fk = forward_kinematics(skel, pose)
    rtr = fk.R_world @ np.swapaxes(fk.R_world, -1, -2)
    np.testing.assert_allclose(rtr, np.broadcast_to(np.eye(3), rtr.shape), atol=1e-12)
    np.testing.assert_allclose(
        np.linalg.norm(fk.ends - fk.starts, axis=-1), np.broadcast_to(skel.lengths, (5, skel.n_bones)), atol=1e-9
    )
    np.testing.assert_allclose(fk.starts[:, 1:], fk.ends[:, skel.parents[1:]], atol=1e-12)


TRANSLATING = """:version 1.10
:name t
:units
  angle deg
:root
  order TX TY TZ RZ RY RX
  axis ZYX
  position 1 2 3
  orientation 0 0 90
:bonedata
  begin
    name slider
    direction 0 1 0
    length 2
    axis 0 0 90 XYZ
    dof tx l rz
    limits (-1 1) (-1 5) (-90 90)
  end
:hierarchy
  begin
    root slider
  end
"""


def test_translation_and_length_dofs_and_root_orientation():
    skel = compile_skeleton(parse_asf(TRANSLATING))
    rest = skel.rest_pose()
    # orientation values are the x, y, z angles (applied in the axis order ZYX): here
    # 90 deg about z alone, which turns +y into -x
    r = forward_kinematics(skel, rest).R_world[0]
    np.testing.assert_allclose(r @ [0, 1, 0], [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(rest.root_translation, [1, 2, 3])
    pose = skel.zero_pose()
    pose.dofs[skel.dof_slice("slider")] = [0.5, 1.0, 0.0]  # tx along C's x = world y, length 3
    fk = forward_kinematics(skel, pose)
    np.testing.assert_allclose(fk.starts[1], [0, 0.5, 0], atol=1e-12)
    np.testing.assert_allclose(fk.ends[1], [0, 3.5, 0], atol=1e-12)


def test_axis_values_are_xyz_angles_applied_in_token_order():
    text = TRANSLATING.replace("axis 0 0 90 XYZ", "axis 90 0 90 ZYX")
    skel = compile_skeleton(parse_asf(text))
    # C = Rx(90) Rz(90): z first turns x into y, then x turns y into z
    np.testing.assert_allclose(skel.C[1] @ [1, 0, 0], [0, 0, 1], atol=1e-12)


def test_metres_conversion_follows_cmu_rule():
    m = need_mocap()
    skel = load_skeleton(m / "cmu/16.asf")
    assert skel.metres_per_unit == pytest.approx((1 / 0.45) * 2.54 / 100)


def test_vicon_root_order_rz_ry_rx_means_rx_ry_rz_product():
    """``order TX TY TZ RZ RY RX``: the AMC root values come as rz, ry, rx and the root's
    rotation is R = Rx Ry Rz (RZ applied first), not the CMU Rz Ry Rx."""
    from ikpose.core.rotations import rotation_about

    m = need_mocap()
    skel = load_skeleton(m / "other/vicon_fullbody5_B0035.asf")
    rz, ry, rx = np.radians([30.0, 20.0, 10.0])
    pose = skel.zero_pose()
    pose.root_translation[:] = (1.0, 2.0, 3.0)
    pose.dofs[:3] = (rz, ry, rx)  # the dof vector keeps the root's rotations in `order`
    fk = forward_kinematics(skel, pose)
    R = rotation_about(0, rx) @ rotation_about(1, ry) @ rotation_about(2, rz)
    np.testing.assert_allclose(fk.R_world[0], R, atol=1e-12)
    assert not np.allclose(
        fk.R_world[0], rotation_about(2, rz) @ rotation_about(1, ry) @ rotation_about(0, rx), atol=1e-3
    )
    b = skel.index("lhipjoint")
    expected = np.array([1.0, 2.0, 3.0]) + R @ (skel.lengths[b] * skel.directions[b])
    np.testing.assert_allclose(fk.ends[b], expected, atol=1e-12)
    # and the AMC reader puts the file's root values there: frame 1's rotation is Rx Ry Rz
    frame = load_amc(m / "other/vicon_fullbody5_B0035_S02_T01.amc", skel).pose_at(1)
    rz1, ry1, rx1 = frame.dofs[:3]
    R1 = rotation_about(0, rx1) @ rotation_about(1, ry1) @ rotation_about(2, rz1)
    np.testing.assert_allclose(forward_kinematics(skel, frame).R_world[0], R1, atol=1e-12)
    # upright: the head is well above the root in the first frame (the wrong order tips it over)
    f1 = forward_kinematics(skel, frame)
    assert f1.ends[skel.index("head"), 1] - f1.ends[0, 1] > 0.3 * np.ptp(f1.ends[:, 1])


def test_skeleton_height_is_the_rest_pose_extent_by_fk(default_asf):
    """Two routes: the skeleton's own rest extent and the extent of FK of the rest pose."""
    from conftest import ASF_FILES

    for path in [default_asf, *ASF_FILES]:
        skel = load_skeleton(path)
        fk = forward_kinematics(skel, skel.rest_pose())
        extent = float(np.max(np.ptp(np.concatenate([fk.starts, fk.ends]), axis=0)))
        assert skel.height == pytest.approx(extent, rel=1e-12), path

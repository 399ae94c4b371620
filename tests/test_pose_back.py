"""Blender's pose back in ASF terms (jobs/blender/pose_back) and the rig's bone frames
(jobs/blender/rig_spec): exact on ikpose's own poses, and the off-axis and limit measures
say what they should."""

from __future__ import annotations

import math

import numpy as np
import pytest

import ikpose
from conftest import AMC_PAIRS, MOCAP, mocap_params
from ikpose.core.fk import forward_kinematics
from ikpose.core.rotations import axis_angle_matrix
from ikpose.jobs.blender.pose_back import asf_dofs_from_world, limit_violations, world_from_blender
from ikpose.jobs.blender.rig_spec import frames, local_rotations, pose_spec, quaternion


@pytest.mark.parametrize("pair", mocap_params(AMC_PAIRS[:6] + AMC_PAIRS[9:]))
def test_world_rotations_back_to_the_same_pose(pair):
    skel = ikpose.load_skeleton(MOCAP / pair[0])
    poses = ikpose.load_motion(MOCAP / pair[1], skel).poses
    for f in range(0, len(poses.dofs), max(1, len(poses.dofs) // 8)):
        p = poses[f]
        fk = forward_kinematics(skel, p)
        dofs, off = asf_dofs_from_world(skel, np.asarray(fk.R_world), np.zeros(skel.n_dofs))
        back = forward_kinematics(skel, ikpose.Pose(p.root_translation, dofs))
        assert np.abs(np.asarray(back.ends) - fk.ends).max() <= 1e-9 * skel.height
        assert off.max() < 1e-6


def test_off_axis_and_limit_measures(default_asf):
    skel = ikpose.load_skeleton(default_asf)
    pose = skel.rest_pose()
    knee = skel.index("ltibia")  # dof rx only
    pose.dofs[skel.dof_index("ltibia.rx")] = math.radians(40)
    fk = forward_kinematics(skel, pose)
    world = np.asarray(fk.R_world).copy()
    # turn the shin 10 degrees about its bone axis (an axis the knee does not have), children with it
    twist = axis_angle_matrix(world[knee] @ skel.C[knee][:, 1], math.radians(10))
    below = [b for b in range(skel.n_bones) if knee in skel.chain(b)]
    world[below] = twist @ world[below]
    dofs, off = asf_dofs_from_world(skel, world, pose.dofs)
    assert math.degrees(off[knee]) == pytest.approx(10, abs=0.5)
    assert math.degrees(dofs[skel.dof_index("ltibia.rx")]) == pytest.approx(40, abs=1.0)
    assert off[skel.index("lfemur")] < 1e-9
    # a knee bent backwards beyond its -5 degree limit
    v = pose.dofs.copy()
    v[skel.dof_index("ltibia.rx")] = math.radians(-20)
    assert math.degrees(limit_violations(skel, v)[skel.dof_index("ltibia.rx")]) == pytest.approx(15)
    assert limit_violations(skel, pose.dofs).max() == 0


def test_blender_pose_spec_round_trip(default_asf):
    """The quaternions handed to Blender, composed as Blender composes them, give ikpose's
    world rotations back (what the rig and the DCC comparison rely on)."""
    skel = ikpose.load_skeleton(default_asf)
    rng = np.random.default_rng(2)
    pose = skel.rest_pose()
    pose.dofs[:] = skel.clamp(rng.uniform(-1, 1, skel.n_dofs))
    fr = frames(skel)
    spec = pose_spec(skel, pose, fr, 1.0)

    def qmat(q):
        w, x, y, z = q
        return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                         [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                         [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])

    blender = {}
    for b, name in enumerate(skel.names):  # pose matrix = parent pose (parent rest^-1 rest) basis
        basis = qmat(spec["rotations"][name]) if name in spec["rotations"] else np.eye(3)
        p = int(skel.parents[b])
        rel = fr[b].B if p < 0 else fr[p].B.T @ fr[b].B
        blender[name] = (np.eye(3) if p < 0 else blender[skel.names[p]]) @ rel @ basis
    world = world_from_blender(skel, fr, blender)
    np.testing.assert_allclose(world, forward_kinematics(skel, pose).R_world, atol=1e-12)
    for m in local_rotations(skel, pose.dofs):
        np.testing.assert_allclose(qmat(quaternion(m)), m, atol=1e-12)

"""The public FK's fast paths give bit for bit the serial kernels' numbers.

One pose is one call (``fk_kernels.fk_one``) and a motion runs on numba's threads
(``fk_kernels.fk_frames``); the reference is ``kernels.fk_pose`` / ``kernels.fk_many``, the
code the solvers run.
"""

from __future__ import annotations

import numpy as np
import pytest

import ikpose.core.fk as fk_module
from conftest import ASF_FILES, mocap_params
from ikpose.core import kernels as K
from ikpose.core.fk import forward_kinematics, pose_state
from ikpose.core.skeleton import Pose
from ikpose.formats.loading import load_skeleton
from ikpose.formats.resources import default_skeleton_path


def _random_poses(skel, n: int, seed: int = 0) -> Pose:
    rng = np.random.default_rng(seed)
    return Pose(rng.normal(scale=10.0, size=(n, 3)), rng.normal(scale=1.5, size=(n, skel.n_dofs)))


def _reference_one(skel, pose: Pose):
    q = pose_state(skel, pose)
    R = np.empty((skel.n_bones, 3, 3))
    SE = np.empty((2, skel.n_bones, 3))
    AP = np.empty((2, q.shape[0], 3))
    ints, floats = skel.packed
    K.fk_pose(ints, floats, q, skel.n_dofs, R, SE, AP)
    return R, SE[0], SE[1], AP[0], AP[1]


def _reference_many(skel, poses: Pose):
    Q = pose_state(skel, poses)
    n, nb = Q.shape[0], skel.n_bones
    R, S, E = np.empty((n, nb, 3, 3)), np.empty((n, nb, 3)), np.empty((n, nb, 3))
    ints, floats = skel.packed
    K.fk_many(ints, floats, Q, skel.n_dofs, R, S, E)
    return R, S, E


def _skeletons():
    return [default_skeleton_path()] + list(ASF_FILES)


@pytest.mark.parametrize("path", mocap_params(_skeletons()) if ASF_FILES else [default_skeleton_path()],
                         ids=lambda p: getattr(p, "name", str(p)))
def test_one_pose_is_the_reference_kernel_bit_for_bit(path):
    skel = load_skeleton(path)
    poses = _random_poses(skel, 20)
    for i in range(20):
        pose = Pose(np.array(poses.root_translation[i]), np.array(poses.dofs[i]))
        got = forward_kinematics(skel, pose)
        for a, b in zip(got, _reference_one(skel, pose), strict=True):
            assert a is not None and np.array_equal(a, b)


def test_one_pose_results_alias_nothing_and_other_inputs_give_the_same_numbers():
    skel = load_skeleton(default_skeleton_path())
    poses = _random_poses(skel, 2, seed=3)
    p0 = Pose(np.array(poses.root_translation[0]), np.array(poses.dofs[0]))
    p1 = Pose(np.array(poses.root_translation[1]), np.array(poses.dofs[1]))
    first = forward_kinematics(skel, p0)
    kept = [a.copy() for a in first]
    forward_kinematics(skel, p1)  # a later call must not overwrite the first result
    assert all(np.array_equal(a, b) for a, b in zip(first, kept, strict=True))
    # lists, float32 and strided views take the general path and give the same numbers
    wide = np.zeros((2, skel.n_dofs))
    wide[0] = p0.dofs
    for other in (Pose(list(p0.root_translation), list(p0.dofs)), Pose(p0.root_translation, wide[0, ::1]),
                  Pose(p0.root_translation[::1], np.repeat(p0.dofs, 2)[::2])):
        got = forward_kinematics(skel, other)
        assert all(np.array_equal(a, b) for a, b in zip(got, kept, strict=True))


@pytest.mark.parametrize("frames", [1, fk_module.PARALLEL_FRAMES - 1, fk_module.PARALLEL_FRAMES, 3001])
def test_motion_fk_is_the_serial_kernel_bit_for_bit(frames):
    skel = load_skeleton(default_skeleton_path())
    poses = _random_poses(skel, frames, seed=frames)
    got = forward_kinematics(skel, poses)
    for a, b in zip(got[:3], _reference_many(skel, poses), strict=True):
        assert np.array_equal(a, b)
    assert got.axes is None and got.pivots is None


@pytest.mark.parametrize("path", mocap_params([p for p in ASF_FILES if p.parent.name == "cmu"][:3]),
                         ids=lambda p: getattr(p, "name", str(p)))
def test_motion_fk_of_a_batch_shape_is_each_pose_on_its_own(path):
    skel = load_skeleton(path)
    flat = _random_poses(skel, 6 * 40, seed=7)
    batched = Pose(flat.root_translation.reshape(6, 40, 3), flat.dofs.reshape(6, 40, skel.n_dofs))
    got = forward_kinematics(skel, batched)
    assert got.ends.shape == (6, 40, skel.n_bones, 3)
    for i in (0, 77, 239):
        one = forward_kinematics(skel, flat[i])
        assert np.array_equal(got.ends.reshape(-1, skel.n_bones, 3)[i], one.ends)
        assert np.array_equal(got.R_world.reshape(-1, skel.n_bones, 3, 3)[i], one.R_world)

"""Analytic Jacobians (fk.position_jacobian and the solvers' chain model) against central
finite differences on random in-limit poses of every real skeleton and the bundled one."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import MOCAP  # noqa: E402  (honours IKPOSE_MOCAP)
from ikpose.core.fk import dof_axes, forward_kinematics, position_jacobian
from ikpose.core.skeleton import Pose
from ikpose.formats.asf import parse_asf
from ikpose.formats.asf_skeleton import compile_skeleton
from ikpose.formats.loading import load_skeleton
from ikpose.solvers import Goal, IKProblem, numeric_jacobian
from ikpose.solvers.kinematics import PathModel

BUNDLED = Path(__file__).resolve().parents[1] / "assets" / "asf" / "ikpose_humanoid.asf"


def skeleton_files():
    files = sorted(MOCAP.glob("**/*.asf")) if MOCAP.is_dir() else []
    if BUNDLED.exists():
        files.append(BUNDLED)
    return files


FILES = skeleton_files()
IDS = [f"{p.parent.name}/{p.name}" for p in FILES]

# a small skeleton with translation and length dofs (no real file has them)
TRANS_ASF = """:version 1.10
:name trans
:units
  mass 1.0
  length 1.0
  angle deg
:root
  order TX TY TZ RX RY RZ
  axis XYZ
  position 0 0 0
  orientation 0 0 0
:bonedata
  begin
    id 1
    name a
    direction 0 1 0
    length 2
    axis 0 0 20 XYZ
    dof rx rz
    limits (-90 90)
           (-90 90)
  end
  begin
    id 2
    name b
    direction 1 0 0
    length 1.5
    axis 10 0 0 XYZ
    dof tx ty ry l
    limits (-1 1)
           (-1 1)
           (-90 90)
           (-0.5 0.5)
  end
  begin
    id 3
    name c
    direction 0 0 1
    length 1
    axis 0 30 0 XYZ
    dof rx ry rz
    limits (-90 90)
           (-90 90)
           (-90 90)
  end
:hierarchy
  begin
    root a
    a b
    b c
  end
"""


def random_poses(skel, n, rng):
    lim = np.where(np.isfinite(skel.limits), skel.limits, np.array([-np.pi, np.pi]))
    dofs = rng.uniform(lim[:, 0], lim[:, 1], size=(n, skel.n_dofs))
    root = rng.uniform(-1, 1, size=(n, 3))
    return Pose(root, dofs)


def fd_jacobian_all_bones(skel, pose, h=1e-5):
    """Central differences of every bone end w.r.t. every dof: ``(n_bones, 3, n_dofs)``,
    one batched FK call over the 2 n_dofs perturbed poses."""
    n = skel.n_dofs
    D = np.repeat(pose.dofs[None], 2 * n, axis=0)
    D[np.arange(n), np.arange(n)] += h
    D[n + np.arange(n), np.arange(n)] -= h
    ends = forward_kinematics(skel, Pose(np.repeat(pose.root_translation[None], 2 * n, axis=0), D)).ends
    return np.transpose((ends[:n] - ends[n:]) / (2 * h), (1, 2, 0))


def rel_err(a, b):
    scale = max(np.linalg.norm(b), 1e-12)
    return np.linalg.norm(a - b) / scale


@pytest.mark.skipif(not FILES, reason=f"no skeletons: {MOCAP} is missing and no bundled skeleton")
@pytest.mark.parametrize("path", FILES, ids=IDS)
def test_analytic_jacobian_matches_central_differences(path):
    skel = load_skeleton(path)
    rng = np.random.default_rng(7)
    poses = random_poses(skel, 3, rng)
    leaves = [b for b in range(skel.n_bones) if len(skel.children(b)) == 0]
    bones = sorted(set(leaves) | set(range(0, skel.n_bones, 3)))
    for i in range(3):
        pose = poses[i]
        fk = forward_kinematics(skel, pose)
        ap = dof_axes(skel, fk)
        Jfd = fd_jacobian_all_bones(skel, pose)
        model = PathModel(skel, bones, np.arange(skel.n_dofs))
        q = np.concatenate([pose.dofs, pose.root_translation])
        E, Jm = model.jacobian(q)
        np.testing.assert_allclose(E, fk.ends[bones], atol=1e-9 * (1 + np.abs(fk.ends).max()))
        for n, b in enumerate(bones):
            J = position_jacobian(skel, fk, b, axes_pivots=ap)
            assert rel_err(J, Jfd[b]) < 1e-6, (path.name, skel.names[b], rel_err(J, Jfd[b]))
            assert rel_err(Jm[3 * n:3 * n + 3], Jfd[b]) < 1e-6, (path.name, skel.names[b])


def test_translation_and_length_dofs():
    skel = compile_skeleton(parse_asf(TRANS_ASF))
    rng = np.random.default_rng(3)
    poses = random_poses(skel, 4, rng)
    bones = [1, 2, 3]
    for i in range(4):
        pose = poses[i]
        fk = forward_kinematics(skel, pose)
        Jfd = fd_jacobian_all_bones(skel, pose)
        model = PathModel(skel, bones, np.arange(skel.n_dofs))
        q = np.concatenate([pose.dofs, pose.root_translation])
        E, Jm = model.jacobian(q)
        np.testing.assert_allclose(E, fk.ends[bones], atol=1e-12)
        for n, b in enumerate(bones):
            assert rel_err(position_jacobian(skel, fk, b), Jfd[b]) < 1e-6
            assert rel_err(Jm[3 * n:3 * n + 3], Jfd[b]) < 1e-6
    # a problem on this skeleton solves through the same model
    prob = IKProblem.build(skel, [Goal("c", tuple(fk.ends[3] + 0.1))])
    assert isinstance(prob.model, PathModel)


@pytest.mark.skipif(not FILES, reason="no skeletons")
def test_path_model_batched_and_numeric_jacobian():
    skel = load_skeleton(FILES[0])
    rng = np.random.default_rng(11)
    poses = random_poses(skel, 6, rng)
    goals = [b for b in range(skel.n_bones) if len(skel.children(b)) == 0]
    active = np.unique(np.concatenate([skel.chain_dofs(b) for b in goals]))
    model = PathModel(skel, goals, active, root_translation=True)
    q = np.concatenate([poses.dofs, poses.root_translation], axis=-1).reshape(2, 3, -1)
    Eb, Jb = model.jacobian(q)  # batched (2, 3) problems
    for i in range(2):
        for j in range(3):
            E1, J1 = model.jacobian(q[i, j])
            np.testing.assert_allclose(Eb[i, j], E1, atol=1e-10)
            np.testing.assert_allclose(Jb[i, j], J1, atol=1e-10)
    fk = forward_kinematics(skel, poses[3])
    np.testing.assert_allclose(Eb[1, 0], fk.ends[goals], atol=1e-10)
    assert np.all(Jb[..., -3:].reshape(2, 3, -1, 3)[:, :, :3] == np.eye(3))  # root translation columns
    prob = IKProblem.build(skel, [Goal(int(b), (0.0, 0.0, 0.0)) for b in goals])
    q0 = prob.state(poses[0])
    E0, Jn = numeric_jacobian(prob, q0, 1e-7)
    Ea, Ja = prob.model.jacobian(q0)
    np.testing.assert_allclose(E0, Ea, atol=1e-12)
    assert rel_err(Jn, Ja) < 1e-5  # forward differences: O(delta) error

"""Analytic Jacobians against central finite differences, on random in-limit poses of every
real skeleton and the bundled one: core FK's position Jacobian, every goal term kind
(position, orientation, aim, pole; the root translation free), and every method's Jacobian
(the analytic one the Jacobian methods use; the numeric one of ``jacobian-numeric``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import MOCAP  # noqa: E402  (honours IKPOSE_MOCAP)
from ikpose.core.fk import forward_kinematics, position_jacobian
from ikpose.core.skeleton import Pose
from ikpose.formats.asf import parse_asf
from ikpose.formats.asf_skeleton import compile_skeleton
from ikpose.formats.loading import load_skeleton
from ikpose.solvers import Aim, Goal, IKProblem, IKSettings, Orientation, Pole, numeric_jacobian
from ikpose.solvers.methods import methods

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


def rel_err(a, b):
    scale = max(np.linalg.norm(b), 1e-12)
    return np.linalg.norm(a - b) / scale


def fd_check(f, jac: np.ndarray, x: np.ndarray, *, h: float = 1e-6) -> float:
    """The one finite-difference check: central differences of ``f`` at ``x`` (each entry
    moved by ``+-h``) against ``jac (m, len(x))``; returns the relative error (norm of the
    difference over the norm of ``jac``)."""
    cols = []
    for j in range(len(x)):
        xp, xm = x.copy(), x.copy()
        xp[j] += h
        xm[j] -= h
        cols.append((f(xp) - f(xm)) / (2 * h))
    return rel_err(jac, np.stack(cols, axis=-1))


def limb_terms(skel, rng):
    """One goal term of every kind on bones of this skeleton: a position and an orientation
    on a leaf, an aim on another bone, a pole on a limb of two or more bones."""
    leaves = [b for b in range(1, skel.n_bones) if len(skel.children(b)) == 0]
    deep = [b for b in leaves if len(skel.chain(b)) >= 4] or [max(leaves, key=lambda x: len(skel.chain(x)))]
    b = int(rng.choice(deep))
    other = int(rng.choice([x for x in range(1, skel.n_bones) if skel.lengths[x] > 0 and x != b] or [b]))
    chain = [int(x) for x in skel.chain(b)]
    h = skel.height
    rot = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    rot *= np.sign(np.linalg.det(rot))
    terms = [Goal(b, tuple(rng.normal(size=3) * h)), Orientation(b, tuple(map(tuple, rot))),
             Aim(other, tuple(rng.normal(size=3) * h))]
    if len(chain) >= 3:  # a limb of two or more bones below the root
        terms.append(Pole(b, tuple(rng.normal(size=3) * h), top=chain[min(3, len(chain) - 2)]))
    return terms


@pytest.mark.skipif(not FILES, reason=f"no skeletons: {MOCAP} is missing and no bundled skeleton")
@pytest.mark.parametrize("path", FILES, ids=IDS)
def test_every_term_kind_and_the_fk_jacobian_match_central_differences(path):
    skel = load_skeleton(path)
    rng = np.random.default_rng(7)
    poses = random_poses(skel, 2, rng)
    leaves = [b for b in range(skel.n_bones) if len(skel.children(b)) == 0]
    for i in range(2):
        pose = poses[i]
        fk = forward_kinematics(skel, pose)
        for b in leaves:  # core FK: the bone end's position Jacobian over every dof
            def end(d, b=b):
                return forward_kinematics(skel, Pose(pose.root_translation, d)).ends[b]
            assert fd_check(end, position_jacobian(skel, fk, b), pose.dofs) < 1e-6, skel.names[b]
        terms = limb_terms(skel, rng)
        prob = IKProblem.build(skel, terms, IKSettings(root_rotation=True, root_translation=True, limits=False))
        q = prob.state(pose)
        unk, scale = prob.unknowns, prob.unknown_scale
        for term in prob.terms:
            def residual(x, term=term):
                qq = q.copy()
                qq[unk] = x * scale
                return term.residual(prob.model, qq)
            err = fd_check(residual, term.jacobian(prob.model, q), q[unk] / scale)
            assert err < 1e-6, (path.name, type(term).__name__, err)


@pytest.mark.skipif(not FILES, reason="no skeletons")
@pytest.mark.parametrize("key", [m.key for m in methods() if m.solver in ("jacobian", "dls", "sdls")])
def test_every_jacobian_method_s_jacobian_matches_central_differences(key):
    """The Jacobian each Jacobian method iterates with (analytic, or forward differences for
    ``jacobian-numeric``), over every term kind, on the first real skeleton and the bundled one."""
    numeric = key == "jacobian-numeric"
    for path in (FILES[0], FILES[-1]):
        skel = load_skeleton(path)
        rng = np.random.default_rng(5)
        pose = random_poses(skel, 1, rng)[0]
        prob = IKProblem.build(skel, limb_terms(skel, rng), IKSettings(root_translation=True, limits=False))
        q = prob.state(pose)
        unk, scale = prob.unknowns, prob.unknown_scale
        J = numeric_jacobian(prob, q, 1e-7)[1] if numeric else prob.model.jacobian(q)

        def residual(x):
            qq = q.copy()
            qq[unk] = x * scale
            return prob.model.residual(qq)
        # forward differences (numeric) are O(delta) accurate; the analytic one is exact
        assert fd_check(residual, J, q[unk] / scale) < (1e-5 if numeric else 1e-6), (path.name, key)


def test_translation_and_length_dofs():
    skel = compile_skeleton(parse_asf(TRANS_ASF))
    rng = np.random.default_rng(3)
    poses = random_poses(skel, 4, rng)
    for i in range(4):
        pose = poses[i]
        fk = forward_kinematics(skel, pose)
        for b in (1, 2, 3):
            def end(d, b=b):
                return forward_kinematics(skel, Pose(pose.root_translation, d)).ends[b]
            assert fd_check(end, position_jacobian(skel, fk, b), pose.dofs) < 1e-6
        prob = IKProblem.build(
            skel,
            [Goal("c", tuple(fk.ends[3] + 0.1)), Orientation("b", tuple(map(tuple, np.eye(3))))],
            IKSettings(limits=False),
        )
        q = prob.state(pose)
        unk = prob.unknowns

        def residual(x):
            qq = q.copy()
            qq[unk] = x
            return prob.model.residual(qq)
        assert fd_check(residual, prob.model.jacobian(q), q[unk]) < 1e-6

"""Blender as the real client (Debian's blender, run headless; ``scripts/setup.sh`` installs it).

These tests run every time: without Blender they fail, saying how to get it. Each Blender
launch costs about 1.5 s, so the cases are batched: one launch imports every exported BVH,
one exports the rig, one opens it and moves its IK targets.
"""

from __future__ import annotations

import math
import os
import stat

import numpy as np
import pytest

import ikpose
from conftest import AMC_PAIRS, MOCAP
from ikpose.cli.main import main
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import DofKind
from ikpose.formats.bvh import write_bvh
from ikpose.formats.bvh_export import bvh_joint_points, skeleton_to_bvh
from ikpose.formats.bvh_parse import read_bvh
from ikpose.jobs.blender.bvh_check import blender_joint_positions, compare_with_ikpose
from ikpose.jobs.blender.pose_back import asf_dofs_from_world, world_from_blender
from ikpose.jobs.blender.rig_spec import frames
from ikpose.jobs.blender.runner import BlenderError, find_blender, run_script

#: the shared pairs imported into Blender, every frame (about 1,500 frames in all)
BLENDER_PAIRS = [p for p in AMC_PAIRS if p[0] in ("cmu/01.asf", "cmu/16.asf", "other/vicon_fullbody5_B0035.asf",
                                                  "other/pyasfamc_test.asf")]


@pytest.fixture(scope="session")
def blender():
    exe = find_blender()
    if exe is None:
        pytest.fail("Blender not found: it is the real client of the BVH, rig and DCC tests. scripts/setup.sh installs "
                    "Debian's 'blender' (apt-get install --no-install-recommends blender); or set IKPOSE_BLENDER.",
                    pytrace=False)
    return exe


# ----------------------------------------------------------------------------- BVH into Blender


@pytest.fixture(scope="module")
def bvh_cases(tmp_path_factory, default_asf, blender):
    """(label, skeleton, poses, scale, path) of every exported file, and Blender's reading of them."""
    tmp = tmp_path_factory.mktemp("bvh")
    cases = []
    skel = ikpose.load_skeleton(default_asf)
    rng = np.random.default_rng(11)
    lo, hi = np.clip(skel.limits[:, 0], -math.pi, math.pi), np.clip(skel.limits[:, 1], -math.pi, math.pi)
    poses = ikpose.Pose(skel.rest.root_translation + rng.normal(size=(40, 3)),
                        lo + (hi - lo) * rng.uniform(size=(40, skel.n_dofs)))
    for scale in (1.0, skel.metres_per_unit):
        path = tmp / f"bundled_{scale:g}.bvh"
        write_bvh(skeleton_to_bvh(skel, poses, scale=scale), path)
        cases.append(("bundled random poses", skel, poses, scale, path))
    if MOCAP.is_dir():
        for asf, amc in BLENDER_PAIRS:
            s = ikpose.load_skeleton(MOCAP / asf)
            path = tmp / (os.path.basename(amc) + ".bvh")
            assert main(["export", str(MOCAP / asf), "--amc", str(MOCAP / amc), "--out", str(path)]) == 0
            cases.append((amc, s, ikpose.load_motion(MOCAP / amc, s).poses, 1.0, path))
    res = blender_joint_positions([(c[4], read_bvh(c[4]).n_frames) for c in cases], blender=blender)
    return cases, res["files"]


def _check(case, bl):
    label, skel, poses, scale, path = case
    check = compare_with_ikpose(skel, poses, read_bvh(path), bvh_joint_points(skel), bl, scale=scale, path=label)
    assert check.frames == len(poses.dofs) and check.points >= skel.n_bones
    assert check.relative <= 1e-4, check
    return check


def test_exported_bvh_imports_into_blender_at_ikpose_positions(bvh_cases):
    """Every joint, every frame, within 1e-4 of the skeleton's height of ikpose's FK: random
    poses of the bundled skeleton, in file units and in metres."""
    cases, files = bvh_cases
    for case, bl in list(zip(cases, files, strict=False))[:2]:
        _check(case, bl)
    # the check can fail: ikpose's positions one frame later are far from Blender's
    label, skel, poses, scale, path = cases[0]
    shifted = ikpose.Pose(np.roll(poses.root_translation, 1, axis=0), np.roll(poses.dofs, 1, axis=0))
    wrong = compare_with_ikpose(skel, shifted, read_bvh(path), bvh_joint_points(skel), files[0], scale=scale)
    assert wrong.relative > 1e-2


def test_exported_shared_motions_import_into_blender_at_ikpose_positions(bvh_cases):
    """The same for every frame of four shared CMU / Vicon / other ASF+AMC pairs."""
    if not MOCAP.is_dir():
        pytest.skip(f"shared mocap data not found at {MOCAP}")
    cases, files = bvh_cases
    checks = [_check(case, bl) for case, bl in list(zip(cases, files, strict=False))[2:]]
    assert len(checks) == len(BLENDER_PAIRS) and sum(c.frames for c in checks) > 1000


# ----------------------------------------------------------------------------- the rig


@pytest.fixture(scope="module")
def rig(tmp_path_factory, default_asf, blender):
    """The bundled skeleton exported as a rig in a pose with bent knees and elbows, and
    Blender's report on it after moving the left foot's IK target up and forward."""
    tmp = tmp_path_factory.mktemp("rig")
    skel = ikpose.load_skeleton(default_asf)
    pose = skel.rest_pose()
    for dof, deg in (("ltibia.rx", 25), ("rtibia.rx", 25), ("lradius.rx", 20), ("rradius.rx", 20), ("lfemur.rx", -15)):
        pose.dofs[skel.dof_index(dof)] = math.radians(deg)
    pose_file = tmp / "pose.amc"
    ikpose.save_motion(pose_file, skel, pose)
    out = tmp / "rig.blend"
    assert main(["export", str(default_asf), "--pose", str(pose_file), "--out", str(out), "--blender", blender]) == 0
    fk = forward_kinematics(skel, pose)
    hip, foot = fk.starts[skel.index("lfemur")], fk.ends[skel.index("lfoot")]
    leg = float(skel.lengths[skel.index("lfemur")] + skel.lengths[skel.index("ltibia")])
    up = foot + 0.3 * (hip - foot) / np.linalg.norm(hip - foot) * leg
    res = run_script("rig_check", {"path": str(out), "moves": [{"ik": "left leg", "target": up.tolist()}]},
                     blender=blender)
    return skel, pose, res, up


def test_rig_bones_have_the_asf_axes_dofs_as_locks_and_limits(rig):
    skel, pose, res, _ = rig
    fr = frames(skel)
    for b, name in enumerate(skel.names):
        R = np.asarray(res["rest"][name]["matrix"])
        P = skel.C[b].T @ R  # a signed permutation when the bone's axes are the ASF axes
        assert np.allclose(np.abs(P), np.round(np.abs(P)), atol=1e-5) and np.allclose(np.abs(P).sum(0), 1), name
        assert np.allclose(R, fr[b].B, atol=1e-5)
        sl = skel.dof_slice(b)
        free = {fr[b].axis_of[DofKind(int(k)).axis] for k in skel.layout.kind[sl] if DofKind(int(k)).is_rotation}
        assert [not lk for lk in res["locks"][name]] == [a in free for a in range(3)], name
    # the knee: rx -5..150 degrees about the bone's (unflipped) x axis
    knee = res["limits"]["ltibia"][fr[skel.index("ltibia")].axis_of[0]]
    assert np.degrees(knee) == pytest.approx([-5, 150], abs=1e-3)
    cons = {c["name"]: c for c in res["constraints"]}
    assert set(cons) == {"IK left leg", "IK right leg", "IK left arm", "IK right arm"}
    # chains: the limb up to the trunk junction (hip joint and clavicle roots excluded / included by dofs) + the tip
    assert cons["IK left leg"]["chain_count"] == 4 and cons["IK left leg"]["bone"] == "lfoot.ik"
    assert cons["IK left arm"]["chain_count"] == 6
    assert all(c["pole"] is not None and c["use_tail"] for c in cons.values())
    assert res["object_rotation"] == pytest.approx([math.pi / 2, 0, 0], abs=1e-6)


def test_rig_holds_the_ikpose_pose(rig):
    skel, pose, res, _ = rig
    fk = forward_kinematics(skel, pose)
    heads = np.array([res["basis"][n]["head"] for n in skel.names])
    assert np.abs(heads - fk.starts).max() <= 1e-5 * skel.height
    tip = np.asarray(res["basis"]["lfoot.ik"]["tail"])
    assert np.linalg.norm(tip - fk.ends[skel.index("lfoot")]) <= 1e-5 * skel.height  # the handle is the effector point
    # with the IK constraints on at their saved targets (and the fitted pole angles), the legs stay put
    legs = [skel.index(n) for n in ("lfemur", "ltibia", "lfoot", "rfemur", "rtibia", "rfoot")]
    ev = np.array([res["evaluated"][skel.names[b]]["tail"] for b in legs])
    ba = np.array([res["basis"][skel.names[b]]["tail"] for b in legs])
    assert np.abs(ev - ba).max() <= 1e-3 * skel.height


def test_moving_the_foot_target_bends_the_knee_forward(rig):
    skel, pose, res, target = rig
    moved = res["moves"][0]["bones"]
    assert np.linalg.norm(np.asarray(moved["lfoot.ik"]["tail"]) - target) <= 1e-3 * skel.height
    # forward: where the pole target is, off the knee
    cons = {c["name"]: c for c in res["constraints"]}
    knee0 = np.asarray(res["evaluated"]["ltibia"]["head"])
    ankle0, ankle1 = np.asarray(res["evaluated"]["lfoot"]["head"]), np.asarray(moved["lfoot"]["head"])
    hip = np.asarray(res["evaluated"]["lfemur"]["head"])
    forward = np.asarray(cons["IK left leg"]["pole"]) - knee0
    axis = (ankle1 - hip) / np.linalg.norm(ankle1 - hip)
    forward -= (forward @ axis) * axis
    knee1 = np.asarray(moved["ltibia"]["head"])
    off1 = (knee1 - hip) - ((knee1 - hip) @ axis) * axis
    assert off1 @ forward / np.linalg.norm(forward) > 0.1 * skel.lengths[skel.index("lfemur")]
    # in ASF terms: the knee flexes further, within its limits, about its own axis only
    world = world_from_blender(skel, frames(skel), {n: moved[n]["matrix"] for n in skel.names})
    dofs, off = asf_dofs_from_world(skel, world, pose.dofs)
    k = skel.dof_index("ltibia.rx")
    assert math.radians(25) + 0.1 < dofs[k] <= skel.limits[k, 1] + 1e-6
    assert off[skel.index("ltibia")] < math.radians(0.1)
    assert np.linalg.norm(ankle1 - ankle0) > 0.1 * skel.lengths[skel.index("ltibia")]


# ----------------------------------------------------------------------------- failures are typed


def _fake(tmp_path, body: str):
    p = tmp_path / "fake-blender"
    p.write_text("#!/bin/sh\n" + body + "\n")
    p.chmod(p.stat().st_mode | stat.S_IXUSR)
    return str(p)


def test_blender_failures_are_clear_typed_errors(tmp_path, default_asf, capsys):
    with pytest.raises(BlenderError, match="not found"):
        find_blender(tmp_path / "no-such-blender")
    with pytest.raises(BlenderError, match=r"exit status 3.*cannot open display"):
        run_script("rig", {}, blender=_fake(tmp_path, "echo 'cannot open display' >&2; exit 3"))
    with pytest.raises(BlenderError, match="wrote no result"):
        run_script("rig", {}, blender=_fake(tmp_path, "exit 0"))
    with pytest.raises(BlenderError, match="did not finish"):
        run_script("rig", {}, blender=_fake(tmp_path, "sleep 5"), timeout=0.3)
    out = tmp_path / "rig.blend"
    assert main(["export", str(default_asf), "--out", str(out), "--blender", str(tmp_path / "nope")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not found" in err and not out.exists()
    assert main(["export", str(default_asf), "--out", str(out), "--blender", _fake(tmp_path, "exit 1")]) == 2
    assert not out.exists() and not list(tmp_path.glob(".rig.partial*"))


def test_finding_blender_and_the_report_without_it(tmp_path, default_asf, monkeypatch, capsys):
    fake = _fake(tmp_path, "exit 0")
    monkeypatch.setenv("IKPOSE_BLENDER", fake)
    assert find_blender() == fake
    monkeypatch.setenv("IKPOSE_BLENDER", str(tmp_path / "gone"))
    with pytest.raises(BlenderError, match="IKPOSE_BLENDER"):
        find_blender()
    monkeypatch.delenv("IKPOSE_BLENDER")
    base = ["compare", str(default_asf), "--effector", "lfoot", "--targets", "1", "--max-iterations", "5",
            "--drag-steps", "2", "--no-pictures", "--quiet"]
    assert main(base + ["--blender", str(tmp_path / "gone"), "--out", str(tmp_path / "r1")]) == 2
    assert "not found" in capsys.readouterr().err
    assert main(base + ["--no-dcc", "--out", str(tmp_path / "r2")]) == 0
    md = (tmp_path / "r2" / "report.md").read_text()
    assert "## DCC comparison" in md and "no DCC comparison (`--no-dcc`)" in md

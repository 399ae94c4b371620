"""Blender as the real client (Debian's blender, run headless; ``scripts/setup.sh`` installs it).

These tests run every time: without Blender they fail, saying how to get it. Each Blender
launch costs about 1.5 s, so the cases are batched: one launch imports every exported BVH,
one exports the rig, one opens it and moves its IK targets; one exports the rest-pose rig of
every shared skeleton and one moves all their feet, hands and poles.
"""

from __future__ import annotations

import math
import os
import stat

import numpy as np
import pytest

import ikpose
from conftest import AMC_PAIRS, ASF_FILES, MOCAP
from ikpose.cli.main import main
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import DofKind
from ikpose.formats.bvh import write_bvh
from ikpose.formats.bvh_export import bvh_joint_points, skeleton_to_bvh
from ikpose.formats.bvh_parse import read_bvh
from ikpose.jobs.blender.bvh_check import blender_joint_positions, compare_with_ikpose
from ikpose.jobs.blender.pose_back import asf_dofs_from_world, world_from_blender
from ikpose.jobs.blender.rig import export_rigs
from ikpose.jobs.blender.rig_spec import frames, limb_handles, natural_bends
from ikpose.jobs.blender.runner import BlenderError, find_blender, run_script
from ikpose.posing.poles import pole_side
from ikpose.posing.preferred import character_frame

pytestmark = pytest.mark.blender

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
    hip, foot = fk.starts[skel.index("lfemur")], fk.ends[skel.index("ltibia")]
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
    # the knee: rx -5..150 degrees about the bone's (unflipped) x axis, for IK cut at straight (no hyperextension)
    knee = res["limits"]["ltibia"][fr[skel.index("ltibia")].axis_of[0]]
    assert np.degrees(knee) == pytest.approx([0, 150], abs=1e-3)
    cons = {c["name"]: c for c in res["constraints"]}
    assert set(cons) == {"IK left leg", "IK right leg", "IK left arm", "IK right arm"}
    # chains: the two bones of the limb + the tip at the ankle (wrist); the foot (hand) turns with the target
    assert cons["IK left leg"]["chain_count"] == 3 and cons["IK left leg"]["bone"] == "lfoot.ik"
    assert cons["IK left arm"]["chain_count"] == 3
    assert all(c["pole"] is not None and c["use_tail"] for c in cons.values())
    assert res["object_rotation"] == pytest.approx([math.pi / 2, 0, 0], abs=1e-6)


def test_rig_holds_the_ikpose_pose(rig):
    skel, pose, res, _ = rig
    fk = forward_kinematics(skel, pose)
    heads = np.array([res["basis"][n]["head"] for n in skel.names])
    assert np.abs(heads - fk.starts).max() <= 1e-5 * skel.height
    tip = np.asarray(res["basis"]["lfoot.ik"]["tail"])
    assert np.linalg.norm(tip - fk.ends[skel.index("ltibia")]) <= 1e-5 * skel.height  # the handle is the ankle
    # the foot keeps its turn: it copies the target's rotation, which starts at the foot's own
    assert np.allclose(res["evaluated"]["lfoot"]["matrix"], res["basis"]["lfoot"]["matrix"], atol=1e-4)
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


# ----------------------------------------------------------------------------- every shared skeleton, from rest

#: the skeletons exported from their rest pose: the bundled one and every shared ASF
REST_RIGS = ["bundled"] + [str(p.relative_to(MOCAP)) for p in ASF_FILES]
#: limbs whose knee is a free ball joint bent off every bone axis: an axis-aligned hinge cannot follow its plane
OFF_AXIS_KNEES = {"other/pyasfamc_test.asf"}
#: the limb rule (core.limbs) takes this file's clavicle and upper arm as its arms' two bones (the "elbow" at the
#: shoulder); from its pre-bend the shoulder straightens less exactly, so its rest is held to 1% of the height
SHOULDER_BENDS = {"other/endorphin_character01.asf"}
#: moves of a foot or hand target, in limb lengths: (name, direction, pulled toward the limb's top)
MOVES = [(f"{d}{'+in' if pull else ''}", d, pull) for d in ("forward", "up", "sideways", "back") for pull in (0.0, 0.2)]
POLES = ("up", "down", "forward", "back", "out", "in")


def _limb_cases(skel):
    """The moves and pole flips of every leg and arm with a natural bend, in one list of
    ``(payload move, case)``; a case is ``(limb, move name, upper, lower, side, length, pole)``."""
    frame = character_frame(skel)
    handles = limb_handles(skel, [m for m in ikpose.core.limbs.limbs(skel) if m.kind in ("leg", "arm")])
    natural = natural_bends(skel, frames(skel), handles)
    if frame is None or not natural:
        return []
    up, fwd = frame
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    out = []
    for h in handles:
        if h.mid not in natural:
            continue
        bend = natural[h.mid].bend
        side = pole_side(skel, rest, bend)
        length = float(skel.lengths[bend.upper] + skel.lengths[bend.lower])
        top, ankle = fk.starts[bend.upper], fk.ends[bend.lower]
        along = (ankle - top) / np.linalg.norm(ankle - top)
        lateral = np.cross(up, fwd)
        outward = np.sign((ankle - fk.starts[0]) @ lateral) * lateral
        dirs = {"forward": fwd, "back": -fwd, "up": up, "down": -up, "sideways": outward, "out": outward,
                "in": -outward}
        bones = [skel.names[bend.upper], skel.names[bend.lower], f"{skel.names[h.effector]}.ik"]
        for name, d, pull in MOVES:
            target = ankle + 0.2 * length * dirs[d] - pull * length * along
            out.append(({"ik": h.name, "target": target.tolist(), "bones": bones},
                        (h.name, name, bend.upper, bend.lower, side, length, None)))
        target = ankle - 0.35 * length * along  # bent enough for the plane to show
        for name in POLES:
            if abs(dirs[name] @ along) < 0.5:  # a pole across the limb
                pole = fk.starts[bend.lower] + length * dirs[name]
                out.append(({"ik": h.name, "target": target.tolist(), "pole": pole.tolist(), "bones": bones},
                            (h.name, f"pole {name}", bend.upper, bend.lower, side, length, pole)))
    return out


@pytest.fixture(scope="module")
def rest_rigs(tmp_path_factory, default_asf, blender):
    """Every skeleton's rig exported from its rest pose (one Blender launch) and, in one more,
    each leg's and arm's target moved forward, up, sideways and back by 0.2 limb lengths
    (alone and pulled in toward the hip or shoulder) and its pole flipped round the limb."""
    tmp = tmp_path_factory.mktemp("rest_rigs")
    found = {}
    for label in REST_RIGS:
        skel = ikpose.load_skeleton(default_asf if label == "bundled" else MOCAP / label)
        cases = _limb_cases(skel)
        if cases:
            found[label] = (skel, cases, tmp / (label.replace("/", "_") + ".blend"))
    export_rigs([(skel, None, out) for skel, _, out in found.values()], blender=blender)
    res = run_script("rig_check", {"rigs": [{"path": str(out), "moves": [c[0] for c in cases]}
                                            for _, cases, out in found.values()]}, blender=blender)
    return {label: (*found[label], r) for label, r in zip(found, res["rigs"], strict=True)}


def _rest_rig(rest_rigs, label):
    if label not in rest_rigs:
        pytest.skip(f"{label}: no leg or arm with a preferred bend")
    return rest_rigs[label]


def _knee_offsets(skel, cases, result):
    """``(case, signed offset along the wanted side, offset length, target miss, target distance)`` per move,
    in limb lengths: the knee's (elbow's) distance from the line top -> ankle, toward the natural side (a pole:
    toward the pole); the target's miss and its distance from the limb's top joint (which the chain does not move)."""
    out = []
    for (move, case), got in zip(cases, result["moves"], strict=True):
        limb, name, upper, lower, side, length, pole = case
        b = got["bones"]
        top, knee = np.asarray(b[skel.names[upper]]["head"]), np.asarray(b[skel.names[lower]]["head"])
        ankle = np.asarray(b[skel.names[lower]]["tail"])
        axis = (ankle - top) / np.linalg.norm(ankle - top)
        off = (knee - top) - ((knee - top) @ axis) * axis
        want = side if pole is None else pole - top
        want = want - (want @ axis) * axis
        miss = np.linalg.norm(np.asarray(b[move["bones"][2]]["tail"]) - move["target"])
        reach = np.linalg.norm(np.asarray(move["target"]) - top)
        out.append((case, float(off @ want / np.linalg.norm(want)) / length, float(np.linalg.norm(off)) / length,
                    miss / length, reach / length))
    return out


def _rest_params():
    params = []
    for label in REST_RIGS:
        marks = [pytest.mark.xfail(strict=True, reason="its knees are free ball joints whose preferred bend is off "
                                   "every bone axis; Blender's IK hinge turns about a bone axis")] \
            if label in OFF_AXIS_KNEES else []
        params.append(pytest.param(label, marks=marks, id=label))
    return params


def test_rest_rigs_hold_the_rest_pose(rest_rigs):
    """With the IK on at its saved targets, every rest rig shows the rest pose (its straight limbs start IK
    from a 5 degree pre-bend and straighten again)."""
    assert "bundled" in rest_rigs
    for label, (skel, _, _, res) in rest_rigs.items():
        fk = forward_kinematics(skel, skel.rest_pose())
        heads = np.array([res["evaluated"][n]["head"] for n in skel.names])
        worst = np.abs(heads - fk.starts).max() / skel.height
        assert worst <= (1e-2 if label in SHOULDER_BENDS else 2e-3), f"{label}: a joint {worst:.1e} of the height away"


@pytest.mark.parametrize("label", _rest_params())
def test_rest_rig_knees_and_elbows_bend_their_natural_way(rest_rigs, label):
    """From the rest pose, moving a foot or a hand forward, up, sideways or back (0.2 limb lengths, and
    the same pulled in) never bends the knee (elbow) behind the line top -> ankle (the issue saw CMU knees
    0.042 leg lengths behind); where the limb has to fold it folds to its natural side, and the target is met."""
    skel, cases, _, res = _rest_rig(rest_rigs, label)
    bad = []
    for case, along, size, miss, reach in _knee_offsets(skel, cases, res):
        if case[6] is not None:
            continue
        if along < -0.005 or (reach < 0.95 and (along < 0.05 or miss > 1e-3)):
            bad.append(f"{case[0]} {case[1]}: knee {along:+.3f} (|{size:.3f}|), miss {miss:.1e}")
    assert not bad, f"{label}: " + "; ".join(bad)


@pytest.mark.parametrize("label", _rest_params())
def test_rest_rig_poles_are_honoured_every_way_round(rest_rigs, label):
    """A pole moved above, below, in front of, behind or to either side of a bent limb (across it) takes
    the knee (elbow) with it: the bend points within about 45 degrees of the pole."""
    skel, cases, _, res = _rest_rig(rest_rigs, label)
    bad = []
    seen = 0
    for case, along, size, miss, _ in _knee_offsets(skel, cases, res):
        if case[6] is None:
            continue
        seen += 1
        if along < 0.05 or along < 0.7 * size or miss > 1e-3:
            bad.append(f"{case[0]} {case[1]}: toward the pole {along:+.3f} of |{size:.3f}|, miss {miss:.1e}")
    assert seen >= 4 and not bad, f"{label}: " + "; ".join(bad)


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

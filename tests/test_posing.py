"""Posing: limb chains, preferred angles, poles, posture in the null space, hips,
drags that return, task files and the solve flags, on every skeleton in ../shared/mocap."""

from __future__ import annotations

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import MOCAP, need_mocap
from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import chain_bones, limb_chain, limbs
from ikpose.errors import IKInputError, TaskFileError
from ikpose.formats.loading import load_skeleton
from ikpose.posing import Handle, RootMotion, Task, auto_pole, bends, drag_solve, pin_handle, place_poles, solve_task
from ikpose.posing.preferred import bend_angle, character_frame, knee_side, seed_bends
from ikpose.posing.taskfile import load_task, parse_task, save_task
from ikpose.solvers import Goal, IKProblem, Posture, get_solver

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / "assets" / "asf" / "ikpose_humanoid.asf"
FILES = [BUNDLED] + (sorted(MOCAP.rglob("*.asf")) + sorted(MOCAP.rglob("*.bvh")) if MOCAP.is_dir() else [])


def _skel(path):
    if not Path(path).exists():
        need_mocap(str(Path(path).relative_to(MOCAP)))
    return load_skeleton(path)


def _cmu16():
    return _skel(MOCAP / "cmu" / "16.asf")


def test_limb_chain_is_the_default_of_a_goal_and_leaves_the_spine_alone():
    skel = _cmu16()
    rest = skel.rest_pose()
    hand = forward_kinematics(skel, rest).ends[skel.index("lhand")]
    prob = IKProblem.build(skel, [Goal("lhand", tuple(hand + [-3.0, 6.0, 4.0]), chain="limb")])
    moving = {skel.names[int(b)] for b in skel.layout.bone[prob.active]}
    assert moving == {"lclavicle", "lhumerus", "lradius", "lwrist", "lhand"}
    assert [skel.names[b] for b in chain_bones(skel, "lfoot", "limb")] == ["lfoot", "ltibia", "lfemur", "lhipjoint"]
    assert [skel.names[b] for b in chain_bones(skel, "head", "limb")] == ["head", "upperneck", "lowerneck"]
    assert list(chain_bones(skel, "lhand", "root")) == list(skel.chain("lhand"))
    r = get_solver("dls").solve(prob, rest)
    assert r.converged
    spine = [d for b in ("lowerback", "upperback", "thorax") for d in range(skel.dof_slice(b).start,
                                                                          skel.dof_slice(b).stop)]
    assert np.all(r.pose.dofs[spine] == rest.dofs[spine])
    with pytest.raises(IKInputError, match="chain"):
        IKProblem.build(skel, [Goal("lhand", (1.0, 2.0, 3.0), chain="arm")])


@pytest.mark.parametrize("path", FILES, ids=lambda p: p.name)
def test_preferred_bends_put_knees_forward_and_elbows_back(path):
    """Every leg and arm of every skeleton gets a preferred bend; the knee of the preferred
    pose lies forward of the hip-ankle line and the elbow behind the shoulder-wrist line
    (forward judged independently: the toes, where the feet are level)."""
    skel = _skel(path)
    found = [m for m in limbs(skel) if m.kind in ("leg", "arm")]
    if not found:  # a skeleton without legs or arms (a bare chain) has nothing to bend
        assert bends(skel) == ()
        return
    frame = character_frame(skel)
    assert frame is not None
    up, fwd = frame
    fk = forward_kinematics(skel, skel.rest_pose())
    for m in found:
        if m.kind == "leg" and m.effector != m.mid:
            toe = fk.ends[m.effector] - fk.starts[m.effector]
            flat = toe - (toe @ up) * up
            if np.linalg.norm(flat) > 0.7 * np.linalg.norm(toe):
                assert flat @ fwd > 0, f"{m.name}: the toes point backward of 'forward'"
    pref = skel.rest_pose()
    for bd in bends(skel):
        pref.dofs[list(bd.dofs)] = bd.preferred
        assert np.all(skel.limits[list(bd.dofs), 0] <= pref.dofs[list(bd.dofs)] + 1e-12)
        assert np.all(pref.dofs[list(bd.dofs)] <= skel.limits[list(bd.dofs), 1] + 1e-12)
    fkp = forward_kinematics(skel, pref)
    for bd in bends(skel):
        side = knee_side(fkp, bd)
        assert side is not None and math.degrees(bend_angle(fkp, bd)) > 5
        assert (side @ fwd > 0.5) == (bd.limb.kind == "leg"), (bd.limb.name, side, fwd)


def test_a_straight_leg_that_must_fold_is_seeded_into_its_range():
    skel = _cmu16()
    rest = skel.rest_pose()
    knee = skel.dof_index("ltibia.rx")
    straight = rest.copy()
    straight.dofs[knee] = math.radians(-8)  # hyperextended, inside the file's -10..170
    leg = [bd for bd in bends(skel) if bd.lower == skel.index("ltibia")]
    seeded, changed = seed_bends(skel, straight, leg)
    assert changed == [skel.index("ltibia")] and seeded.dofs[knee] == pytest.approx(math.radians(20))
    bent = rest.copy()
    bent.dofs[knee] = math.radians(45)
    assert seed_bends(skel, bent, leg)[1] == []  # bent the right way: left alone


@pytest.mark.parametrize("method", ["dls", "sdls", "jacobian-analytic", "jacobian-numeric", "ccd", "fabrik"])
def test_with_the_aids_no_knee_bends_backward_reaching_forward(method):
    """The foot forward and up from the rest pose: a straight knee could fold either way; with
    the aids (preferred angle, no hyperextension) it never bends backward, whatever the method."""
    skel = _cmu16()
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    up, fwd = character_frame(skel)
    target = fk.ends[skel.index("lfoot")] + 5.0 * fwd + 2.5 * up
    res, built = solve_task(skel, rest, Task((Handle("lfoot", tuple(target)),)), method)
    assert res.converged, (method, res.reason, res.error)
    assert res.pose.dofs[skel.dof_index("ltibia.rx")] >= 0.0


def test_a_soft_posture_never_keeps_a_goal_from_being_reached():
    """The posture pulls in the null space of the goals: the goal is met exactly, and the
    dofs it does not need stay nearer the reference than without it."""
    skel = _cmu16()
    rest = skel.rest_pose()
    hand = forward_kinematics(skel, rest).ends[skel.index("lhand")]
    goal = Goal("lhand", tuple(hand + [-4.0, 5.0, 6.0]), chain="root")
    bare = get_solver("dls").solve(IKProblem.build(skel, [goal]), rest)
    held = get_solver("dls").solve(IKProblem.build(skel, [goal, Posture(reference=rest, stiffness=1.0)]), rest)
    assert bare.converged and held.converged and held.errors[0] <= 1e-4 * skel.height
    assert np.sum((held.pose.dofs - rest.dofs) ** 2) < np.sum((bare.pose.dofs - rest.dofs) ** 2)


@pytest.mark.parametrize("path", [MOCAP / "cmu" / "16.asf", MOCAP / "other" / "vicon_fullbody5_B0035.asf", BUNDLED],
                         ids=lambda p: p.name)
def test_the_pole_decides_which_way_the_knee_points(path):
    """A foot target with the pole in front and to the left, then in front and to the right:
    the knee follows the pole's side."""
    skel = _skel(path)
    rest = skel.rest_pose()
    leg = next(m for m in limbs(skel) if m.kind == "leg")
    foot = skel.names[leg.effector]
    fk = forward_kinematics(skel, rest)
    up, fwd = character_frame(skel)
    across = np.cross(up, fwd)
    seg = next(bd for bd in bends(skel) if bd.lower == leg.mid)
    length = float(skel.lengths[seg.upper] + skel.lengths[seg.lower])
    target = fk.ends[leg.effector] + 0.35 * length * up + 0.15 * length * fwd
    sides = []
    for s in (-1.0, 1.0):
        pole = fk.starts[seg.lower] + length * (fwd + 0.8 * s * across)
        res, built = solve_task(skel, rest, Task((Handle(foot, tuple(target), pole=tuple(pole)),)), "dls")
        assert res.converged
        side = knee_side(forward_kinematics(skel, res.pose), seg)
        sides.append(float(side @ across))
        assert side @ fwd > 0  # forward, never backward
    assert sides[0] < 0 < sides[1], sides


def test_auto_pole_points_where_the_limb_bends():
    skel = _cmu16()
    rest = skel.rest_pose()
    up, fwd = character_frame(skel)
    fk = forward_kinematics(skel, rest)
    knee = fk.starts[skel.index("ltibia")]
    assert (auto_pole(skel, rest, "lfoot") - knee) @ fwd > 0
    elbow = fk.starts[skel.index("lradius")]
    assert (auto_pole(skel, rest, "lhand") - elbow) @ fwd < 0
    assert auto_pole(skel, rest, "head") is None


@pytest.mark.parametrize("path", [p for p in FILES if "vincentluczkow" not in p.name], ids=lambda p: p.name)
def test_hips_down_with_the_feet_planted(path):
    """Drag the hips down a fifth of the leg (hip to ankle) with both feet pinned: the root
    goes there without turning, the feet stay put and flat, the knees bend forward."""
    skel = _skel(path)
    legs = [m for m in limbs(skel) if m.kind == "leg"]
    if len(legs) < 2:
        pytest.skip(f"{path.name}: fewer than two legs")
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    up, fwd = character_frame(skel)
    seg = {bd.lower: bd for bd in bends(skel)}
    leg_len = float(sum(skel.lengths[b] for b in (seg[legs[0].mid].upper, legs[0].mid)))
    hips = fk.starts[0] - 0.2 * leg_len * up
    task = Task((Handle(skel.names[0], tuple(hips)),) + tuple(pin_handle(skel, rest, skel.names[m.effector])
                                                             for m in legs[:2]), root=RootMotion.TRANSLATE)
    res, _ = solve_task(skel, rest, place_poles(skel, rest, task), "dls")
    assert res.converged, (res.reason, res.errors)
    fk1 = forward_kinematics(skel, res.pose)
    np.testing.assert_allclose(fk1.starts[0], hips, atol=1e-9)
    np.testing.assert_allclose(fk1.R_world[0], fk.R_world[0], atol=1e-12)
    for m in legs[:2]:
        assert np.linalg.norm(fk1.ends[m.effector] - fk.ends[m.effector]) <= 1e-4 * skel.height
        side = knee_side(fk1, seg[m.mid])
        assert side is not None and side @ fwd > 0.5


@pytest.mark.parametrize("method", ["dls", "ccd", "fabrik"])
def test_the_hips_alone_go_where_they_are_put(method):
    """A handle on the root and nothing else (``solve --effector root``): the body moves there
    whole, converged at once, with or without the aids."""
    skel = load_skeleton(BUNDLED)
    rest = skel.rest_pose()
    target = (5.0, -3.0, 12.5)
    for aids in (True, False):
        res, _ = solve_task(skel, rest, Task((Handle(skel.names[0], target),)), method, aids=aids)
        assert res.converged, (aids, res.reason)
        np.testing.assert_allclose(forward_kinematics(skel, res.pose).starts[0], target, atol=1e-12)
        np.testing.assert_allclose(res.pose.dofs, rest.dofs, atol=1e-12)


def test_a_drag_loop_gives_back_the_pose_it_began_with():
    skel = _cmu16()
    rest = skel.rest_pose()
    shoulder = forward_kinematics(skel, rest).starts[skel.index("lhumerus")]
    t0 = shoulder + np.array([5.0, 6.0, 5.0])  # within reach of the arm (about 11 units)
    start_res, _ = solve_task(skel, rest, Task((Handle("lhand", tuple(t0)),)), "dls")
    assert start_res.converged
    start = start_res.pose
    task = place_poles(skel, start, Task((Handle("lhand", tuple(t0)),)))
    pose = start
    for k in range(1, 13):
        th = 2 * math.pi * k / 12
        p = t0 + 3.0 * np.array([math.sin(th), math.cos(th) - 1.0, 0.0])
        pose = drag_solve(skel, start, pose, task.with_handle(task.handle("lhand").moved(p)))[0].pose
    assert np.max(np.abs(np.degrees(pose.dofs - start.dofs))) < 1.0


def test_task_files_round_trip_and_bad_ones_name_the_line(tmp_path):
    skel = _cmu16()
    rest = skel.rest_pose()
    task = Task((Handle("lhand", (8.0, 18.0, 6.0), pole=(9.0, 10.0, -8.0), twist=15.0),
                 pin_handle(skel, rest, "rfoot"), Handle("head", aim=(0.0, 30.0, 40.0))),
                root=RootMotion.BOTH, chain=3, stiffness={"lowerback": 6.0}, preferred={"ltibia.rx": 0.4},
                posture=0.5)
    path = tmp_path / "t.json"
    save_task(path, task, "16.asf")
    back = load_task(path)
    assert back.root is RootMotion.BOTH and back.chain == 3 and back.posture == 0.5
    assert back.stiffness == {"lowerback": 6.0} and back.preferred["ltibia.rx"] == pytest.approx(0.4)
    for a, b in zip(task.handles, back.handles, strict=False):
        assert (a.bone, a.target, a.pinned, a.pole, a.aim) == (b.bone, b.target, b.pinned, b.pole, b.aim)
        assert a.twist == b.twist
        if a.orientation is not None:
            np.testing.assert_allclose(a.orientation, b.orientation, atol=1e-12)
    text = '{"handles": [\n  {"bone": "lhand", "target": [1, 2, 3]},\n  {"bone": "rfoot", "target": [1, 2]}\n]}'
    with pytest.raises(TaskFileError, match=r":3: handle 2: target must be a list of 3 numbers"):
        parse_task(text, "x.json")
    with pytest.raises(TaskFileError, match=r":2: not valid JSON"):
        parse_task('{"handles": [\n  {"bone": "lhand",}]}', "x.json")
    with pytest.raises(TaskFileError, match="unknown key 'tragets'"):
        parse_task('{"handles": [{"bone": "lhand", "tragets": [1, 2, 3]}]}', "x.json")


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "ikpose", "solve", *map(str, args)], capture_output=True, text=True,
                          timeout=120, cwd=ROOT)


def test_solve_takes_goals_pins_poles_orientations_a_root_mode_and_a_task_file(tmp_path):
    skel = _cmu16()
    path = MOCAP / "cmu" / "16.asf"
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    up, fwd = character_frame(skel)
    foot = fk.ends[skel.index("lfoot")] + 4.0 * fwd + 3.0 * up
    pole = fk.starts[skel.index("ltibia")] + 10.0 * fwd
    saved = tmp_path / "task.json"
    r = _cli(path, "--goal", "lfoot", *foot, "--pin", "rfoot", "--pole", "lfoot", *pole, "--orient", "head", 0, 10, 0,
             "--root", "none", "--chain", "limb", "--json", "--save-task", saved)
    assert r.returncode == 0, r.stderr
    out = json.loads(r.stdout)
    kinds = {(g["kind"], g["bone"]) for g in out["goals"]}
    assert {("position", "lfoot"), ("position", "rfoot"), ("orientation", "rfoot"), ("pole", "ltibia"),
            ("orientation", "head")} <= kinds
    assert out["converged"] and out["aids"] and out["root"] == "none" and out["chain"] == "limb"
    lfoot = next(g for g in out["goals"] if g["bone"] == "lfoot")
    assert lfoot["chain"] == "limb" and lfoot["pole"] == pytest.approx(list(pole))
    again = _cli(path, "--task", saved, "--json")
    assert again.returncode == 0, again.stderr
    back = json.loads(again.stdout)["pose"]
    assert back["root"] == pytest.approx(out["pose"]["root"])
    for bone, vals in out["pose"]["bones"].items():
        assert back["bones"][bone] == pytest.approx(vals, abs=1e-9), bone
    for bad, says in [(["--pole", "lfoot", 1, 2, 3], "give lfoot a goal or a pin first"),
                      (["--goal", "lhand", 1, 2, 3, "--chain", "arm"], "limb, root or a number"),
                      (["--goal", "lhand", 1, 2, 3, "--root", "sideways"], "invalid choice"),
                      ([], "nothing to solve"), (["--task", tmp_path / "missing.json"], "missing.json")]:
        r = _cli(path, *bad)
        assert r.returncode == 2 and says in r.stderr and "Traceback" not in r.stderr, (bad, r.stderr)
        assert len(r.stderr.strip().splitlines()) <= 2


def test_limb_chain_rule_is_derived_from_the_tree():
    """A limb chain stops below the nearest bone with three or more children (or the root):
    checked against the tree for every bone of every skeleton."""
    for path in FILES:
        skel = _skel(path)
        kids = np.bincount(np.asarray(skel.parents[1:]), minlength=skel.n_bones)
        for b in range(1, skel.n_bones):
            chain = [int(x) for x in limb_chain(skel, b)]
            above = int(skel.parents[chain[-1]])
            assert above == 0 or kids[above] >= 3, (path.name, skel.names[b])
            assert all(kids[x] < 3 for x in chain[1:]), (path.name, skel.names[b])


def test_set_and_assume_preferred_angles():
    """Bend the knees, set the preferred angle from that pose, straighten, assume it: the
    knees come back to the bend they had; a task carrying those angles seeds them."""
    from ikpose.posing import assume_preferred, preferred_from_pose, preferred_pose

    skel = _cmu16()
    rest = skel.rest_pose()
    bent = rest.copy()
    knee = skel.dof_index("ltibia.rx")
    bent.dofs[knee] = math.radians(55)
    prefs = preferred_from_pose(skel, bent)
    assert prefs == {"ltibia.rx": pytest.approx(math.radians(55))}
    task = Task((Handle("lfoot", (1.0, -10.0, 4.0)),), preferred=prefs)
    back = assume_preferred(skel, rest, preferred_pose(skel, task))
    assert back.dofs[knee] == pytest.approx(math.radians(55))
    assert back.dofs[skel.dof_index("rtibia.rx")] == pytest.approx(math.radians(20))  # the default elsewhere
    assert np.all(back.dofs[skel.dof_slice("lfemur")] == rest.dofs[skel.dof_slice("lfemur")])


@pytest.mark.parametrize("name, task, method", [
    ("bvh/imusim_16_15.bvh", "touch-head", "jacobian-analytic"),
    ("bvh/imusim_16_15.bvh", "foot-forward", "ccd"),
    ("other/blade_trial1.asf", "foot-forward", "ccd")])
def test_a_limb_without_limits_left_bent_backward_is_swung_round(name, task, method):
    """Knees and elbows whose files give no limits: where a method leaves one bent the wrong
    way, the aids swing the limb round its hip-to-ankle line (the foot stays) and solve again:
    the pose is natural (these three were bent backward by 10-160 degrees before)."""
    from ikpose.jobs.posing_tasks import measure

    skel = _skel(MOCAP / name)
    m = measure(skel, task, method, loop_steps=4)
    assert m is not None and m.natural() == [], m


def test_hips_turn_helps_a_limb_handle():
    """Root motion "rotate" with the default limb chain: the hips turn toward a hand target
    the arm alone cannot reach (they used to move only when the chain ran to the root)."""
    skel = _cmu16()
    rest = skel.rest_pose()
    target = tuple(forward_kinematics(skel, rest).ends[skel.index("lhand")] + np.array([-10.0, 8.0, 14.0]))
    fixed, _ = solve_task(skel, rest, Task((Handle("lhand", target),)), "dls")
    turned, _ = solve_task(skel, rest, Task((Handle("lhand", target),), root=RootMotion.ROTATE), "dls")
    turn = forward_kinematics(skel, turned.pose).R_world[0]
    assert np.degrees(np.arccos(np.clip((np.trace(turn) - 1) / 2, -1, 1))) > 5.0
    assert turned.error < fixed.error - 0.05 * skel.height * 0.1
    np.testing.assert_allclose(forward_kinematics(skel, fixed.pose).R_world[0], np.eye(3), atol=1e-12)


def test_two_handles_on_one_leg_share_its_pole():
    """A foot and its toes both dragged (or pinned): one pole steers the knee (two pole terms
    on one knee were refused: "the bone already has goal 1")."""
    skel = _cmu16()
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    task = Task((Handle("lfoot", tuple(fk.ends[skel.index("lfoot")] + [0.0, 3.0, 3.0])),
                 pin_handle(skel, rest, "ltoes")))
    res, built = solve_task(skel, rest, task, "dls")
    assert len(built.pole_points) == 1 and res.reason.value in ("converged", "unreachable")


@pytest.mark.parametrize("root", [RootMotion.TRANSLATE, RootMotion.ROTATE, RootMotion.BOTH])
@pytest.mark.parametrize("path", ["bundled", "cmu/16.asf"])
def test_free_hips_move_only_as_far_as_the_hands_need(path, root):
    """A hand nudged off its straight rest: the elbow bends toward its side (seeded) and the hips,
    though free, stay put, as with "hips stay" (the body used to slide off by two thirds of its
    height); a target beyond the arm's reach still carries the hips along."""
    from ikpose.formats.resources import default_skeleton_path

    skel = load_skeleton(default_skeleton_path() if path == "bundled" else need_mocap(path))
    pose = skel.rest_pose()
    fk = forward_kinematics(skel, pose)
    hand = fk.ends[skel.index("rhand")]
    nudged = hand + np.array([0.005, -0.004, -0.001]) * skel.height
    held, _ = solve_task(skel, pose, Task((Handle("rhand", tuple(nudged)),), RootMotion.NONE), "dls")
    free, _ = solve_task(skel, pose, Task((Handle("rhand", tuple(nudged)),), root), "dls")
    assert held.converged and free.converged
    moved = np.linalg.norm(forward_kinematics(skel, free.pose).ends - fk.ends, axis=1)
    moved_held = np.linalg.norm(forward_kinematics(skel, held.pose).ends - fk.ends, axis=1)
    assert moved.max() <= moved_held.max() + 0.01 * skel.height, (moved.max(), moved_held.max())
    assert np.linalg.norm(free.pose.root_translation - pose.root_translation) <= 0.01 * skel.height
    if root is RootMotion.ROTATE:
        return
    far = hand + np.array([0.0, 0.0, 0.4]) * skel.height  # well in front: the arm alone cannot reach
    res, _ = solve_task(skel, pose, Task((Handle("rhand", tuple(far)),), root), "dls")
    assert res.converged and np.linalg.norm(res.pose.root_translation - pose.root_translation) > 0.05 * skel.height

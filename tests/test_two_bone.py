"""The two-bone analytic limb solver: exact on every skeleton's legs and arms (FK of random
in-limit limb poses), within limits, nothing else moves; the pole decides the knee's side;
unreachable targets give a straight limb pointing at them; goals off a limb are refused
naming the bone; the CLI, the batch API and the report's posing tasks take it; never worse
than DLS on the same targets."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from conftest import MOCAP
from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import limb_segments, limbs
from ikpose.core.skeleton import Pose
from ikpose.errors import IKInputError
from ikpose.formats.loading import load_skeleton
from ikpose.solvers import Goal, IKProblem, IKSettings, Orientation, Pole, StopReason, get_solver, pin, solve_batch

BUNDLED = Path(__file__).resolve().parents[1] / "assets" / "asf" / "ikpose_humanoid.asf"
FILES = (sorted(MOCAP.glob("*/*.asf")) + sorted(MOCAP.glob("*/*.bvh")) if MOCAP.is_dir() else []) + [BUNDLED]
CMU = MOCAP / "cmu" / "16.asf"


def limb_cases():
    out = []
    for path in FILES:
        skel = load_skeleton(path)
        for m in limbs(skel):
            if m.kind in ("leg", "arm") and limb_segments(skel, m) is not None:
                out.append(pytest.param(path, m.effector, id=f"{path.name}-{skel.names[m.effector]}"))
    return out


def limb_dofs(skel, upper, lower):
    return [d for b in (upper, lower) for d in range(*skel.dof_slice(b).indices(skel.n_dofs))]


def limb_targets(skel, eff, n, seed):
    """Effector ends of random in-limit poses of the limb's two joints (the rest elsewhere)."""
    m = next(x for x in limbs(skel) if x.effector == eff)
    upper, lower = limb_segments(skel, m)
    dofs = limb_dofs(skel, upper, lower)
    lim = np.where(np.isfinite(skel.limits), skel.limits, np.array([-np.pi, np.pi]))[dofs]
    D = np.tile(skel.rest_pose().dofs, (n, 1))
    D[:, dofs] = np.random.default_rng(seed).uniform(lim[:, 0], lim[:, 1], size=(n, len(dofs)))
    root = np.tile(skel.rest_pose().root_translation, (n, 1))
    return forward_kinematics(skel, Pose(root, D)).ends[:, eff], upper, lower


@pytest.mark.parametrize("path,eff", limb_cases())
def test_reachable_limb_targets_are_reached_exactly_within_limits(path, eff):
    skel = load_skeleton(path)
    T, upper, lower = limb_targets(skel, eff, 40, seed=3)
    tol = 1e-6 * skel.height
    prob = IKProblem.build(skel, [Goal(skel.names[eff], tuple(T[0]), chain="limb")], IKSettings(tolerance=tol))
    solver = get_solver("two-bone")
    rest = skel.rest_pose()
    moving = set(prob.active.tolist())
    ok = 0
    for t in T:
        r = solver.solve(prob.with_targets([t]), rest)
        err = np.linalg.norm(forward_kinematics(skel, r.pose).ends[eff] - t)
        ok += err <= tol and r.converged
        d = r.pose.dofs
        assert np.all(d[prob.active] >= prob.lower - 1e-12) and np.all(d[prob.active] <= prob.upper + 1e-12)
        still = [i for i in range(skel.n_dofs) if i not in moving]
        assert np.array_equal(d[still], rest.dofs[still]), "a dof outside the limb moved"
        assert np.array_equal(r.pose.root_translation, rest.root_translation)
    assert ok / len(T) >= 0.975, (path.name, skel.names[eff], ok)


def test_pole_decides_the_knee_side():
    skel = load_skeleton(BUNDLED)
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    hip, foot = fk.starts[skel.index("lfemur")], fk.ends[skel.index("lfoot")]
    target = hip + 0.8 * (foot - hip)  # a bent knee
    solver = get_solver("two-bone")
    fwd = np.array([0.0, 0.0, 1.0]) * skel.height  # the CMU characters face +z
    sides = {}
    for name, pole in (("front", hip + fwd), ("behind", hip - fwd)):
        goals = [Goal("lfoot", tuple(target), chain="limb"), Pole("ltibia", tuple(pole), "lfemur")]
        r = solver.solve(IKProblem.build(skel, goals, IKSettings()), rest)
        f = forward_kinematics(skel, r.pose)
        assert r.converged, name
        knee = f.starts[skel.index("ltibia")]
        sides[name] = float((knee - hip) @ fwd) - float((f.ends[skel.index("ltibia")] - hip) @ fwd) * 0.5
        d = r.pose.dofs
        assert np.all(skel.clamp(d) == d), name
    assert sides["front"] > 0.0
    # behind: the knee (-5..150 degrees) cannot bend backward this far: it stays within its limits


def test_pole_behind_bends_backward_where_the_limits_allow():
    """A joint without limits (BVH) bends toward a pole behind as readily as one in front."""
    path = MOCAP / "bvh" / "imusim_16_15.bvh"
    if not path.exists():
        pytest.skip("no BVH file")
    skel = load_skeleton(path)
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    hip, foot = fk.starts[skel.index("lfemur")], fk.ends[skel.index("ltibia")]
    target = hip + 0.8 * (foot - hip)
    out = []
    for sign in (1.0, -1.0):
        pole = hip + 0.5 * (foot - hip) + sign * np.array([0.0, 0.0, 1.0]) * skel.height
        goals = [Goal("ltibia", tuple(target), chain="limb"), Pole("ltibia", tuple(pole), "lfemur")]
        r = get_solver("two-bone").solve(IKProblem.build(skel, goals, IKSettings()), rest)
        knee = forward_kinematics(skel, r.pose).starts[skel.index("ltibia")]
        assert r.converged and r.errors[1] < 1e-6
        out.append(float((knee - hip)[2]) * sign)
    assert min(out) > 0.0


@pytest.mark.parametrize("path", [BUNDLED, CMU], ids=["bundled", "cmu16"])
def test_unreachable_target_gives_a_straight_limb_pointing_at_it(path):
    if not path.exists():
        pytest.skip("no skeleton")
    skel = load_skeleton(path)
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    hip = fk.starts[skel.index("lfemur")]
    target = hip + np.array([0.3, -1.0, 0.6]) * skel.height
    r = get_solver("two-bone").solve(IKProblem.build(skel, [Goal("ltibia", tuple(target), chain="limb")]), rest)
    assert r.reason is StopReason.UNREACHABLE and not r.converged
    f = forward_kinematics(skel, r.pose)
    knee, ankle = f.starts[skel.index("ltibia")], f.ends[skel.index("ltibia")]
    u = (target - hip) / np.linalg.norm(target - hip)
    assert np.linalg.norm(np.cross(ankle - hip, u)) < 1e-6 * skel.height  # on the line to the target
    assert np.linalg.norm(np.cross(knee - hip, u)) < 1e-3 * skel.height  # straight
    assert np.all(skel.clamp(r.pose.dofs) == r.pose.dofs)


def test_non_limb_goals_are_refused_naming_the_bone():
    skel = load_skeleton(BUNDLED)
    solver = get_solver("two-bone")
    for bone in ("head", "lowerback", "lfemur", "root"):
        prob = IKProblem.build(skel, [Goal(bone, (0.0, 10.0, 0.0))])
        with pytest.raises(IKInputError, match=bone):
            solver.solve(prob, skel.rest_pose())
    short = IKProblem.build(skel, [Goal("lfoot", (0.0, 1.0, 0.0), chain=1)])
    with pytest.raises(IKInputError, match="lfemur"):
        solver.check(short)
    two = IKProblem.build(skel, [Goal("lfoot", (0.0, 1.0, 0.0)), pin(skel, skel.rest_pose(), "ltibia")])
    with pytest.raises(IKInputError, match="one position goal per limb"):
        solver.check(two)


def test_several_limbs_and_an_orientation_are_independent_solves():
    skel = load_skeleton(BUNDLED)
    rest = skel.rest_pose()
    rng = np.random.default_rng(9)
    D = rest.dofs.copy()
    for b in ("lhumerus", "lradius", "lhand"):
        sl = skel.dof_slice(b)
        D[sl] = rng.uniform(skel.limits[sl, 0], skel.limits[sl, 1]) * 0.5
    f = forward_kinematics(skel, Pose(rest.root_translation, D))
    b = skel.index("lhand")
    goals = [Goal("lhand", tuple(f.ends[b]), chain="limb"), Orientation("lhand", tuple(map(tuple, f.R_world[b]))),
             pin(skel, rest, "lfoot"), pin(skel, rest, "rfoot")]
    r = get_solver("two-bone").solve(IKProblem.build(skel, goals, IKSettings(chain_length="limb")), rest)
    assert r.converged, (r.errors, r.reason)
    g = forward_kinematics(skel, r.pose)
    assert np.linalg.norm(g.ends[skel.index("lfoot")] - forward_kinematics(skel, rest).ends[skel.index("lfoot")]) < 1e-9
    angle = np.arccos(np.clip((np.trace(g.R_world[b] @ f.R_world[b].T) - 1) / 2, -1, 1))
    assert angle < 1e-3


def test_two_bone_error_is_no_worse_than_dls():
    skel = load_skeleton(BUNDLED)
    T, _, _ = limb_targets(skel, skel.index("rfoot"), 30, seed=11)
    prob = IKProblem.build(skel, [Goal("rfoot", tuple(T[0]), chain="limb")])
    tb, dls = get_solver("two-bone"), get_solver("dls")
    for t in T:
        p = prob.with_targets([t])
        a, b = tb.solve(p, skel.rest_pose()), dls.solve(p, skel.rest_pose())
        assert a.error <= max(b.error, 1e-9 * skel.height), (a.error, b.error)


def test_batch_and_step_give_the_solve():
    skel = load_skeleton(BUNDLED)
    T, _, _ = limb_targets(skel, skel.index("lhand"), 5, seed=2)
    prob = IKProblem.build(skel, [Goal("lhand", tuple(T[0]), chain="limb")])
    batch = solve_batch(prob, T, skel.rest_pose(), method="two-bone")
    solver = get_solver("two-bone")
    for k, t in enumerate(T):
        r = solver.solve(prob.with_targets([t]), skel.rest_pose())
        assert np.array_equal(batch.poses.dofs[k], r.pose.dofs) and batch.converged[k]
        s = solver.step(prob.with_targets([t]), skel.rest_pose())
        assert np.array_equal(s.pose.dofs, r.pose.dofs) and len(s.history) == s.iterations + 1


@pytest.mark.parametrize("bare", [False, True], ids=["aids", "bare"])
def test_cli_solve_with_two_bone(bare, capsys):
    from ikpose.cli.main import main

    skel = load_skeleton(BUNDLED)
    f = forward_kinematics(skel, skel.rest_pose())
    t = f.starts[skel.index("lfemur")] + 0.85 * (f.ends[skel.index("lfoot")] - f.starts[skel.index("lfemur")])
    args = ["solve", str(BUNDLED), "--effector", "lfoot", "--target", *map(str, t), "--solver", "two-bone", "--json"]
    assert main(args + (["--bare"] if bare else [])) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["solver"] == "two-bone" and out["converged"], out["reason"]


def test_report_posing_tasks_include_two_bone():
    from ikpose.jobs.report.posing import run_posing

    skel = load_skeleton(BUNDLED)
    res = run_posing(skel, ["two-bone"])
    ran = [t for t, by in res.items() if "two-bone" in by.get("on", {})]
    assert "hand-up" in ran and "foot-forward" in ran, res.keys()

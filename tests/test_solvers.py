"""IK solvers: reachability, unreachable targets, limits, determinism, several goals,
step() vs solve(), typed errors, the batched API."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from conftest import MOCAP  # noqa: E402  (honours IKPOSE_MOCAP)
from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose
from ikpose.errors import IKInputError
from ikpose.formats.loading import load_skeleton
from ikpose.solvers import Goal, IKProblem, IKSettings, StopReason, get_solver, pin, solve_batch, solver_names
from ikpose.solvers.methods import methods

#: registry names of the solvers that take any chain (two-bone, limbs only: tests/test_two_bone.py)
GENERAL = [n for n in solver_names() if n not in {m.solver for m in methods() if m.limbs_only}]
BUNDLED = Path(__file__).resolve().parents[1] / "assets" / "asf" / "ikpose_humanoid.asf"
CMU16 = MOCAP / "cmu" / "16.asf"
VICON = MOCAP / "other" / "vicon_fullbody5_B0035.asf"

needs_mocap = pytest.mark.skipif(not MOCAP.is_dir(), reason=f"{MOCAP} is missing (real mocap skeletons)")


def _skel(path):
    if not path.exists():
        pytest.skip(f"{path} is missing")
    return load_skeleton(path)


def random_dofs(skel, n, rng):
    """Random in-limit poses of the dofs a default solve moves: the root's own rotation stays
    zero (it is locked unless ``root_rotation=True``)."""
    lim = np.where(np.isfinite(skel.limits), skel.limits, np.array([-np.pi, np.pi]))
    d = rng.uniform(lim[:, 0], lim[:, 1], size=(n, skel.n_dofs))
    d[:, skel.dof_slice(0)] = 0.0
    return d


def reachable_targets(skel, bone, n, seed):
    """End of ``bone`` for random in-limit poses (root at the origin)."""
    d = random_dofs(skel, n, np.random.default_rng(seed))
    return forward_kinematics(skel, Pose(np.zeros((n, 3)), d)).ends[:, skel.index(bone)]


def hand(skel):
    return "lhand" if "lhand" in skel.names else skel.names[max(range(skel.n_bones), key=lambda b: len(skel.chain(b)))]


# -- reachability ----------------------------------------------------------------------------
# DLS and the analytic pseudoinverse must reach >= 99%. CCD converges linearly and crawls
# along limits, so within its cap of 100 sweeps it reaches less: asserted >= 80% (measured
# 84% on cmu/16, 95% bundled, 99% vicon). The numeric pseudoinverse uses the same iteration as the analytic one: >= 97%.
CASES = [
    ("dls", "analytic", 200, 0.99),
    ("jacobian", "analytic", 200, 0.99),
    ("jacobian", "numeric", 100, 0.97),
    ("ccd", "analytic", 100, 0.80),
]


@pytest.mark.parametrize("path", [BUNDLED, CMU16, VICON], ids=["bundled", "cmu16", "vicon"])
@pytest.mark.parametrize("method,jac,n,rate", CASES, ids=[f"{m}-{j}" for m, j, _, _ in CASES])
def test_reachable_targets_are_reached(path, method, jac, n, rate):
    skel = _skel(path)
    eff = hand(skel)
    targets = reachable_targets(skel, eff, n, seed=42)
    prob = IKProblem.build(skel, [Goal(eff, tuple(targets[0]))], IKSettings(jacobian=jac))
    solver = get_solver(method)
    ok = 0
    for t in targets:
        r = solver.solve(prob.with_targets([t]), skel.zero_pose())
        ok += r.converged
        assert np.all(skel.clamp(r.pose.dofs) == r.pose.dofs)
    share = ok / n
    print(f"\nreachability {path.name} {method}/{jac}: {ok}/{n} = {share:.1%}")
    assert share >= rate, f"{path.name} {method}/{jac}: reached {share:.1%} of {n} targets (< {rate:.0%})"


# -- unreachable -------------------------------------------------------------------------------
@pytest.mark.parametrize("method", GENERAL)
def test_far_target_points_the_chain_at_it(method):
    skel = _skel(BUNDLED)
    pose = skel.rest_pose()
    # root rotation free, so no joint limit keeps the chain from pointing anywhere
    prob = IKProblem.build(skel, [Goal("lhand", (300.0, 250.0, -400.0))], IKSettings(restarts=0, root_rotation=True))
    r = get_solver(method).solve(prob, pose)
    assert np.all(np.isfinite(r.pose.dofs)) and np.all(np.isfinite(r.history))
    assert r.reason is StopReason.UNREACHABLE and not r.converged
    fk = forward_kinematics(skel, r.pose)
    base = prob.pivots(prob.state(r.pose))[0]
    a = fk.ends[skel.index("lhand")] - base
    b = prob.targets[0] - base
    cos = a @ b / np.linalg.norm(a) / np.linalg.norm(b)
    # the truncated pseudoinverse drops the near-singular directions, so it stops a little
    # short of fully stretched; DLS and CCD straighten the chain
    # (FABRIK turns each joint toward its forward-pass point within its limits; with the spine's
    # tight ranges it points within 8 degrees)
    assert cos > {"jacobian": 0.97, "fabrik": 0.98}.get(method, 0.99), cos
    if method == "dls":
        h = np.array(r.history)
        assert np.all(np.diff(h) <= 1e-12 * h[:-1]), "DLS error grew"


@pytest.mark.parametrize("method", GENERAL)
def test_target_at_the_joint_itself(method):
    skel = _skel(BUNDLED)
    pose = skel.rest_pose()
    # chain lhand + lwrist: the target is the wrist joint, where the hand cannot go
    prob = IKProblem.build(skel, [Goal("lhand", (0, 0, 0))], IKSettings(chain_length=2))
    joint = prob.pivots(prob.state(pose))[0]
    prob = prob.with_targets([joint])
    r = get_solver(method).solve(prob, pose)
    assert np.all(np.isfinite(r.pose.dofs)) and not r.converged
    assert r.reason is StopReason.UNREACHABLE, r.reason
    if method == "dls":  # restarts (default 2) may jump; without them the error never grows
        h = (
            get_solver(method)
            .solve(IKProblem.build(skel, prob.goals, IKSettings(chain_length=2, restarts=0)), pose)
            .history
        )
        assert np.all(np.diff(h) <= 1e-12 * h[0])


@pytest.mark.parametrize("method", GENERAL)
def test_target_behind_a_pinned_bone(method):
    skel = _skel(BUNDLED)
    pose = skel.rest_pose()
    fk = forward_kinematics(skel, pose)
    elbow = fk.ends[skel.index("lhumerus")]
    shoulder = fk.starts[skel.index("lhumerus")]
    # target beyond the pinned elbow, farther from it than forearm + hand can reach, behind it
    target = elbow + 3.0 * (shoulder - elbow) + np.array([0.0, 0.0, -5.0])
    goals = [Goal("lhand", tuple(target)), pin(skel, pose, "lhumerus", weight=100.0)]
    prob = IKProblem.build(skel, goals, IKSettings(restarts=0))
    r = get_solver(method).solve(prob, pose)
    assert np.all(np.isfinite(r.pose.dofs)) and not r.converged
    assert r.reason is StopReason.UNREACHABLE, r.reason
    # the weighted squared error (what the methods minimise; the history holds the max
    # distance, which may trade the pin against the hand) ends below where it started
    def wsse(p):
        e = forward_kinematics(skel, p).ends[prob.bones]
        return float(prob.weights @ np.sum((prob.targets - e) ** 2, axis=-1))
    assert wsse(r.pose) < wsse(pose)


# -- limits and determinism ----------------------------------------------------------------------
@pytest.mark.parametrize(
    "method,jac", [("dls", "analytic"), ("jacobian", "analytic"), ("jacobian", "numeric"), ("ccd", "analytic")]
)
def test_joint_limits_never_violated(method, jac):
    """Every dof a solve moves stays in its ASF range: random in-limit starts, targets near
    and beyond reach, with pins and with the root free, on two skeletons."""
    for path in ([CMU16] if CMU16.exists() else []) + [BUNDLED]:
        skel = load_skeleton(path)
        rng = np.random.default_rng(5)
        n = 40
        targets = reachable_targets(skel, "rhand", n, seed=9) * rng.uniform(0.5, 2.0, (n, 1))
        rest = skel.rest_pose()
        cases = [
            (IKProblem.build(skel, [Goal("rhand", (0, 0, 0))], IKSettings(max_iterations=40, jacobian=jac)), False),
            (
                IKProblem.build(
                    skel,
                    [Goal("rhand", (0, 0, 0)), pin(skel, rest, "lfoot"), pin(skel, rest, "head")],
                    IKSettings(max_iterations=40, jacobian=jac, root_rotation=True, root_translation=True),
                ),
                True,
            ),
        ]
        starts = random_dofs(skel, n, rng)
        solver = get_solver(method)
        for prob, pins in cases:
            for t, d in zip(targets, starts, strict=False):
                goal_t = [t] + ([g.target for g in prob.goals[1:]] if pins else [])
                r = solver.solve(prob.with_targets(goal_t), Pose(np.zeros(3), d))
                moved = prob.active
                assert np.all(r.pose.dofs[moved] >= skel.limits[moved, 0]), (path.name, method)
                assert np.all(r.pose.dofs[moved] <= skel.limits[moved, 1]), (path.name, method)
                assert np.all(np.isfinite(r.pose.dofs)) and np.all(np.isfinite(r.pose.root_translation))


@pytest.mark.parametrize(
    "method,jac", [("dls", "analytic"), ("jacobian", "analytic"), ("jacobian", "numeric"), ("ccd", "analytic")]
)
def test_deterministic(method, jac):
    skel = _skel(BUNDLED)
    for t in reachable_targets(skel, "rhand", 3, seed=3):
        settings = IKSettings(jacobian=jac)
        prob = IKProblem.build(skel, [Goal("rhand", tuple(t)), pin(skel, skel.rest_pose(), "lfoot")], settings)
        a = get_solver(method).solve(prob, skel.rest_pose())
        b = get_solver(method).solve(IKProblem.build(skel, prob.goals, settings), skel.rest_pose())
        assert np.array_equal(a.pose.dofs, b.pose.dofs) and a.history == b.history and a.reason == b.reason


# -- several goals ---------------------------------------------------------------------------------
@pytest.mark.parametrize("method", GENERAL)
def test_hand_goal_with_feet_and_head_pinned(method):
    skel = _skel(BUNDLED)
    pose = skel.rest_pose()
    fk = forward_kinematics(skel, pose)
    hand_pos = fk.ends[skel.index("lhand")]
    goals = [Goal("lhand", tuple(hand_pos + np.array([-8.0, -10.0, 6.0])))] + [
        pin(skel, pose, b) for b in ("lfoot", "rfoot", "head")
    ]
    prob = IKProblem.build(skel, goals, IKSettings(max_iterations=300 if method == "ccd" else 100))
    r = get_solver(method).solve(prob, pose)
    if method == "ccd":
        # CCD trades the pins against the hand one hinge at a time: it gets close, slowly
        assert np.all(r.errors <= 5e-3 * prob.height), (r.reason, r.errors)
    else:
        assert r.converged, (method, r.reason, r.errors)
        assert np.all(r.errors[1:] <= prob.tolerance)
    moved = forward_kinematics(skel, r.pose).ends[skel.index("lhand")]
    assert np.linalg.norm(moved - hand_pos) > 5.0


# -- incremental mode -------------------------------------------------------------------------------
@pytest.mark.parametrize("method", GENERAL)
def test_repeated_step_equals_solve(method):
    skel = _skel(BUNDLED)
    t = reachable_targets(skel, "lhand", 1, seed=8)[0]
    prob = IKProblem.build(skel, [Goal("lhand", tuple(t))])
    solver = get_solver(method)
    full = solver.solve(prob, skel.zero_pose())
    r = solver.step(prob, skel.zero_pose())
    n = r.iterations
    while not r.done:
        assert r.reason is StopReason.RUNNING
        r = solver.step(prob, r.pose, state=r.state)
        n += r.iterations
    assert np.array_equal(r.pose.dofs, full.pose.dofs)
    assert r.reason == full.reason and n == full.iterations and r.history == full.history
    # without the state each call starts afresh, but it still gets there
    p = skel.zero_pose()
    for _ in range(200):
        r = solver.step(prob, p, iterations=3)
        p = r.pose
        if r.converged:
            break
    assert r.converged == full.converged


# -- bad input ----------------------------------------------------------------------------------------
def test_typed_errors():
    skel = _skel(BUNDLED)
    with pytest.raises(IKInputError, match="lhandd"):
        IKProblem.build(skel, [Goal("lhandd", (0, 0, 0))])
    with pytest.raises(IKInputError, match="not finite"):
        IKProblem.build(skel, [Goal("lhand", (0, float("nan"), 0))])
    with pytest.raises(IKInputError, match="not finite"):
        IKProblem.build(skel, [Goal("lhand", (0, float("inf"), 0))])
    with pytest.raises(IKInputError, match="weight"):
        IKProblem.build(skel, [Goal("lhand", (0, 0, 0), weight=float("nan"))])
    with pytest.raises(IKInputError, match="no unlocked dofs|empty chain"):
        IKProblem.build(skel, [Goal("lhand", (0, 0, 0))], IKSettings(chain_length=1, locked=("lhand",)))
    with pytest.raises(IKInputError, match="max_iterations"):
        IKProblem.build(skel, [Goal("lhand", (0, 0, 0))], IKSettings(max_iterations=0))
    with pytest.raises(IKInputError, match="jacobian"):
        IKProblem.build(skel, [Goal("lhand", (0, 0, 0))], IKSettings(jacobian="symbolic"))
    with pytest.raises(IKInputError, match="tolerance"):
        IKProblem.build(skel, [Goal("lhand", (0, 0, 0))], IKSettings(tolerance=-1.0))
    with pytest.raises(IKInputError, match="locked"):
        IKProblem.build(skel, [Goal("lhand", (0, 0, 0))], IKSettings(locked=("nosuchbone",)))
    with pytest.raises(IKInputError, match="solver"):
        get_solver("newton")
    prob = IKProblem.build(skel, [Goal("lhand", (0, 0, 0))])
    with pytest.raises(IKInputError, match="not finite"):
        prob.with_targets([[np.nan, 0, 0]])
    assert set(solver_names()) >= {"ccd", "jacobian", "dls"}


def test_locked_dofs_and_chain_length_do_not_move():
    skel = _skel(BUNDLED)
    t = reachable_targets(skel, "lhand", 1, seed=2)[0]
    prob = IKProblem.build(skel, [Goal("lhand", tuple(t))], IKSettings(chain_length=4, locked=("lhumerus.rx",)))
    r = get_solver("dls").solve(prob, skel.rest_pose())
    moved = np.flatnonzero(r.pose.dofs != skel.rest_pose().dofs)
    assert set(moved) <= set(prob.active.tolist())
    assert skel.dof_names().index("lhumerus.rx") not in prob.active


def test_root_translation_reaches_anything():
    skel = _skel(BUNDLED)
    prob = IKProblem.build(skel, [Goal("root", (10.0, -3.0, 4.0))], IKSettings(root_translation=True))
    for m in ("dls", "jacobian", "ccd"):
        r = get_solver(m).solve(prob, skel.rest_pose())
        assert r.converged and np.allclose(r.pose.root_translation, (10, -3, 4), atol=prob.tolerance)


# -- batched ----------------------------------------------------------------------------------------
@pytest.mark.parametrize("method", ["dls", "jacobian"])
def test_batched_solve(method):
    skel = _skel(BUNDLED)
    targets = reachable_targets(skel, "lhand", 100, seed=4)
    prob = IKProblem.build(skel, [Goal("lhand", tuple(targets[0]))])
    br = solve_batch(prob, targets, skel.zero_pose(), method=method)
    # no restarts in the batched solver: a few targets end in limit-induced local minima
    print(f"\nbatched {method}: {br.converged.mean():.0%} of 100 converged")
    assert br.poses.dofs.shape == (100, skel.n_dofs) and br.converged.mean() >= 0.9
    ends = forward_kinematics(skel, br.poses).ends[:, skel.index("lhand")]
    err = np.linalg.norm(ends - targets, axis=-1)
    assert np.all(err[br.converged] <= prob.tolerance * (1 + 1e-9))
    np.testing.assert_allclose(err, br.error, atol=1e-9)
    assert np.all(skel.clamp(br.poses.dofs) == br.poses.dofs)


@pytest.mark.parametrize("method", GENERAL)
def test_root_translation_carries_the_body_to_a_far_hand_target(method):
    """With root translation on, a hand target 50 units away is reached quickly: the root
    translation is scaled like the joints' lever arms, so the least-norm step moves the
    body instead of twisting joints against their limits."""
    skel = _skel(BUNDLED)
    for rr in (False, True):
        prob = IKProblem.build(skel, [Goal("lhand", (60.0, 10.0, 40.0))],
                               IKSettings(root_translation=True, root_rotation=rr))
        r = get_solver(method).solve(prob, skel.rest_pose())
        assert r.converged and r.iterations <= 20, (method, rr, r.reason, r.iterations, r.error)
        if not rr:
            assert np.all(r.pose.dofs[skel.dof_slice(0)] == 0)  # root rotation stays locked


@pytest.mark.parametrize("method", GENERAL)
@pytest.mark.parametrize("effector,top", [("ltibia", "lfemur"), ("lradius", "lhumerus")])
def test_straight_limb_with_target_on_its_line_escapes_the_singularity(method, effector, top):
    """Rest pose: the leg / arm is straight and the target lies on its line (it must fold).
    Every joint axis is perpendicular to the error, so each method's step is exactly zero;
    the shared loop nudges the pose at once (toward the middle of each joint's range: the
    knee and the elbow bend the way they can) instead of sitting still until a restart."""
    skel = _skel(BUNDLED)
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    s, e = fk.starts[skel.index(top)], fk.ends[skel.index(effector)]
    prob = IKProblem.build(skel, [Goal(effector, tuple(s + 0.6 * (e - s)))], IKSettings(chain_length=2))
    r = get_solver(method).solve(prob, rest)
    assert len(r.history) == r.iterations + 1
    if method in ("sdls", "ccd", "fabrik"):
        # SDLS damps each singular direction by how little the effector moves for it, so the
        # fold starts slowly; CCD's elbow sees no gain when the target lies on the forearm's
        # line (a true fixed point of the sweep: the shoulder must turn away first), so it
        # gets there after its nudges and a restart; FABRIK's points all lie on one line, which
        # its passes keep, until a nudge moves the elbow off it. All still fold the limb the right way
        assert r.converged and r.iterations <= 30, (r.reason, r.iterations, r.history)
    else:
        assert r.converged and r.iterations <= 15, (r.reason, r.iterations, r.history)
        assert r.history[min(4, r.iterations)] < 0.8 * r.history[0]  # moving within the first few iterations
    bend = r.pose.dofs[skel.dof_slice(effector)][0]
    assert bend > 0  # the knee / elbow flexes forward (its limits allow almost no hyperextension)


def test_history_has_one_entry_per_iteration_even_with_restarts():
    skel = _skel(BUNDLED)
    targets = reachable_targets(skel, "lhand", 40, seed=11)
    prob = IKProblem.build(skel, [Goal("lhand", tuple(targets[0]))], IKSettings(max_iterations=60))
    for t in targets:
        for m in ("dls", "jacobian", "ccd"):
            r = get_solver(m).solve(prob.with_targets([t]), skel.zero_pose())
            assert len(r.history) == r.iterations + 1 <= 61
            assert r.history[-1] == pytest.approx(r.error)


def test_pseudoinverse_with_limits_moves_from_the_t_pose():
    """The T-pose hand toward a low target: the first step pushes spine dofs past their
    limits; solved again without them, the reduced system keeps the full Jacobian's SVD
    cutoff, so it does not spend the step on the wrist twist (whose column is almost zero
    with the hand straight) and the analytic and numeric Jacobians make the same progress."""
    skel = _skel(BUNDLED)
    rest = skel.rest_pose()
    t = np.array([-2.937, -1.079, -1.095])  # low, in front of the right hip: the left arm crosses the body
    hist = {}
    for jac in ("analytic", "numeric"):
        r = get_solver("jacobian").solve(
            IKProblem.build(skel, [Goal("lhand", tuple(t))], IKSettings(jacobian=jac)), rest
        )
        assert r.converged and r.iterations <= 20, (jac, r.history)
        assert r.history[1] < 0.95 * r.history[0]  # the first iteration already helps
        hist[jac] = np.array(r.history)
        twist = abs(r.pose.dofs[skel.dof_slice("lwrist")][0])
        assert twist < 0.5, twist
    n = min(len(hist["analytic"]), len(hist["numeric"]), 5)
    np.testing.assert_allclose(hist["analytic"][:n], hist["numeric"][:n], rtol=1e-3)


def test_conflicting_and_absurd_goals_are_typed_errors():
    skel = _skel(BUNDLED)
    rest = skel.rest_pose()
    with pytest.raises(IKInputError, match="already has goal 0"):
        IKProblem.build(skel, [Goal("lhand", (1.0, 2.0, 3.0)), pin(skel, rest, "lhand")])
    with pytest.raises(IKInputError, match="absurdly far"):
        IKProblem.build(skel, [Goal("lhand", (1e300, 0.0, 0.0))])
    prob = IKProblem.build(skel, [Goal("lhand", (1.0, 2.0, 3.0))])
    with pytest.raises(IKInputError, match="not finite"):
        prob.with_targets([[np.nan, 0, 0]])


def test_target_beyond_a_pin_on_another_branch_is_unreachable_even_with_root_translation():
    """Foot pinned, hand target farther from the foot than the bones between them reach:
    moving the root cannot help, so the result says unreachable."""
    skel = _skel(BUNDLED)
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    foot = fk.ends[skel.index("lfoot")]
    for method in ("dls", "jacobian", "ccd"):
        prob = IKProblem.build(
            skel,
            [Goal("lhand", tuple(foot + np.array([0.0, 80.0, 0.0]))), pin(skel, rest, "lfoot")],
            IKSettings(root_translation=True, root_rotation=True, max_iterations=60),
        )
        r = get_solver(method).solve(prob, rest)
        assert r.reason is StopReason.UNREACHABLE, (method, r.reason)


def test_singular_escape_with_unlimited_dofs_warns_nothing():
    import warnings

    skel = _skel(BUNDLED)
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    s, e = fk.starts[skel.index("lhumerus")], fk.ends[skel.index("lradius")]
    prob = IKProblem.build(skel, [Goal("lradius", tuple(s + 0.6 * (e - s)))], IKSettings(chain_length=2, limits=False))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for m in ("dls", "jacobian", "ccd"):
            r = get_solver(m).solve(prob, rest)
            assert np.all(np.isfinite(r.pose.dofs))


@pytest.mark.parametrize("method", GENERAL)
def test_reported_error_is_the_true_fk_error_with_translation_and_stretch_dofs(method):
    """A skeleton with tx and l dofs: after any number of iterations the result's errors
    are the distances FK gives for the returned pose (CCD tracks its effectors itself)."""
    from ikpose.formats.asf import parse_asf
    from ikpose.formats.asf_skeleton import compile_skeleton
    from test_jacobian import TRANS_ASF

    skel = compile_skeleton(parse_asf(TRANS_ASF))
    rng = np.random.default_rng(5)
    for _ in range(40):
        t = rng.normal(size=3) * 3
        for iters in (1, 2, 5):
            prob = IKProblem.build(skel, [Goal("c", tuple(t))], IKSettings(max_iterations=iters))
            r = get_solver(method).solve(prob, skel.rest_pose())
            e = forward_kinematics(skel, r.pose).ends[skel.index("c")]
            assert r.error == pytest.approx(np.linalg.norm(e - t), abs=1e-9)
            assert np.all(skel.clamp(r.pose.dofs) == r.pose.dofs)


@pytest.mark.parametrize("method", GENERAL)
def test_pins_hold_while_the_dragged_target_is_out_of_reach(method):
    """Pins weigh PIN_WEIGHT times an ordinary goal: when the effector's target cannot be
    reached, the pinned thumb and foot stay put and the hand gives way."""
    from ikpose.solvers import PIN_WEIGHT

    skel = _skel(BUNDLED)
    rest = skel.rest_pose()
    fk = forward_kinematics(skel, rest)
    far = fk.ends[skel.index("rhand")] + np.array([-20.0, -30.0, 10.0])
    pins = [pin(skel, rest, "lthumb"), pin(skel, rest, "lfoot")]
    assert all(p.weight == PIN_WEIGHT for p in pins)
    prob = IKProblem.build(skel, [Goal("rhand", tuple(far))] + pins, IKSettings(max_iterations=200, restarts=0))
    r = get_solver(method).solve(prob, rest)
    h = prob.height
    assert r.errors[0] > 0.1 * h  # the hand cannot get there
    # DLS minimises the weighted error right to the end: the pins hold within 0.5% of the
    # height. The pseudoinverse and CCD stop when the hand can get no closer, with the pins
    # within 2% (measured 1.3% and 0.8%): use DLS when pins matter
    slack = 0.005 if method == "dls" else 0.02
    assert r.errors[1] < slack * h and r.errors[2] < slack * h, (method, r.errors / h)

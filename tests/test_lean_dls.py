"""The lean DLS path (solvers/kernels/lean_dls.py): which problems take it, and that its poses
are the general step's."""

from __future__ import annotations

import numpy as np
import pytest

from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose
from ikpose.formats.loading import load_skeleton
from ikpose.solvers import Goal, IKProblem, IKSettings, Posture, hold_orientation, pin
from ikpose.solvers.kernels import layout as L
from ikpose.solvers.kernels.lean_dls import lean
from ikpose.solvers.kernels.run import run
from ikpose.solvers.methods import method_solver


def _targets(skel, bone: str, n: int, seed: int) -> np.ndarray:
    lim = np.where(np.isfinite(skel.limits), skel.limits, np.array([-np.pi, np.pi]))
    D = np.random.default_rng(seed).uniform(lim[:, 0], lim[:, 1], size=(n, skel.n_dofs))
    D[:, skel.dof_slice(0)] = 0.0
    return forward_kinematics(skel, Pose(np.zeros((n, 3)), D)).ends[:, skel.index(bone)]


def test_only_hard_position_goals_by_dls_take_the_lean_path(default_asf):
    skel = load_skeleton(default_asf)
    rest = skel.rest_pose()
    goal = Goal("rhand", (10.0, 20.0, 5.0))
    plain = IKProblem.build(skel, [goal, pin(skel, rest, "lfoot")], IKSettings())
    assert plain.cfg[L.C_LEAN] == 1.0
    assert lean(method_solver("dls").config(plain))
    assert lean(method_solver("dls").config(plain.with_targets([(0.0, 25.0, 5.0), plain.targets[1]])))
    for key in ("sdls", "jacobian-analytic", "jacobian-numeric", "ccd", "fabrik"):  # the general step
        assert not lean(method_solver(key).config(plain)), key
    numeric = method_solver("dls").config(plain)
    numeric[L.C_NUMERIC] = 1.0  # DLS with the finite-difference Jacobian
    assert not lean(numeric)
    others = [
        IKProblem.build(skel, [goal, Posture(reference=rest, stiffness=0.01)], IKSettings()),
        IKProblem.build(skel, [goal, hold_orientation(skel, rest, "lfoot")], IKSettings()),
        IKProblem.build(skel, [goal, pin(skel, rest, "lfoot")], IKSettings(priority=True)),
    ]
    for p in others:
        assert p.cfg[L.C_LEAN] == 0.0
        assert not lean(method_solver("dls").config(p))


def _kernel_solve(prob, cfg, start):
    model = prob.model
    q = prob.state(start)
    st = np.zeros(L.N_ST)
    budget = int(prob.settings.max_iterations)
    hist = np.empty(budget + 1)
    errs = np.empty(model.n_terms)
    done = run(model.ib, model.fb, model.t_f, model.p_ref, cfg, st, q, q.copy(), budget, hist, errs)
    return q, done, int(st[L.S_REASON]), hist[done]


@pytest.mark.parametrize("limits", [True, False])
def test_the_lean_path_gives_the_general_steps_poses(default_asf, limits):
    skel = load_skeleton(default_asf)
    rest = skel.rest_pose()
    targets = _targets(skel, "rhand", 30, 11)
    far = np.array([[500.0, 0.0, 0.0]])  # out of reach: both paths keep the best pose seen
    base = IKProblem.build(skel, [Goal("rhand", tuple(targets[0])), pin(skel, rest, "lfoot")],
                           IKSettings(limits=limits, max_iterations=60))
    solver = method_solver("dls")
    met = 0
    for t in np.concatenate([targets, far]):
        prob = base.with_targets([t, base.targets[1]])
        cfg = solver.config(prob)
        general = cfg.copy()
        general[L.C_LEAN] = 0.0
        q1, n1, r1, e1 = _kernel_solve(prob, cfg, rest)
        q0, n0, r0, e0 = _kernel_solve(prob, general, rest)
        assert np.allclose(q1, q0, rtol=0, atol=1e-9) and (n1, r1) == (n0, r0)
        assert e1 <= prob.model.error(prob.state(rest), prob.tolerance) + 1e-12  # never worse than the start
        if limits:
            assert np.all(q1[prob.unknowns] >= prob.lower - 1e-12) and np.all(q1[prob.unknowns] <= prob.upper + 1e-12)
        met += r1 == L.R_CONVERGED
    assert met >= 0.99 * len(targets)

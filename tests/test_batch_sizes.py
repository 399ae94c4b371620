"""Every batch size gives the serial solver's results: the small batches that run item by
item through the serial entry point (``batch.ITEMWISE``) and the larger ones on ``run_many``'s
threads, from one start pose and from a batch of them."""

from __future__ import annotations

import numpy as np
import pytest

from ikpose.core.fk import forward_kinematics
from ikpose.core.skeleton import Pose
from ikpose.formats.loading import load_skeleton
from ikpose.formats.resources import default_skeleton_path
from ikpose.solvers import Goal, IKProblem, IKSettings, pin, solve_batch
from ikpose.solvers.batch import ITEMWISE
from ikpose.solvers.methods import method_solver


@pytest.mark.parametrize("key", ["dls", "sdls", "jacobian-analytic", "ccd", "fabrik"])
@pytest.mark.parametrize("size", [1, ITEMWISE, ITEMWISE + 1, 19])
def test_batch_of_any_size_is_the_serial_solve(key, size):
    skel = load_skeleton(default_skeleton_path())
    rng = np.random.default_rng(size)
    D = skel.clamp(rng.normal(scale=0.6, size=(size, skel.n_dofs)))
    targets = forward_kinematics(skel, Pose(np.zeros((size, 3)), D)).ends[:, skel.index("rhand")]
    prob = IKProblem.build(skel, [Goal("rhand", tuple(targets[0])), pin(skel, skel.rest_pose(), "lfoot")],
                           IKSettings(max_iterations=40))
    T = np.concatenate([targets[:, None], np.repeat(prob.targets[1:][None], size, axis=0)], axis=1)
    starts = Pose(np.zeros((size, 3)), 0.1 * rng.normal(size=(size, skel.n_dofs)))
    solver = method_solver(key)
    for start in (skel.rest_pose(), starts):
        batch = solve_batch(prob, T, start, method=key)
        for k in range(size):
            one = start if start.dofs.ndim == 1 else start[k]
            r = solver.solve(prob.with_targets(T[k]), one)
            assert np.array_equal(batch.poses.dofs[k], r.pose.dofs), (key, size, k)
            assert np.array_equal(batch.poses.root_translation[k], r.pose.root_translation)
            assert batch.iterations[k] == r.iterations and batch.reasons[k] == r.reason
            assert batch.converged[k] == r.converged
            assert np.array_equal(batch.errors[k], r.errors[prob.position_terms])

"""Kernels compiled from scratch (an empty numba cache) and loaded from a warm cache give the
same poses, bit for bit, serial and batched, for every method."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from conftest import SRC

CODE = """
import json
import numpy as np
import ikpose
from ikpose.core.fk import forward_kinematics
from ikpose.formats.resources import default_skeleton_path
skel = ikpose.load_skeleton(default_skeleton_path())
rest = skel.rest_pose()
hand = forward_kinematics(skel, rest).ends[skel.index("lhand")]
targets = hand + np.array([[2.0, -3.0, 1.5], [-4.0, 1.0, 3.0], [1.0, 5.0, -2.0]])
goals = [ikpose.Goal("lhand", tuple(targets[0])), ikpose.pin(skel, rest, "lfoot"),
         ikpose.Posture(stiffness=0.05)]
out = {}
for m in ikpose.methods():
    if m.limbs_only:
        continue
    settings = m.settings(ikpose.IKSettings(root_rotation=True))
    solver = ikpose.get_solver(m.solver)
    gs = goals if all(isinstance(g, solver.supports) for g in goals) else goals[:1]
    prob = ikpose.IKProblem.build(skel, gs, settings)
    serial = [solver.solve(prob.with_targets(np.vstack([t] + ([prob.targets[1]] if len(gs) > 1 else []))), rest)
              for t in targets]
    batch = ikpose.solve_batch(prob, np.stack([np.vstack([t] + ([prob.targets[1]] if len(gs) > 1 else []))
                                               for t in targets]), rest, method=m.key)
    out[m.key] = {"serial": [[float(x).hex() for x in r.pose.dofs] for r in serial],
                  "batch": [[float(x).hex() for x in d] for d in batch.poses.dofs]}
print(json.dumps(out))
"""


def _poses(env: dict) -> dict:
    proc = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=1500, env=env)
    assert proc.returncode == 0, proc.stderr[-3000:]
    return json.loads(proc.stdout.strip().splitlines()[-1])


@pytest.mark.slow
def test_cold_and_warm_caches_give_identical_poses(tmp_path):
    env = dict(os.environ, PYTHONPATH=str(SRC))
    env.pop("NUMBA_CACHE_DIR", None)
    warm = _poses(env)
    cold = _poses(dict(env, NUMBA_CACHE_DIR=str(tmp_path / "numba-cache")))
    assert set(cold) == set(warm)
    for key in warm:
        assert cold[key] == warm[key], key
        assert warm[key]["serial"] == warm[key]["batch"], key

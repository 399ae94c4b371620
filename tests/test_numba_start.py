"""A new process solving its first problem does not pay for numba's scipy BLAS probe
(ikpose.core.numba_start), and scipy stays importable afterwards."""

from __future__ import annotations

import importlib.util
import json
import os
import subprocess
import sys

import pytest

from conftest import SRC

CODE = """
import json, sys
import ikpose
from ikpose.formats.resources import default_skeleton_path
skel = ikpose.load_skeleton(default_skeleton_path())
prob = ikpose.IKProblem.build(skel, [ikpose.Goal("lhand", (10.0, 20.0, 5.0))], ikpose.IKSettings())
r = ikpose.get_solver("dls").solve(prob, skel.rest_pose())
probed = "scipy.linalg" in sys.modules
import scipy.linalg
solved = r.iterations > 0 and r.error == r.error
print(json.dumps({"probed": probed, "solved": solved, "scipy": callable(scipy.linalg.solve)}))
"""


NO_SCIPY = importlib.util.find_spec("scipy") is None


@pytest.mark.skipif(NO_SCIPY, reason="no scipy: numba has nothing to probe")
@pytest.mark.parametrize("keep", [False, True])
def test_the_first_solve_skips_numbas_blas_probe(keep):
    # the JIT's start (the ahead-of-time kernels load none of numba's array maths)
    env = dict(os.environ, PYTHONPATH=str(SRC), IKPOSE_AOT="0")
    env.pop("IKPOSE_NUMBA_BLAS", None)
    if keep:
        env["IKPOSE_NUMBA_BLAS"] = "1"
    proc = subprocess.run([sys.executable, "-c", CODE], capture_output=True, text=True, timeout=600, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["solved"] and out["scipy"]
    assert out["probed"] is keep  # skipped by default; IKPOSE_NUMBA_BLAS=1 keeps numba's probe

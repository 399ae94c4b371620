"""A new process on the ahead-of-time kernels solves without importing numba; without them
(``IKPOSE_AOT=0``) the same solve runs on the JIT kernels and gives the same pose."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

from ikpose.core import aot_loader
from ikpose.formats.resources import default_skeleton_path

SRC = Path(__file__).resolve().parents[1] / "src"

_CODE = """
import json, sys
import ikpose
from ikpose.cli.main import main
skel = ikpose.load_skeleton(sys.argv[1])
problem = ikpose.IKProblem.build(skel, [ikpose.Goal(skel.names[-1], (0.5, 1.0, 0.5))], ikpose.IKSettings())
r = ikpose.get_solver("dls").solve(problem, skel.rest_pose())
fk = ikpose.forward_kinematics(skel, r.pose)
rc = main(["solve", sys.argv[1], "--goal", skel.names[-1], "0.5", "1.0", "0.5", "--json"])
print(json.dumps({"numba": "numba" in sys.modules, "dofs": r.pose.dofs.tolist(), "ends": fk.ends.tolist(),
                  "rc": rc}))
"""


def _first_solve(aot: bool) -> dict:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(SRC), os.environ.get("PYTHONPATH", "")])}
    env["IKPOSE_AOT"] = "1" if aot else "0"
    proc = subprocess.run([sys.executable, "-c", _CODE, str(default_skeleton_path())], capture_output=True,
                          text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


def test_first_solve_on_the_aot_kernels_imports_no_numba():
    if aot_loader.module() is None:
        pytest.skip("the ahead-of-time kernels are not built (python -m ikpose.solvers.aot), are stale, "
                    "or are off (IKPOSE_AOT=0): a process then needs numba's JIT")
    aot, jit = _first_solve(True), _first_solve(False)
    assert aot["numba"] is False
    assert jit["numba"] is True  # the JIT path still works when the extension is off
    assert aot["rc"] == jit["rc"] == 0
    assert aot["dofs"] == jit["dofs"] and aot["ends"] == jit["ends"]


def test_the_jit_path_still_solves_without_the_extension():
    out = _first_solve(False)
    assert out["numba"] is True and out["rc"] == 0

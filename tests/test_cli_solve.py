"""``ikpose solve`` end to end, as a subprocess."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]
BUNDLED = ROOT / "assets" / "asf" / "ikpose_humanoid.asf"
from conftest import MOCAP  # noqa: E402  (honours IKPOSE_MOCAP)

KEYS = {"solver", "converged", "reason", "iterations", "error", "effector", "history", "time_ms", "pose"}


def run(*args):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    return subprocess.run([sys.executable, "-m", "ikpose", "solve", *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=120)


@pytest.fixture(scope="module")
def skel_path():
    if not BUNDLED.exists():
        pytest.skip("bundled skeleton missing")
    return BUNDLED


@pytest.mark.parametrize("solver,jac", [("dls", "analytic"), ("jacobian", "numeric"), ("ccd", "analytic")])
def test_json_contract(skel_path, solver, jac, tmp_path):
    from ikpose.core.fk import forward_kinematics
    from ikpose.formats.amc import load_amc
    from ikpose.formats.loading import load_skeleton

    skel = load_skeleton(skel_path)
    rest = forward_kinematics(skel, skel.rest_pose()).ends[skel.index("lhand")]
    target = rest + np.array([-5.0, -8.0, 4.0])
    out = tmp_path / "pose.amc"
    p = run(skel_path, "--effector", "lhand", "--target", *target, "--solver", solver, "--jacobian", jac,
            "--pin", "lfoot", "rfoot", "--max-iterations", 300, "--json", "--out", out)
    assert p.returncode == 0, p.stderr
    obj = json.loads(p.stdout)
    assert KEYS <= set(obj)
    from ikpose.solvers.methods import get_method

    key = get_method(solver, jacobian=jac).key  # "solver" is the method key: jacobian + numeric = jacobian-numeric
    assert obj["solver"] == key and obj["registry"] == solver and isinstance(obj["converged"], bool)
    assert isinstance(obj["iterations"], int) and obj["jacobian"] == jac
    assert obj["reason"] in {"converged", "max_iterations", "stalled", "unreachable"}
    assert len(obj["effector"]) == 3 and len(obj["history"]) >= 1 and obj["time_ms"] >= 0
    assert set(obj["pose"]) == {"root", "bones"} and len(obj["pose"]["root"]) == 6
    assert obj["errors"][0] == pytest.approx(np.linalg.norm(np.array(obj["effector"]) - target), abs=1e-9)
    # the error is the largest position goal's distance (pins of feet also hold them flat, and
    # each leg and arm gets a pole: those errors are angles, and poles are soft)
    kinds = [g["kind"] for g in obj["goals"]]
    assert len(kinds) == len(obj["errors"]) and kinds.count("orientation") == 2
    assert kinds.count("pole") == (0 if solver == "ccd" else 3)  # CCD cannot use poles (and says so)
    assert bool(obj["notes"]) == (solver == "ccd")
    assert obj["error"] == pytest.approx(max(e for e, k in zip(obj["errors"], kinds, strict=False) if k == "position"))
    if solver != "ccd":
        assert obj["converged"] and obj["error"] <= obj["tolerance"]
    motion = load_amc(out, skel)
    assert len(motion) == 1
    end = forward_kinematics(skel, motion.poses[0]).ends[skel.index("lhand")]
    np.testing.assert_allclose(end, obj["effector"], atol=1e-6)
    # pose.bones: degrees in ASF dof order, the same numbers the AMC holds
    written = motion.poses[0]
    for name, vals in obj["pose"]["bones"].items():
        np.testing.assert_allclose(np.radians(vals), written.dofs[skel.dof_slice(name)], atol=1e-9)
        assert len(vals) == len(skel.source.bone(name).dofs)
    assert set(obj["pose"]["bones"]) == {b.name for b in skel.source.bones if b.dofs}
    np.testing.assert_allclose(obj["pose"]["root"][:3], written.root_translation, atol=1e-9)


def test_method_keys_say_what_they_are(skel_path, capsys):
    """``--solver jacobian-numeric`` is the same solve as ``--solver jacobian --jacobian numeric``."""
    from ikpose.solvers.methods import method_keys

    args = ["--effector", "lhand", "--target", 10, 15, 5, "--json"]
    old = json.loads(run(skel_path, *args, "--solver", "jacobian", "--jacobian", "numeric").stdout)
    new = json.loads(run(skel_path, *args, "--solver", "jacobian-numeric").stdout)
    assert old["solver"] == new["solver"] == "jacobian-numeric" and new["jacobian"] == "numeric"
    assert old["history"] == new["history"] and old["pose"] == new["pose"]
    analytic = json.loads(run(skel_path, *args, "--solver", "jacobian-analytic").stdout)
    assert analytic["jacobian"] == "analytic" and analytic["solver"] == "jacobian-analytic"
    assert json.loads(run(skel_path, *args, "--solver", "jacobian").stdout)["solver"] == "jacobian-analytic"
    from ikpose.cli.main import main

    for key in method_keys():  # in-process: one subprocess per key would cost a second each
        assert main(["solve", str(skel_path), "--effector", "lhand", "--target", "10", "15", "5", "--solver", key]) == 0
        assert f"({key})" in capsys.readouterr().out
    bad = run(skel_path, *args, "--solver", "jacobian-analytic", "--jacobian", "numeric")
    assert bad.returncode == 2 and "contradicts" in bad.stderr
    bad = run(skel_path, *args, "--solver", "newton")
    assert bad.returncode == 2 and "jacobian-numeric" in bad.stderr  # the message lists the keys


def test_human_readable_and_chain(skel_path):
    p = run(skel_path, "--effector", "lhand", "--target", 100, 100, 100, "--chain", 3)
    assert p.returncode == 0, p.stderr
    assert "unreachable" in p.stdout and "error" in p.stdout


def test_amc_start_frame():
    asf, amc = MOCAP / "cmu" / "16.asf", MOCAP / "cmu" / "16_15.amc"
    if not amc.exists():
        pytest.skip(f"{MOCAP} is missing")
    p = run(asf, "--effector", "rfoot", "--target", 0, 5, 0, "--amc", amc, "--frame", 10, "--json", "--no-limits")
    assert p.returncode == 0, p.stderr
    assert KEYS <= set(json.loads(p.stdout))


@pytest.mark.parametrize("args,needle", [
    (["--effector", "nosuchbone", "--target", 0, 0, 0], "nosuchbone"),
    (["--effector", "lhand", "--target", "nan", 0, 0], "finite"),
    (["--effector", "lhand", "--target", 0, 0, 0, "--pin", "nosuchpin"], "nosuchpin"),
    (["--effector", "lhand", "--target", 0, 0, 0, "--max-iterations", 0], "--max-iterations must be >= 1"),
])
def test_bad_input_exit_2(skel_path, args, needle):
    p = run(skel_path, *args)
    assert p.returncode == 2 and needle in p.stderr and "Traceback" not in p.stderr


def test_bad_file_exit_2(tmp_path):
    bad = tmp_path / "bad.asf"
    bad.write_text(":bonedata\n  begin\n  nonsense\n")
    p = run(bad, "--effector", "lhand", "--target", 0, 0, 0)
    assert p.returncode == 2 and "Traceback" not in p.stderr
    p = run(tmp_path / "missing.asf", "--effector", "lhand", "--target", 0, 0, 0)
    assert p.returncode == 2 and "Traceback" not in p.stderr


def test_move_root_lets_the_character_step_to_a_far_target(skel_path):
    far = ["--effector", "lhand", "--target", 60, 10, 40, "--json"]
    fixed = json.loads(run(skel_path, *far).stdout)
    assert fixed["reason"] == "unreachable" and fixed["pose"]["root"][:3] == [0.0, 0.0, 0.0]
    assert fixed["pose"]["root"][3:] == [0.0, 0.0, 0.0]  # the root's rotation is locked by default
    moved = json.loads(run(skel_path, *far, "--move-root").stdout)
    assert moved["converged"] and moved["pose"]["root"][:3] != [0.0, 0.0, 0.0]


def test_unwritable_out_and_conflicts_exit_2(skel_path, tmp_path):
    for args, needle in [
        (["--effector", "lhand", "--target", 1, 2, 3, "--out", tmp_path / "no" / "dir" / "x.amc"], "cannot write"),
        (["--effector", "lhand", "--target", 1, 2, 3, "--out", tmp_path], "cannot write"),
        (["--effector", "lhand", "--target", 1, 2, 3, "--pin", "lhand"], "one goal per bone"),
        (["--effector", "lhand", "--target", 1e300, 0, 0], "absurdly far"),
    ]:
        p = run(skel_path, *args)
        assert p.returncode == 2 and needle in p.stderr and "Traceback" not in p.stderr, p.stderr


def test_lock_keeps_dofs_still(skel_path):
    args = ["--effector", "lhand", "--target", 10, 15, 5, "--json"]
    free = json.loads(run(skel_path, *args).stdout)
    locked = json.loads(run(skel_path, *args, "--lock", "lradius", "lhumerus.rz").stdout)
    assert any(abs(v) > 1e-6 for v in free["pose"]["bones"]["lradius"])
    assert locked["pose"]["bones"]["lradius"] == [0.0]
    assert locked["pose"]["bones"]["lhumerus"][2] == 0.0
    bad = run(skel_path, *args, "--lock", "nosuchbone")
    assert bad.returncode == 2 and "nosuchbone" in bad.stderr

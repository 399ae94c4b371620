"""``ikpose info`` and ``ikpose fk``: the JSON contract, agreement with the library, exit 2 on bad input."""

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from conftest import SRC, need_mocap
from ikpose.core.fk import forward_kinematics
from ikpose.formats.amc import load_amc
from ikpose.formats.loading import load_skeleton


def ikpose(*args, check=True):
    env = dict(os.environ, PYTHONPATH=str(SRC))
    p = subprocess.run(
        [sys.executable, "-m", "ikpose", *map(str, args)], capture_output=True, text=True, env=env, timeout=120
    )
    if check and p.returncode != 0:
        raise AssertionError(f"exit {p.returncode}: {p.stderr}")
    return p


def test_fk_json_contract_for_amc_frame():
    m = need_mocap()
    out = json.loads(ikpose("fk", m / "cmu/16.asf", "--amc", m / "cmu/16_15.amc", "--frame", 5, "--json").stdout)
    assert set(out) == {"units", "bones", "frames"} and out["units"] == "file"
    skel = load_skeleton(m / "cmu/16.asf")
    assert out["bones"][0] == "root" and out["bones"] == ["root"] + [b.name for b in skel.source.bones]
    (frame,) = out["frames"]
    assert frame["frame"] == 5 and set(frame) == {"frame", "start", "end"}
    fk = forward_kinematics(skel, load_amc(m / "cmu/16_15.amc", skel).pose_at(5))
    for i, name in enumerate(out["bones"]):
        np.testing.assert_allclose(frame["end"][i], fk.ends[skel.index(name)], atol=1e-9)
        np.testing.assert_allclose(frame["start"][i], fk.starts[skel.index(name)], atol=1e-9)


def test_fk_rest_pose_all_frames_and_metres(default_asf):
    rest = json.loads(ikpose("fk", default_asf, "--json").stdout)
    assert [f["frame"] for f in rest["frames"]] == [0]
    metres = json.loads(ikpose("fk", default_asf, "--json", "--units", "m").stdout)
    assert metres["units"] == "m"
    skel = load_skeleton(default_asf)
    np.testing.assert_allclose(
        np.array(metres["frames"][0]["end"]), np.array(rest["frames"][0]["end"]) * skel.metres_per_unit
    )
    m = need_mocap()
    allf = json.loads(ikpose("fk", m / "cmu/09.asf", "--amc", m / "cmu/09_06.amc", "--all-frames", "--json").stdout)
    assert [f["frame"] for f in allf["frames"]] == list(range(1, 142))
    text = ikpose("fk", default_asf).stdout
    assert "lhand" in text and "start" in text


def test_info_lists_tree_dofs_limits_units(default_asf):
    text = ikpose("info", default_asf).stdout
    assert "units: mass 1, length 0.45, angle deg" in text
    assert "ltibia" in text and "rx[-5..150]" in text
    info = json.loads(ikpose("info", default_asf, "--json").stdout)
    assert len(info["bones"]) == 31 and info["bones"][0]["name"] == "root"
    tib = next(b for b in info["bones"] if b["name"] == "ltibia")
    assert tib["parent"] == "lfemur" and tib["dofs"] == ["rx"] and tib["limits_deg"] == [[-5.0, 150.0]]


@pytest.mark.parametrize("args,needle", [
    (["info", "{bad}"], "bad.asf:4: unknown bone 'nobody'"),
    (["fk", "{missing}"], "cannot read file"),
    (["fk", "{good}", "--frame", "3"], "--frame needs --amc"),
    (["fk", "{good}", "--amc", "{badamc}"], "bad.amc:2: expected a frame number"),
])
def test_bad_input_exit_status_2_with_message(tmp_path, default_asf, args, needle):
    bad = tmp_path / "bad.asf"
    bad.write_text(":bonedata\n:hierarchy\n begin\n root nobody\n end\n")
    badamc = tmp_path / "bad.amc"
    badamc.write_text(":DEGREES\nroot 0 0 0 0 0 0\n")
    subst = {"{bad}": bad, "{missing}": tmp_path / "nope.asf", "{good}": default_asf, "{badamc}": badamc}
    p = ikpose(*[subst.get(a, a) for a in args], check=False)
    assert p.returncode == 2, p.stderr
    assert needle in p.stderr and "Traceback" not in p.stderr


def test_python_m_and_version():
    assert ikpose("--version").stdout.startswith("ikpose ")


def test_info_json_is_strict_json_and_devices_are_refused(default_asf):
    def no_constants(name):
        raise AssertionError(f"non-standard JSON constant {name}")

    out = ikpose("info", default_asf, "--json").stdout
    info = json.loads(out, parse_constant=no_constants)
    assert info["bones"][0]["limits_deg"] == [[None, None]] * 3  # the root is unlimited
    p = ikpose("fk", "/dev/zero", check=False)
    assert p.returncode == 2 and "not a regular file" in p.stderr

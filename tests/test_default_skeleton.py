"""Checks of the bundled default skeleton that need no ASF parser.

(Checks through ``ikpose.asf`` are to be added once that parser exists.)
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest

from ikpose.formats import resources
from ikpose.formats.resources import default_skeleton_path

ASF = Path(__file__).resolve().parents[1] / "assets" / "asf" / "ikpose_humanoid.asf"
RAW_TO_M = 0.0254 / 0.45

BONES = (
    "lhipjoint lfemur ltibia lfoot ltoes rhipjoint rfemur rtibia rfoot rtoes "
    "lowerback upperback thorax lowerneck upperneck head "
    "lclavicle lhumerus lradius lwrist lhand lfingers lthumb "
    "rclavicle rhumerus rradius rwrist rhand rfingers rthumb"
).split()

HIERARCHY = {
    "root": ["lhipjoint", "rhipjoint", "lowerback"],
    "lhipjoint": ["lfemur"], "lfemur": ["ltibia"], "ltibia": ["lfoot"], "lfoot": ["ltoes"],
    "rhipjoint": ["rfemur"], "rfemur": ["rtibia"], "rtibia": ["rfoot"], "rfoot": ["rtoes"],
    "lowerback": ["upperback"], "upperback": ["thorax"],
    "thorax": ["lowerneck", "lclavicle", "rclavicle"],
    "lowerneck": ["upperneck"], "upperneck": ["head"],
    "lclavicle": ["lhumerus"], "lhumerus": ["lradius"], "lradius": ["lwrist"],
    "lwrist": ["lhand", "lthumb"], "lhand": ["lfingers"],
    "rclavicle": ["rhumerus"], "rhumerus": ["rradius"], "rradius": ["rwrist"],
    "rwrist": ["rhand", "rthumb"], "rhand": ["rfingers"],
}

DOFS = {
    "lhipjoint": [], "rhipjoint": [],
    "lfemur": ["rx", "ry", "rz"], "ltibia": ["rx"], "lfoot": ["rx", "rz"], "ltoes": ["rx"],
    "lowerback": ["rx", "ry", "rz"], "upperback": ["rx", "ry", "rz"], "thorax": ["rx", "ry", "rz"],
    "lowerneck": ["rx", "ry", "rz"], "upperneck": ["rx", "ry", "rz"], "head": ["rx", "ry", "rz"],
    "lclavicle": ["ry", "rz"], "lhumerus": ["rx", "ry", "rz"], "lradius": ["rx"], "lwrist": ["ry"],
    "lhand": ["rx", "rz"], "lfingers": ["rx"], "lthumb": ["rx", "rz"],
}
DOFS.update(
    {"r" + k[1:]: v for k, v in list(DOFS.items()) if k.startswith("l") and k != "lowerback" and k != "lowerneck"}
)


def _text() -> str:
    return ASF.read_text(encoding="ascii")


def _bones() -> dict[str, dict]:
    """A tiny, test-only reading of the :bonedata blocks (not a general ASF parser)."""
    body = _text().split(":bonedata", 1)[1].split(":hierarchy", 1)[0]
    out = {}
    for block in re.findall(r"^\s*begin\s*$(.*?)^\s*end\s*$", body, re.M | re.S):
        b: dict = {"limits": []}
        for line in block.splitlines():
            t = line.replace("(", " ").replace(")", " ").split()
            if not t:
                continue
            if t[0] == "name":
                b["name"] = t[1]
            elif t[0] == "direction":
                b["direction"] = np.array([float(v) for v in t[1:4]])
            elif t[0] == "length":
                b["length"] = float(t[1])
            elif t[0] == "axis":
                b["axis"] = [float(v) for v in t[1:4]] + [t[4]]
            elif t[0] == "dof":
                b["dof"] = t[1:]
            elif t[0] == "limits":
                b["limits"].append((float(t[1]), float(t[2])))
            elif re.fullmatch(r"[-+0-9.]+", t[0]) and len(t) == 2 and b["limits"]:
                b["limits"].append((float(t[0]), float(t[1])))
        out[b["name"]] = b
    return out


def _hierarchy() -> dict[str, list[str]]:
    body = _text().split(":hierarchy", 1)[1]
    lines = [ln.split() for ln in body.splitlines() if ln.split()]
    assert lines[0] == ["begin"] and lines[-1] == ["end"]
    return {ln[0]: ln[1:] for ln in lines[1:-1]}


def test_file_exists_and_is_ascii():
    assert ASF.is_file()
    data = ASF.read_bytes()
    data.decode("ascii")
    assert b"\r" not in data and b"\t" not in data


def test_resources_finds_the_file():
    p = default_skeleton_path()
    assert p.is_file() and p.name == "ikpose_humanoid.asf"
    assert p.read_bytes() == ASF.read_bytes()


def test_resources_error_when_missing(monkeypatch):
    monkeypatch.setattr(resources, "DEFAULT_SKELETON_NAME", "no_such_skeleton.asf")
    with pytest.raises(FileNotFoundError, match="no_such_skeleton.asf"):
        default_skeleton_path()


def test_header_licence_units_root():
    text = _text()
    head = [ln for ln in text.splitlines() if ln.startswith("#")]
    assert any("ikpose project" in ln for ln in head)
    assert any("MIT" in ln for ln in head)
    assert re.search(r"^:documentation\s*$\n\s+\S", text, re.M)
    assert re.search(r"^:units\s*\n\s+mass 1\.0\s*\n\s+length 0\.45\s*\n\s+angle deg\s*$", text, re.M)
    root = text.split(":root", 1)[1].split(":bonedata", 1)[0].split("\n")
    root = [" ".join(ln.split()) for ln in root if ln.strip()]
    assert root == ["order TX TY TZ RX RY RZ", "axis XYZ", "position 0 0 0", "orientation 0 0 0"]


def test_bone_names_each_once():
    names = re.findall(r"^\s*name\s+(\S+)\s*$", _text().split(":bonedata", 1)[1], re.M)
    assert sorted(names) == sorted(BONES)
    assert len(names) == len(set(names)) == 30
    ids = [int(i) for i in re.findall(r"^\s*id\s+(\d+)\s*$", _text(), re.M)]
    assert ids == list(range(1, 31))


def test_hierarchy_as_cmu():
    h = _hierarchy()
    assert h == HIERARCHY


def test_directions_unit_and_lengths_positive():
    for n, b in _bones().items():
        assert abs(np.linalg.norm(b["direction"]) - 1.0) < 1e-5, n
        assert b["length"] > 0, n
        assert b["axis"][3] == "XYZ", n


def test_dofs_and_limits():
    bones = _bones()
    for n, b in bones.items():
        dof = b.get("dof", [])
        assert dof == DOFS[n], n
        assert len(b["limits"]) == len(dof), n
        for lo, hi in b["limits"]:
            assert lo < hi, n
            assert -180 <= lo and hi <= 180, n
    # hinge joints bend one way only (a few degrees of hyperextension allowed)
    for n in ("ltibia", "rtibia", "lradius", "rradius"):
        lo, hi = bones[n]["limits"][0]
        assert -10 <= lo <= 0 and hi >= 120, n
    # left/right ranges are mirror images: same for dofs whose sign is
    # mirror-invariant, swapped and negated for the others
    same = {"femur": "x", "tibia": "x", "foot": "x", "toes": "x", "humerus": "x", "radius": "x",
            "hand": "x", "fingers": "x", "thumb": "x"}
    for part in (
        "femur",
        "tibia",
        "foot",
        "toes",
        "clavicle",
        "humerus",
        "radius",
        "wrist",
        "hand",
        "fingers",
        "thumb",
    ):
        lb, rb = bones["l" + part], bones["r" + part]
        for d, (llo, lhi), (rlo, rhi) in zip(lb["dof"], lb["limits"], rb["limits"], strict=False):
            if same.get(part) == d[1]:
                assert (llo, lhi) == (rlo, rhi), (part, d)
            else:
                assert (llo, lhi) == (-rhi, -rlo), (part, d)


def test_proportions():
    """Rest-pose FK without rotations (T-pose: every bone's frame is its rest
    frame, so the bone ends are sums of direction*length)."""
    bones = _bones()
    parent = {c: p for p, cs in HIERARCHY.items() for c in cs}
    end = {"root": np.zeros(3)}
    for n in BONES:  # BONES lists parents before children
        end[n] = end[parent[n]] + bones[n]["direction"] * bones[n]["length"]
    ys = np.array([v[1] for v in end.values()])
    height_m = (ys.max() - ys.min()) * RAW_TO_M
    assert 1.65 < height_m < 1.80  # + sole thickness -> about 1.75 m
    leg = sum(bones[n]["length"] for n in ("lhipjoint", "lfemur", "ltibia"))
    assert abs(min(end["ltoes"][1], end["lfoot"][1]) + leg) < 0.15 * leg
    assert 0.40 < bones["lfemur"]["length"] * RAW_TO_M < 0.47
    # T-pose: arms straight out along +-x, at the same height; legs down; feet forward
    for s, sign in (("l", 1), ("r", -1)):
        for n in ("humerus", "radius", "wrist", "hand", "fingers"):
            np.testing.assert_allclose(bones[s + n]["direction"], [sign, 0, 0], atol=1e-9)
        assert bones[s + "femur"]["direction"][1] < -0.9
        assert bones[s + "tibia"]["direction"][1] < -0.9
        assert sign * bones[s + "femur"]["direction"][0] > 0  # slightly splayed
        assert bones[s + "foot"]["direction"][2] > 0.8 and bones[s + "toes"]["direction"][2] > 0.99
    np.testing.assert_allclose(end["lfingers"] * [-1, 1, 1], end["rfingers"], atol=1e-9)  # symmetric
    span = (end["lfingers"][0] - end["rfingers"][0]) * RAW_TO_M
    assert 1.6 < span < 1.9
    assert end["head"][1] > end["lhumerus"][1] > end["thorax"][1] - 1

"""ASF parsing: every real file loads; every malformed input gives AsfError with file and line."""

import math
import random
import time

import numpy as np
import pytest

from conftest import ASF_FILES, mocap_params, need_mocap
from ikpose.errors import AsfError
from ikpose.formats.asf import load_asf, parse_asf
from ikpose.formats.asf_skeleton import compile_skeleton
from ikpose.formats.loading import load_skeleton
from ikpose.formats.textio import MAX_FILE_BYTES

GOOD = """\
# a comment line
:version 1.10
:name tiny
:units
  mass 1.0
  length 0.45
  angle deg
:documentation
  two bones
:root
  order TX TY TZ RX RY RZ
  axis XYZ
  position 0 0 0
  orientation 0 0 0
:bonedata
  begin
    id 1
    name a
    direction 0 1 0
    length 2
    axis 0 0 0 XYZ
    dof rx ry rz
    limits (-10 10)
           (-20 20)
           (-inf inf)
  end
  begin
    id 2
    name b
    direction 1 0 0
    length 3
    axis 0 0 90 XYZ
    dof rz
    limits (0 90)
  end
:hierarchy
  begin
    root a
    a b
  end
"""


def good_lines():
    return GOOD.splitlines()


def edited(old: str, new: str) -> str:
    assert old in GOOD
    return GOOD.replace(old, new, 1)


@pytest.mark.parametrize("path", mocap_params(ASF_FILES), ids=lambda p: p and p.name)
def test_every_shared_asf_loads(path):
    asf = load_asf(path)
    skel = compile_skeleton(asf)
    assert skel.n_bones >= 2
    assert skel.names[0] == "root"
    assert np.all(skel.parents[1:] < np.arange(1, skel.n_bones))  # topological
    assert np.all(np.isfinite(skel.directions)) and np.all(skel.lengths >= 0)
    lo, hi = skel.limits.T
    assert np.all(lo <= hi)
    dir_norm = np.linalg.norm(skel.directions, axis=1)
    assert np.all((np.abs(dir_norm - 1) < 1e-9) | (dir_norm == 0))


def test_real_file_quirks():
    m = need_mocap()
    vicon = load_asf(m / "other/vicon_fullbody5_B0035.asf")
    assert vicon.root.order == ("tx", "ty", "tz", "rz", "ry", "rx")
    assert vicon.units.length == 0.1
    blade = load_asf(m / "other/blade_trial1.asf")
    assert blade.root.axis == "XYZ" and all(b.axis_order == "XYZ" for b in blade.bones)
    assert all(all(math.isinf(v) for lim in b.limits for v in lim) for b in blade.bones)
    endo = load_asf(m / "other/endorphin_character01.asf")
    assert endo.root.order == ("tx", "ty", "tz", "rx", "ry", "rz")
    assert sum(1 for b in endo.bones if not b.dofs) >= 6
    py = load_asf(m / "other/pyasfamc_test.asf")
    assert py.units.mass == 1.0 and any("kg" in w for w in py.warnings)  # non-numeric units tolerated
    assert py.documentation == "fps:30"
    assert py.parents["Head"] == "Neck"
    # non-unit direction vectors are normalised
    head = py.bone("Head")
    assert abs(np.linalg.norm(head.direction) - 1) < 1e-12 and head.length == 123.9
    legs = load_asf(m / "edge/timegan_02_legs_only.asf")
    assert [b.id for b in legs.bones] == [1, 2, 3, 6, 7, 8]
    leaf = load_asf(m / "edge/vincentluczkow_simple_test.asf")
    assert leaf.bones[0].dofs == () and leaf.bones[0].axis == (90.0, 0.0, 0.0)
    cmu02 = load_asf(m / "cmu/02.asf")  # CRLF and a '# haha' comment as line 3
    assert len(cmu02.bones) == 30


def test_good_text_fields():
    asf = parse_asf(GOOD, path="tiny.asf")
    assert asf.name == "tiny" and asf.version == "1.10" and asf.documentation == "two bones"
    a = asf.bone("a")
    assert a.limits == ((-10, 10), (-20, 20), (-math.inf, math.inf))
    skel = compile_skeleton(asf)
    np.testing.assert_allclose(np.degrees(skel.limits[3:6]), [[-10, 10], [-20, 20], [-np.inf, np.inf]])
    assert skel.names == ("root", "a", "b")


def test_case_crlf_tabs_and_any_order_root():
    text = GOOD.replace("order TX TY TZ RX RY RZ\n  axis XYZ", "AXIS xyz\n  ORDER tx ty tz rz ry rx")
    text = text.replace("  ", "\t").replace("\n", "\r\n")
    asf = parse_asf(text)
    assert asf.root.order == ("tx", "ty", "tz", "rz", "ry", "rx") and asf.root.axis == "XYZ"
    assert parse_asf(text.encode("utf-8")).bones == asf.bones


def test_hierarchy_any_order_and_unlisted_bone():
    text = edited("    root a\n    a b\n", "    a b\n    root a\n")
    assert compile_skeleton(parse_asf(text)).names == ("root", "a", "b")
    text = edited("    a b\n", "")
    asf = parse_asf(text)
    assert any("'b' is not in the hierarchy" in w for w in asf.warnings)
    assert compile_skeleton(asf).names == ("root", "a")


def test_radians_unit():
    text = edited("angle deg", "angle rad").replace("(0 90)", "(0 1.5)")
    skel = compile_skeleton(parse_asf(text))
    np.testing.assert_allclose(skel.limits[-1], [0, 1.5])


BAD_CASES = [
    # (name, (old, new) edit of GOOD, text of the line the error must point at, message part)
    ("unknown bone in hierarchy", ("    a b\n", "    a c\n"), "    a c", "unknown bone 'c'"),
    ("two parents", ("    a b\n", "    a b\n    root b\n"), "    root b", "two parents"),
    ("parent after child", ("    root a\n    a b\n", "    root a\n    a b\n    b a\n"), "    b a", "two parents"),
    ("duplicate names", ("name b", "name a"), "  begin", "duplicate bone name 'a'"),
    ("missing direction", ("    direction 1 0 0\n", ""), "  begin", "has no direction"),
    ("missing length", ("    length 3\n", ""), "  begin", "has no length"),
    (
        "wrong number of limits",
        ("    limits (-10 10)\n           (-20 20)\n", "    limits (-10 10)\n"),
        "    limits (-10 10)",
        "3 dofs but 2 limits",
    ),
    ("non-finite number", ("length 3", "length nan"), "    length nan", "not a finite number"),
    ("inf length", ("length 3", "length inf"), "    length inf", "not a finite number"),
    ("unknown dof token", ("dof rz", "dof rw"), "    dof rw", "unknown dof token 'rw'"),
    ("repeated dof", ("dof rz", "dof rz rz"), "    dof rz rz", "repeated dof"),
    ("bad number", ("direction 1 0 0", "direction 1 zero 0"), "    direction 1 zero 0", "'zero' is not a number"),
    ("bad axis order", ("axis 0 0 90 XYZ", "axis 0 0 90 XYY"), "    axis 0 0 90 XYY", "bad axis order"),
    ("lo above hi", ("(0 90)", "(90 0)"), "    limits (90 0)", "lower limit"),
    ("missing end", ("    limits (0 90)\n  end\n", "    limits (0 90)\n"), "  begin", "no 'end'"),
    ("garbage in bonedata", (":hierarchy", "hello\n:hierarchy"), "hello", "expected 'begin'"),
    ("garbage before sections", (":version 1.10", "hello\n:version 1.10"), "hello", "expected a ':section' keyword"),
    ("limits without dof count", ("    dof rz\n", ""), "    limits (0 90)", "0 dofs but 1 limits"),
    ("bad angle unit", ("angle deg", "angle grad"), "  angle grad", "angle unit"),
]


@pytest.mark.parametrize("name,edit,line_text,msg", BAD_CASES, ids=[c[0] for c in BAD_CASES])
def test_bad_input_names_file_line_reason(name, edit, line_text, msg):
    text = edited(*edit)
    with pytest.raises(AsfError) as info:
        parse_asf(text, path="bad.asf")
    err = info.value
    assert err.path == "bad.asf" and str(err).startswith(f"bad.asf:{err.line}: ")
    assert msg in str(err), str(err)
    assert err.line is not None and text.splitlines()[err.line - 1] == line_text, str(err)


def test_real_cycle_detected():
    # a and b point at each other, neither reachable from root
    text = GOOD.replace("    root a\n    a b\n", "    b a\n    a b\n")
    with pytest.raises(AsfError, match="cycle in hierarchy"):
        parse_asf(text, path="cyc.asf")


def test_empty_truncated_binary_and_huge(tmp_path):
    with pytest.raises(AsfError, match="empty"):
        parse_asf("", path="e.asf")
    with pytest.raises(AsfError, match="empty"):
        parse_asf("# only a comment\n\n", path="e.asf")
    for cut in (10, 200, 500, len(GOOD) - 10):
        with pytest.raises(AsfError):
            parse_asf(GOOD[:cut], path="t.asf")
    with pytest.raises(AsfError, match="binary"):
        parse_asf(b"\x00\x01\x02garbage\xff\xfe", path="b.asf")
    with pytest.raises(AsfError, match="cannot read"):
        load_asf(tmp_path / "missing.asf")
    big = tmp_path / "big.asf"
    with open(big, "wb") as f:
        f.truncate(MAX_FILE_BYTES + 1)  # sparse: no disk used
    with pytest.raises(AsfError, match="limit"):
        load_asf(big)


def test_ten_thousand_bone_chain_loads_without_recursion():
    n = 10_000
    parts = [":version 1.10", ":name chain", ":root", "order TX TY TZ RX RY RZ", "axis XYZ",
             "position 0 0 0", "orientation 0 0 0", ":bonedata"]
    for i in range(n):
        parts += [
            "begin",
            f"id {i + 1}",
            f"name b{i}",
            "direction 0 1 0",
            "length 1",
            "axis 0 0 0 XYZ",
            "dof rz",
            "end",
        ]
    parts += [":hierarchy", "begin", "root b0"] + [f"b{i} b{i + 1}" for i in range(n - 1)] + ["end"]
    t0 = time.perf_counter()
    skel = compile_skeleton(parse_asf("\n".join(parts)))
    assert skel.n_bones == n + 1 and skel.chain(f"b{n - 1}").shape == (n + 1,)
    from ikpose.core.fk import forward_kinematics

    ends = forward_kinematics(skel, skel.rest_pose()).ends
    assert ends[-1, 1] == pytest.approx(n)
    assert time.perf_counter() - t0 < 60


def test_mutated_real_files_raise_only_asf_error():
    """Truncate and corrupt copies of real files: only AsfError (or success), never a hang."""
    m = need_mocap()
    rng = random.Random(1234)
    for path in sorted(m.glob("*/*.asf")):
        data = path.read_bytes()
        for _ in range(12):
            mode = rng.randrange(4)
            if mode == 0:
                mutated = data[: rng.randrange(len(data))]
            elif mode == 1:
                b = bytearray(data)
                for _ in range(rng.randint(1, 8)):
                    b[rng.randrange(len(b))] = rng.randrange(256)
                mutated = bytes(b)
            elif mode == 2:
                lines = data.split(b"\n")
                del lines[rng.randrange(len(lines))]
                mutated = b"\n".join(lines)
            else:
                lines = data.split(b"\n")
                i = rng.randrange(len(lines))
                lines.insert(rng.randrange(len(lines)), lines[i])
                mutated = b"\n".join(lines)
            try:
                compile_skeleton(parse_asf(mutated, path=str(path)))
            except AsfError as exc:
                assert str(exc).startswith(str(path))


def test_load_skeleton_default(default_asf):
    skel = load_skeleton(default_asf)
    assert skel.n_bones == 31

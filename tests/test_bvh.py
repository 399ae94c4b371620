"""Tests for ikpose.formats.bvh, bvh_parse, bvh_fk (BVH reader, writer, forward kinematics)."""

from __future__ import annotations

import dataclasses
import os
import random
from pathlib import Path

import numpy as np
import pytest

from conftest import MOCAP  # noqa: E402  (honours IKPOSE_MOCAP)
from ikpose.errors import BvhError
from ikpose.formats import bvh_parse as bvhmod
from ikpose.formats.bvh import Bvh, BvhJoint, format_bvh, write_bvh
from ikpose.formats.bvh_fk import bvh_fk, bvh_rest_positions, euler_matrix
from ikpose.formats.bvh_parse import parse_bvh, read_bvh

SHARED_BVH = MOCAP / "bvh" / "imusim_16_15.bvh"

ASF_BONES_IN_BVH = [
    # imusim_16_15.bvh (MotionBuilder) has no hipjoint joints: the femurs hang off root.
    "root", "lowerback", "upperback", "thorax", "lowerneck", "upperneck", "head",
    "lclavicle", "lhumerus", "lradius", "lwrist", "lhand", "lfingers", "lthumb",
    "rclavicle", "rhumerus", "rradius", "rwrist", "rhand", "rfingers", "rthumb",
    "rfemur", "rtibia", "rfoot", "rtoes", "lfemur", "ltibia", "lfoot", "ltoes",
]


def shared_bvh() -> Path:
    if not SHARED_BVH.is_file():
        pytest.skip(f"shared mocap data not available ({SHARED_BVH} is missing)")
    return SHARED_BVH


TINY = """\
HIERARCHY
ROOT a
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT b
  {
    OFFSET 0 1 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 0 1
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.04
1 2 3 90 90 0 0 0 0
0 0 0 0 0 0 0 0 90
5 0 0 0 0 0 0 0 0
"""


# ---------------------------------------------------------------------------
# the shared MotionBuilder file
# ---------------------------------------------------------------------------

def test_shared_file_structure():
    b = read_bvh(shared_bvh())
    assert b.n_frames == 471
    assert b.motion.shape == (471, b.n_channels)
    assert abs(b.frame_time - 0.00833333) < 1e-12
    real = [j.name for j in b.joints if not j.is_end_site]
    assert real == ASF_BONES_IN_BVH
    ends = [j.name for j in b.joints if j.is_end_site]
    assert ends == ["head_end", "lfingers_end", "lthumb_end", "rfingers_end", "rthumb_end", "rtoes_end", "ltoes_end"]
    assert b.n_joints == 36
    assert b.n_channels == 6 + 3 * 28
    root = b.joints[0]
    assert root.parent == -1
    assert root.channels == ("Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation")
    assert all(j.channels == ("Zrotation", "Xrotation", "Yrotation") for j in b.joints[1:] if not j.is_end_site)
    np.testing.assert_array_equal(root.offset, [6.939, 97.422, -151.953])
    np.testing.assert_array_equal(b.joints[b.joint_index("lradius")].offset, [0, -29.0864, 0])
    assert b.joints[b.joint_index("lhand")].parent == b.joint_index("lwrist")
    assert b.joints[b.joint_index("lthumb")].parent == b.joint_index("lwrist")
    assert b.joints[b.joint_index("rfemur")].parent == 0
    # frame 0's root position equals the root OFFSET (MotionBuilder style)
    np.testing.assert_array_equal(b.motion[0, :3], root.offset)


def test_shared_file_fk_root_replace_vs_add():
    b = read_bvh(shared_bvh())
    pos = bvh_fk(b)
    assert pos.shape == (471, 36, 3)
    assert np.isfinite(pos).all()
    np.testing.assert_allclose(pos[:, 0], b.motion[:, :3])
    added = bvh_fk(b, frames=[0], position_mode="add")
    np.testing.assert_allclose(added[0, 0], 2 * b.joints[0].offset)
    # lowerback has OFFSET 0: it sits on the root
    np.testing.assert_allclose(pos[:, 1], pos[:, 0], atol=1e-9)
    # bone lengths are preserved by FK
    for i, j in enumerate(b.joints):
        if j.parent >= 0:
            d = np.linalg.norm(pos[:, i] - pos[:, j.parent], axis=1)
            np.testing.assert_allclose(d, np.linalg.norm(j.offset), atol=1e-9)
    # the actor stands: head above the feet in every frame
    assert (pos[:, b.joint_index("head"), 1] > pos[:, b.joint_index("ltoes"), 1] + 100).all()
    sub = bvh_fk(b, frames=slice(0, 471, 4))
    np.testing.assert_allclose(sub, pos[::4])


def test_shared_file_round_trip(tmp_path):
    b = read_bvh(shared_bvh())
    out = tmp_path / "copy.bvh"
    write_bvh(b, out)
    b2 = read_bvh(out)
    assert b2 == b
    assert b2.names == b.names
    np.testing.assert_array_equal(b2.motion, b.motion)
    assert sorted(os.listdir(tmp_path)) == ["copy.bvh"]  # no temp file left behind


# ---------------------------------------------------------------------------
# hand-computed forward kinematics
# ---------------------------------------------------------------------------

def test_tiny_parse():
    b = parse_bvh(TINY)
    assert b.names == ("a", "b", "b_end")
    assert [j.parent for j in b.joints] == [-1, 0, 1]
    assert [j.is_end_site for j in b.joints] == [False, False, True]
    assert b.channel_start == (0, 6, 9)
    assert b.channel_index("b", "yrotation") == 8
    assert b.frame_time == 0.04


def test_tiny_fk_hand_computed():
    b = parse_bvh(TINY)
    pos, rot = bvh_fk(b, return_rotations=True)
    # frame 0: root at (1,2,3), R = Rz(90)·Rx(90).
    #   Rx(90)(0,1,0) = (0,0,1); Rz(90)(0,0,1) = (0,0,1)  -> b  = (1,2,4)
    #   Rx(90)(0,0,1) = (0,-1,0); Rz(90)(0,-1,0) = (1,0,0) -> end = b + (1,0,0)
    np.testing.assert_allclose(pos[0], [[1, 2, 3], [1, 2, 4], [2, 2, 4]], atol=1e-12)
    # frame 1: only b rotates, Ry(90)(0,0,1) = (1,0,0)
    np.testing.assert_allclose(pos[1], [[0, 0, 0], [0, 1, 0], [1, 1, 0]], atol=1e-12)
    # frame 2: pure root translation; position channels replace the OFFSET
    np.testing.assert_allclose(pos[2], [[5, 0, 0], [5, 1, 0], [5, 1, 1]], atol=1e-12)
    np.testing.assert_allclose(rot[0, 0], euler_matrix("ZX", [90, 90]), atol=1e-12)
    np.testing.assert_allclose(rot[0, 2], rot[0, 1])  # end site inherits its parent's rotation
    single = bvh_fk(b, frames=1)
    assert single.shape == (1, 3, 3)
    np.testing.assert_allclose(single[0], pos[1])


def test_rotation_order_matters():
    zx = parse_bvh(TINY)
    xz = parse_bvh(TINY.replace("Zrotation Xrotation Yrotation\n  JOINT", "Xrotation Zrotation Yrotation\n  JOINT", 1))
    assert xz.joints[0].channels[3:] == ("Xrotation", "Zrotation", "Yrotation")
    p_zx = bvh_fk(zx, frames=0)[0]
    p_xz = bvh_fk(xz, frames=0)[0]
    # X-then-Z listing means R = Rx(90)·Rz(90): Rz(90)(0,1,0) = (-1,0,0), Rx(90) keeps it
    #   -> b = (0,2,3); Rz(90)(0,0,1) = (0,0,1), Rx(90)(0,0,1) = (0,-1,0) -> end = (0,1,3)
    np.testing.assert_allclose(p_xz, [[1, 2, 3], [0, 2, 3], [0, 1, 3]], atol=1e-12)
    assert not np.allclose(p_zx, p_xz)


def test_euler_matrix_conventions():
    v = np.array([0.0, 1.0, 0.0])
    np.testing.assert_allclose(euler_matrix("Z", [90]) @ v, [-1, 0, 0], atol=1e-12)
    np.testing.assert_allclose(euler_matrix("X", [90]) @ v, [0, 0, 1], atol=1e-12)
    np.testing.assert_allclose(euler_matrix("Y", [90]) @ [0, 0, 1], [1, 0, 0], atol=1e-12)
    a = np.random.default_rng(0).uniform(-180, 180, (5, 3))
    r = euler_matrix("ZXY", a)
    assert r.shape == (5, 3, 3)
    np.testing.assert_allclose(r @ np.swapaxes(r, -1, -2), np.broadcast_to(np.eye(3), (5, 3, 3)), atol=1e-12)


def test_partial_position_channels_and_add_mode():
    text = TINY.replace(
        "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation",
        "CHANNELS 4 Yposition Zrotation Xrotation Yrotation",
    ).replace("OFFSET 0 0 0", "OFFSET 7 1 0", 1)
    lines = text.splitlines()
    i = lines.index("Frames: 3")
    lines[i + 2 :] = ["10 0 0 0 0 0 0"]
    lines[i] = "Frames: 1"
    b = parse_bvh("\n".join(lines) + "\n")
    np.testing.assert_allclose(bvh_fk(b)[0, 0], [7, 10, 0])  # X, Z from OFFSET; Y replaced
    np.testing.assert_allclose(bvh_fk(b, position_mode="add")[0, 0], [7, 11, 0])
    np.testing.assert_allclose(bvh_rest_positions(b), [[7, 1, 0], [7, 2, 0], [7, 2, 1]])


def test_tiny_round_trip_string_and_file(tmp_path):
    b = parse_bvh(TINY)
    assert parse_bvh(format_bvh(b)) == b
    motion = np.random.default_rng(1).normal(scale=100, size=(4, 9))
    motion[0, 0] = 1e-300
    motion[0, 1] = -0.0
    motion[0, 2] = 1 / 3
    b2 = Bvh(joints=b.joints, frame_time=1 / 120, motion=motion)
    write_bvh(b2, tmp_path / "x.bvh")
    back = read_bvh(tmp_path / "x.bvh")
    assert back == b2
    assert back.frame_time == 1 / 120
    write_bvh(b2, tmp_path / "x.bvh")  # overwriting works too
    assert sorted(os.listdir(tmp_path)) == ["x.bvh"]


def test_dataclasses_are_frozen():
    b = parse_bvh(TINY)
    with pytest.raises(dataclasses.FrozenInstanceError):
        b.frame_time = 2.0  # type: ignore[misc]
    with pytest.raises(ValueError):
        b.motion[0, 0] = 1.0
    with pytest.raises(ValueError):
        b.joints[0].offset[0] = 1.0


def test_deep_chain_no_recursion(tmp_path):
    n = 10_000
    parts = ["HIERARCHY", "ROOT j0", "{", "OFFSET 0 0 0", "CHANNELS 3 Xposition Yposition Zposition"]
    for i in range(1, n):
        parts += [f"JOINT j{i}", "{", "OFFSET 0 1 0", "CHANNELS 1 Zrotation"]
    parts += ["End Site", "{", "OFFSET 0 1 0", "}"]
    parts += ["}"] * n
    parts += ["MOTION", "Frames: 1", "Frame Time: 0.1", " ".join(["0"] * (3 + n - 1))]
    b = parse_bvh("\n".join(parts))
    assert b.n_joints == n + 1
    assert b.joints[-1].is_end_site and b.joints[-1].name == f"j{n - 1}_end"
    pos = bvh_fk(b)
    np.testing.assert_allclose(pos[0, -1], [0, n, 0])
    write_bvh(b, tmp_path / "deep.bvh")
    assert read_bvh(tmp_path / "deep.bvh") == b


def test_case_insensitive_keywords_crlf_and_tabs():
    text = (
        TINY.replace("End Site", "End Site").replace("  ", "\t").replace("\n", "\r\n").replace("HIERARCHY", "hierarchy")
    )
    text = text.replace("Frames: 3", "Frames:\t3")
    b = parse_bvh(text)
    assert b == parse_bvh(TINY)


# ---------------------------------------------------------------------------
# malformed input -> BvhError with the right line
# ---------------------------------------------------------------------------

def _err(text: str) -> BvhError:
    with pytest.raises(BvhError) as ei:
        parse_bvh(text, path="t.bvh")
    e = ei.value
    assert isinstance(e, ValueError)
    assert str(e).startswith(f"t.bvh:{e.line}: ")
    return e


def _lines(text: str) -> list[str]:
    return text.split("\n")


def _with(line_no: int, new: str) -> str:
    ls = _lines(TINY)
    ls[line_no - 1] = new
    return "\n".join(ls)


@pytest.mark.parametrize(
    "line_no, new, expect_line, words",
    [
        (1, "HIERARCHIE", 1, "HIERARCHY"),
        (2, "RooT", 2, "without a joint name"),
        (2, "BONE a", 2, "ROOT"),
        (4, "  OFSET 0 0 0", 4, "unexpected"),
        (4, "  OFFSET 0 0", 4, "OFFSET needs 3"),
        (4, "  OFFSET 0 0 0 0", 4, "OFFSET"),
        (4, "  OFFSET 0 x 0", 4, "not a number"),
        (4, "  OFFSET 0 nan 0", 4, "not a finite number"),
        (5, "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation", 5, "declares 6"),
        (5, "  CHANNELS 5 Xposition Yposition Zposition Zrotation Xrotation Yrotation", 5, "declares 5"),
        (5, "  CHANNELS six Xposition", 5, "channel count"),
        (5, "  CHANNELS 2 Xposition Xposition", 5, "twice"),
        (5, "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Wrotation", 5, "declares 6"),
        (7, "  OFFSET 0 1 0", 7, "expected '{'"),
        (8, "  ", 10, "no OFFSET"),
        (11, "    OFFSET 0 0 1", 11, "expected '{'"),
        (12, "      CHANNELS 1 Xrotation", 12, "End Site cannot have CHANNELS"),
        (13, "    JOINT c", 13, "End Site cannot have child"),
        (15, "", 16, "MOTION before"),
        (16, "MOTIONS", 16, "expected 'ROOT' or 'MOTION'"),
        (17, "Frames: three", 17, "not a non-negative integer"),
        (17, "Frames: -3", 17, "not a non-negative integer"),
        (17, "Frame: 3", 17, "Frames"),
        (18, "Frame Time 0.04", 18, "Frame Time"),
        (18, "Frame Time: soon", 18, "not a number"),
        (18, "Frame Time: -1", 18, "negative"),
        (19, "1 2 3 90 90 0 0 0", 19, "8 values, expected 9"),
        (20, "0 0 0 0 0 0 0 0 90 1", 20, "10 values, expected 9"),
        (20, "0 0 0 0 0 0 0 zero 90", 20, "not a number"),
        (20, "0 0 0 0 0 inf 0 0 90", 20, "non-finite"),
        (21, "", 22, "only 2 motion lines"),
        (17, "Frames: 2", 21, "more motion lines"),
        (17, "Frames: 4", 22, "only 3 motion lines"),
    ],
)
def test_errors_with_line_numbers(line_no, new, expect_line, words):
    e = _err(_with(line_no, new))
    assert e.line == expect_line, str(e)
    assert words in e.message, str(e)
    assert e.path == "t.bvh"


def test_missing_closing_brace_reports_motion_line():
    ls = _lines(TINY)
    del ls[13]  # the '}' closing joint b
    e = _err("\n".join(ls))
    assert e.line == 15 and "MOTION before" in e.message


def test_extra_closing_brace():
    ls = _lines(TINY)
    ls.insert(15, "}")
    e = _err("\n".join(ls))
    assert e.line == 16


@pytest.mark.parametrize("cut_line", [1, 3, 6, 10, 14, 15, 16, 17, 18])
def test_truncated_file(cut_line):
    text = "\n".join(_lines(TINY)[:cut_line]) + "\n"
    e = _err(text)
    assert "end of file" in e.message
    assert e.line in (cut_line, cut_line + 1)


def test_empty_and_blank_files():
    for text in ["", "   \n\n\t\n"]:
        e = _err(text)
        assert e.line == 1 and "empty" in e.message


def test_binary_garbage(tmp_path):
    p = tmp_path / "g.bvh"
    p.write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(range(1, 256)) * 4)
    with pytest.raises(BvhError) as ei:
        read_bvh(p)
    assert ei.value.line == 1
    p.write_bytes(b"HIERARCHY\nROOT a\n{\x00\x01")
    with pytest.raises(BvhError) as ei:
        read_bvh(p)
    assert ei.value.line == 3 and "binary" in ei.value.message
    p.write_bytes(os.urandom(5000))
    with pytest.raises(BvhError):
        read_bvh(p)


def test_size_cap(tmp_path, monkeypatch):
    p = tmp_path / "big.bvh"
    p.write_text(TINY)
    monkeypatch.setattr(bvhmod, "MAX_BVH_BYTES", 100)
    with pytest.raises(BvhError) as ei:
        read_bvh(p)
    assert "limit" in ei.value.message
    with pytest.raises(BvhError):
        parse_bvh(TINY)


def test_zero_frames_and_named_end_site():
    text = TINY.replace("End Site", "End Site tip")
    ls = _lines(text)
    i = ls.index("Frames: 3")
    ls[i] = "Frames: 0"
    del ls[i + 2 :]
    b = parse_bvh("\n".join(ls))
    assert b.n_frames == 0 and b.motion.shape == (0, 9)
    assert bvh_fk(b).shape == (0, 3, 3)
    assert b.names[-1] == "b_end"


def test_bvh_validation():
    j = BvhJoint("a", -1, [0, 0, 0], ("Xrotation",))
    with pytest.raises(ValueError):
        Bvh(joints=(j,), frame_time=0.1, motion=np.zeros((2, 2)))
    with pytest.raises(ValueError):
        BvhJoint("e", 0, [0, 0, 0], ("Xrotation",), is_end_site=True)
    with pytest.raises(ValueError):
        BvhJoint("a", -1, [0, 0], ())
    with pytest.raises(ValueError):  # not a depth-first pre-order
        Bvh(
            joints=(j, BvhJoint("b", 0, [0, 0, 0]), BvhJoint("c", 1, [0, 0, 0]), BvhJoint("d", 2, [0, 0, 0]),
                    BvhJoint("e", 0, [0, 0, 0]), BvhJoint("f", 2, [0, 0, 0])),
            frame_time=0.1,
            motion=np.zeros((1, 1)),
        )


# ---------------------------------------------------------------------------
# mutation fuzz on the shared file
# ---------------------------------------------------------------------------

def _read_or_bvherror(p: Path):
    try:
        read_bvh(p)
    except BvhError as e:
        assert str(e).startswith(f"{p}:{e.line}: ")
        assert e.line >= 1


def test_fuzz_truncation(tmp_path):
    data = shared_bvh().read_bytes()
    rng = random.Random(1234)
    p = tmp_path / "t.bvh"
    for cut in sorted(rng.sample(range(len(data)), 50)):
        p.write_bytes(data[:cut])
        _read_or_bvherror(p)


def test_fuzz_byte_flips(tmp_path):
    data = shared_bvh().read_bytes()
    rng = random.Random(4321)
    p = tmp_path / "f.bvh"
    header_end = data.index(b"MOTION") + 40
    for _ in range(50):
        buf = bytearray(data)
        for _ in range(rng.randint(1, 8)):
            # half the flips land in the hierarchy, where they do the most damage
            i = rng.randrange(header_end) if rng.random() < 0.5 else rng.randrange(len(buf))
            buf[i] = rng.randrange(256)
        p.write_bytes(bytes(buf))
        _read_or_bvherror(p)

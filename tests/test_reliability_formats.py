"""The parsers: numbers are ASCII, lines are counted as an editor counts them, a BOM
is accepted, sizes are bounded (refused at load, with the line), directions normalise without
overflow, a file cut short is reported, the AMC block path reads exactly what the line path
reads, and one frame is read without the rest of the file."""

from __future__ import annotations

import math
import os

import numpy as np
import pytest

from conftest import MOCAP, need_mocap
from ikpose.errors import AmcError, AsfError, BvhError
from ikpose.formats import amc_parse
from ikpose.formats.amc import format_amc, load_amc, load_amc_frame, parse_amc
from ikpose.formats.amc_parse import AmcReader
from ikpose.formats.asf import parse_asf
from ikpose.formats.asf_skeleton import compile_skeleton
from ikpose.formats.bounds import MAX_COORDINATE
from ikpose.formats.bvh_parse import parse_bvh, read_bvh
from ikpose.formats.loading import load_skeleton
from ikpose.formats.textio import feed_text, split_lines
from ikpose.render.meshes import grid_lines
from test_asf import GOOD

AMC = """:FULLY-SPECIFIED
:DEGREES
1
root 1 2 3 10 20 30
a 1 -5 6
b 45
2
root 1 2 3 10 20 30
a 2 -5 6
b 46
"""


def skel_of(text=GOOD):
    return compile_skeleton(parse_asf(text, path="s.asf"))


def asf_error(text) -> AsfError:
    with pytest.raises(AsfError) as info:
        skel_of(text)
    return info.value


def amc_error(text, skel=None) -> AmcError:
    with pytest.raises(AmcError) as info:
        parse_amc(text, skel or skel_of(), path="m.amc")
    return info.value


def line_of(text: str, needle: str) -> int:
    """1-based line (counted at \\n) of the first line containing ``needle``."""
    return next(i for i, line in enumerate(text.split("\n"), start=1) if needle in line)


# -- item 1: numbers are ASCII ----------------------------------------------------------------
@pytest.mark.parametrize("number", ["\u00b2", "\u0661\u0662", "\uff11\uff12", "1_000", "\u0969"])
def test_non_ascii_or_underscored_frame_numbers_are_refused_with_the_line(number):
    text = AMC.replace("\n2\n", f"\n{number}\n")
    err = amc_error(text)
    assert err.line == line_of(text, number) and number in err.message


@pytest.mark.parametrize("value", ["\u00b2", "\u0661\u0662", "\uff11\uff12", "1_000", "nan", "infinity"])
def test_non_ascii_values_are_not_numbers_in_amc_and_asf(value):
    text = AMC.replace("b 46", f"b {value}")
    assert amc_error(text).line == line_of(text, f"b {value}")
    asf = GOOD.replace("length 3", f"length {value}")
    assert asf_error(asf).line == line_of(asf, f"length {value}")
    asf = GOOD.replace("id 2", f"id {value}")
    assert asf_error(asf).line == line_of(asf, f"id {value}")


# -- items 2, 3, 8: sizes are bounded, refused at load with the line -----------------------------
@pytest.mark.parametrize("length", ["1e51", "1e154", "1e308", "1.5e9"])
def test_a_huge_bone_is_refused_naming_its_line(length):
    text = GOOD.replace("length 3", f"length {length}")
    err = asf_error(text)
    assert err.line == line_of(text, "name b") - 2  # the bone's 'begin' line
    assert "out of range" in err.message and "'b'" in err.message


def test_every_bone_1e308_long_and_a_root_at_1e308_are_refused():
    err = asf_error(GOOD.replace("length 2", "length 1e308").replace("length 3", "length 1e308"))
    assert "out of range" in err.message
    text = GOOD.replace("position 0 0 0", "position 1e308 0 0")
    err = asf_error(text)
    assert err.line == line_of(text, "position") and "root position" in err.message


def test_the_skeletons_extent_is_bounded_and_so_is_its_smallness():
    assert "end to end" in asf_error(GOOD.replace("length 2", "length 6e8").replace("length 3", "length 6e8")).message
    assert "too small" in asf_error(GOOD.replace("length 2", "length 1e-320").replace("length 3", "length 0")).message
    skel_of(GOOD.replace("length 2", "length 0").replace("length 3", "length 0"))  # all zero: allowed


def test_amc_root_and_values_beyond_the_bound_are_refused():
    text = AMC.replace("root 1 2 3 10 20 30\na 2", "root 1e200 2 3 10 20 30\na 2")
    err = amc_error(text)
    assert err.line == line_of(text, "1e200") and "out of range" in err.message
    assert "out of range" in amc_error(AMC.replace("b 46", "b 2e9")).message


@pytest.mark.parametrize("scale", [1e6, 1e-6])
def test_skeletons_inside_the_bounds_solve_to_finite_results(scale):
    """The bounds are chosen so that every solver stays finite inside them (the solvers are not
    changed: a bone of 1e51 overflowed the DLS Jacobian before)."""
    import ikpose

    need_mocap()
    text = (MOCAP / "cmu/16.asf").read_text()
    scaled = "\n".join(
        f"{line.split('length')[0]}length {float(line.split()[1]) * scale!r}" if line.strip().startswith("length")
        else line for line in text.splitlines())
    skel = compile_skeleton(parse_asf(scaled, path="scaled.asf"))
    pose = skel.rest_pose()
    end = ikpose.forward_kinematics(skel, pose).ends[skel.index("lhand")]
    target = end + np.array([0.1, 0.2, 0.05]) * skel.height
    for m in ikpose.methods():  # a limbs-only method (two-bone) on the arm, the others to the root
        key = m.solver
        chain = "limb" if m.limbs_only else None
        problem = ikpose.IKProblem.build(skel, [ikpose.Goal("lhand", target)], ikpose.IKSettings(chain_length=chain))
        result = ikpose.get_solver(key).solve(problem, pose)
        assert np.isfinite(result.error) and np.all(np.isfinite(result.pose.dofs)), key
        assert all(math.isfinite(h) for h in result.history), key


def test_absurd_length_units_are_read_as_one_with_a_warning():
    asf = parse_asf(GOOD.replace("length 0.45", "length 1e-320"), path="u.asf")
    assert any("length unit" in w for w in asf.warnings)
    assert math.isfinite(compile_skeleton(asf).metres_per_unit)


def test_grid_of_absurd_size_is_empty_not_a_crash():
    assert grid_lines(float("inf"), 1.0).shape == (0, 3)
    assert grid_lines(1e308, 1e-300).shape == (0, 3)
    assert len(grid_lines(10.0, 1.0)) > 0


def test_bvh_offsets_and_values_are_bounded_and_ascii():
    tiny = ("HIERARCHY\nROOT a\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n"
            " End Site\n {\n  OFFSET 0 1 0\n }\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n1 2 3\n")
    parse_bvh(tiny, path="t.bvh")
    with pytest.raises(BvhError) as info:
        parse_bvh(tiny.replace("OFFSET 0 1 0", "OFFSET 0 1e308 0"), path="t.bvh")
    assert info.value.line == 8 and "out of range" in info.value.message
    with pytest.raises(BvhError) as info:
        parse_bvh(tiny.replace("\n1 2 3", "\n1 2e300 3"), path="t.bvh")
    assert info.value.line == 14
    with pytest.raises(BvhError) as info:
        parse_bvh(tiny.replace("\n1 2 3", "\n1 1_000 3"), path="t.bvh")
    assert info.value.line == 14 and "1_000" in info.value.message


def test_bvh_from_a_fifo_is_refused_not_a_hang(tmp_path):
    fifo = tmp_path / "f.bvh"
    os.mkfifo(fifo)
    with pytest.raises(BvhError, match="not a regular file"):
        read_bvh(fifo)


# -- item 7: directions normalise without overflow ---------------------------------------------
@pytest.mark.parametrize("direction,unit", [("1.4e154 0 0", (1, 0, 0)), ("1e308 1e308 0", (0.5**0.5, 0.5**0.5, 0)),
                                            ("0 -1e200 0", (0, -1, 0)), ("3e-200 4e-200 0", None)])
def test_directions_normalise_without_overflow(direction, unit):
    asf = parse_asf(GOOD.replace("direction 1 0 0", f"direction {direction}"), path="d.asf")
    got = asf.bone("b").direction
    if unit is None:  # a tiny direction is a zero direction, with the README's warning
        assert got == (0.0, 0.0, 0.0) and any("zero direction" in w for w in asf.warnings)
    else:
        np.testing.assert_allclose(got, unit, atol=1e-15)
        assert not any("zero direction" in w for w in asf.warnings)


# -- item 9: a file cut short ----------------------------------------------------------------------
def test_an_amc_cut_at_a_line_boundary_drops_the_partial_frame_with_a_warning():
    skel = skel_of()
    cut = AMC[: AMC.index("b 46")]  # frame 2 stops after root and a
    mo = parse_amc(cut, skel, path="cut.amc")
    assert mo.frame_numbers.tolist() == [1]
    assert any("cut short" in w and "cut.amc:7:" in w for w in mo.warnings)
    sparse = AMC.replace("root 1 2 3 10 20 30\na 2 -5 6\n", "")  # frame 2 gives only b: allowed, as before
    assert parse_amc(sparse, skel).frame_numbers.tolist() == [1, 2]


def test_the_shared_cut_short_file_loses_only_its_partial_frame():
    m = need_mocap()
    skel = load_skeleton(m / "cmu/07.asf")
    mo = load_amc(m / "cmu/07_12.amc", skel)
    assert mo.frame_numbers[-1] == 244 and "frame 245" in mo.warnings[-1]


# -- item 10: lines as editors count them, BOM -------------------------------------------------
@pytest.mark.parametrize("brk", ["\x0b", "\x0c", "\x85", "\u2028", "\u2029", "\r"])
def test_odd_line_breaks_do_not_shift_reported_lines(brk):
    asf = GOOD.replace("# a comment line", f"# a comment{brk}line").replace("length 3", "length x")
    assert asf_error(asf).line == line_of(asf, "length x")
    amc = AMC.replace(":DEGREES", f":DEGREES {brk}").replace("b 46", "b x")
    assert amc_error(amc).line == line_of(amc, "b x")


def test_a_bone_name_with_a_next_line_character_drops_no_bones():
    text = GOOD.replace("name b", "name b\x85x")
    err = asf_error(text)  # 'b\x85x' is two words: an error on its own line, not 3 bones gone
    assert err.line == line_of(text, "name b")


def test_split_lines_counts_only_newlines():
    assert split_lines("a\x0bb\r\nc\x85d\u2028e\n") == ["a\x0bb", "c\x85d\u2028e"]


def test_a_utf8_bom_is_accepted(tmp_path):
    (tmp_path / "b.asf").write_bytes(b"\xef\xbb\xbf" + GOOD.encode())
    (tmp_path / "b.amc").write_bytes(b"\xef\xbb\xbf" + AMC.encode())
    skel = load_skeleton(tmp_path / "b.asf")
    assert skel.n_bones == 3
    assert load_amc(tmp_path / "b.amc", skel).frame_numbers.tolist() == [1, 2]
    assert parse_amc("\ufeff" + AMC, skel).frame_numbers.tolist() == [1, 2]


# -- item 14: the AMC block path reads exactly what the line path reads ----------------------
def _line_path_only(monkeypatch):
    monkeypatch.setattr(amc_parse.AmcReader, "_block", lambda self, block: False)


def big_amc(skel, n=240) -> str:
    rng = np.random.default_rng(3)
    poses = skel.rest_pose()
    dofs = rng.uniform(-1, 1, (n, skel.n_dofs))
    root = rng.uniform(-50, 50, (n, 3))
    return format_amc(skel, type(poses)(root, dofs))


EDITS = [
    ("bones reordered in one frame", lambda t: _swap_lines(t, 200), True),
    ("an unknown bone", lambda t: t.replace("\n200\nroot", "\n200\nROOTX", 1), False),
    ("a comment", lambda t: t.replace("\n150\n", "\n150  # here\n", 1), True),
    ("a line break moved", lambda t: _move_break(t, 180), False),
    ("a value out of range", lambda t: _first_value(t, 210, lambda v: "2e9"), False),
    ("a missing value", lambda t: _drop_value(t, 160), False),
    ("frames out of sequence", lambda t: t.replace("\n120\n", "\n121\n", 1), False),
    ("CRLF in one frame", lambda t: _crlf_frame(t, 222), True),
    ("a blank line", lambda t: t.replace("\n90\n", "\n\n90\n", 1), True),
    ("a bone given twice", lambda t: _repeat_bone(t, 190), False),
    ("a non-ASCII digit", lambda t: _first_value(t, 77, lambda v: "\u0661" + v), False),
    ("an underscore in a number", lambda t: _first_value(t, 78, lambda v: "1_0"), False),
    ("a cut-short last frame", lambda t: t[: t.rindex("\n", 0, len(t) - 1) + 1], True),
]


def _frame_span(t: str, number: int) -> tuple[int, int]:
    a = t.index(f"\n{number}\n") + 1
    return a, t.index(f"\n{number + 1}\n", a) + 1


def _swap_lines(t, number):
    a, b = _frame_span(t, number)
    lines = t[a:b].split("\n")
    lines[2], lines[3] = lines[3], lines[2]
    return t[:a] + "\n".join(lines) + t[b:]


def _first_value(t, number, new):
    a, b = _frame_span(t, number)
    lines = t[a:b].split("\n")
    toks = lines[1].split(" ")
    toks[1] = new(toks[1])
    lines[1] = " ".join(toks)
    return t[:a] + "\n".join(lines) + t[b:]


def _move_break(t, number):
    a, b = _frame_span(t, number)
    lines = t[a:b].split("\n")
    head, rest = lines[2].rsplit(" ", 1)  # the last value of the 2nd bone line moves down a line
    lines[2], lines[3] = head, rest + " " + lines[3]
    return t[:a] + "\n".join(lines) + t[b:]


def _drop_value(t, number):
    a, b = _frame_span(t, number)
    lines = t[a:b].split("\n")
    lines[1] = lines[1].rsplit(" ", 1)[0]
    return t[:a] + "\n".join(lines) + t[b:]


def _crlf_frame(t, number):
    a, b = _frame_span(t, number)
    return t[:a] + t[a:b].replace("\n", "\r\n") + t[b:]


def _repeat_bone(t, number):
    a, b = _frame_span(t, number)
    lines = t[a:b].split("\n")
    lines.insert(3, lines[2])
    return t[:a] + "\n".join(lines) + t[b:]


@pytest.mark.parametrize("name,edit,ok", EDITS, ids=[e[0] for e in EDITS])
def test_block_path_and_line_path_agree(monkeypatch, name, edit, ok):
    need_mocap()
    skel = load_skeleton(MOCAP / "cmu/16.asf")
    text = edit(big_amc(skel))
    monkeypatch.setattr(amc_parse, "BLOCK_CHARS", 6000)  # many blocks: some read at once, some by lines

    def read():
        try:
            mo = parse_amc(text, skel, path="e.amc")
            return mo.frame_numbers, mo.poses.root_translation, mo.poses.dofs, mo.warnings
        except AmcError as exc:
            return str(exc)

    both = read()
    with monkeypatch.context() as m:
        _line_path_only(m)
        lines = read()
    assert isinstance(both, tuple) == ok, both if isinstance(both, str) else name
    if ok:
        for x, y in zip(both[:3], lines[:3], strict=False):
            np.testing.assert_array_equal(x, y)
        assert both[3] == lines[3]
    else:
        assert both == lines


def test_block_path_reads_the_shared_motions_as_the_line_path_does(monkeypatch):
    m = need_mocap()
    for asf, amc in [("cmu/16.asf", "cmu/16_15.amc"), ("other/vicon_fullbody5_B0035.asf",
                                                        "other/vicon_fullbody5_B0035_S02_T01.amc"),
                     ("other/blade_trial1.asf", "other/blade_trial1.amc")]:
        skel = load_skeleton(m / asf)
        both = load_amc(m / amc, skel)
        with monkeypatch.context() as mp:
            _line_path_only(mp)
            lines = load_amc(m / amc, skel)
        np.testing.assert_array_equal(both.poses.dofs, lines.poses.dofs)
        np.testing.assert_array_equal(both.poses.root_translation, lines.poses.root_translation)


def test_one_frame_is_read_without_the_rest_of_the_file(tmp_path):
    need_mocap()
    skel = load_skeleton(MOCAP / "cmu/16.asf")
    text = (MOCAP / "cmu/16_15.amc").read_bytes()
    path = tmp_path / "tail.amc"
    path.write_bytes(text + b"\r\nthis is not a bone 1 2 3\r\n")  # broken after the last frame
    with pytest.raises(AmcError):
        load_amc(path, skel)
    whole = load_amc(MOCAP / "cmu/16_15.amc", skel)
    motion, pose, number = load_amc_frame(path, skel, 5)
    assert number == 5 and len(motion) < len(whole)
    np.testing.assert_array_equal(pose.dofs, whole.pose_at(5).dofs)
    _, first, number = load_amc_frame(path, skel)
    assert number == 1
    np.testing.assert_array_equal(first.dofs, whole.pose_at(1).dofs)
    with pytest.raises(IndexError, match="frames run 1..471"):
        load_amc_frame(MOCAP / "cmu/16_15.amc", skel, 9999)


def test_a_file_read_in_pieces_is_read_as_read_text_reads_it(tmp_path):
    """A byte that is not UTF-8 far into the file (after pieces were already read as UTF-8):
    the whole file is Latin-1, as for read_text; a non-ASCII name early stays what it was."""
    skel = compile_skeleton(parse_asf(GOOD.replace(" b\n", " b\xe9\n").replace(" a b\n", " a b\xe9\n"), path="s"))
    frames = "".join(f"{k}\nroot 1 2 3 10 20 30\na 1 -5 6\nb\xe9 45\n" for k in range(1, 3000))
    for tail in ("# caf\xe9\n", ""):
        path = tmp_path / "l1.amc"
        path.write_bytes((":DEGREES\n" + frames + tail).encode("latin-1"))
        reader, done = feed_text(path, AmcError, lambda size: AmcReader(skel, str(path), size_hint=size),
                                 chunk_bytes=1000)
        numbers, root, dofs = reader.finish()
        assert done and len(numbers) == 2999 and abs(dofs).max() <= MAX_COORDINATE
        np.testing.assert_array_equal(dofs, load_amc(path, skel).poses.dofs)
    with pytest.raises(AmcError) as info:  # an error found in the pieces names the Latin-1 text
        feed_text(path, AmcError, lambda size: AmcReader(skel_of(), str(path)), chunk_bytes=1000)[0].finish()
    assert info.value.line == 5 and "'b\xe9'" in info.value.message

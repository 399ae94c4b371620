"""Time, memory and output that grow wrongly, and terminal safety.
Paths over the tree and the task file stay near-linear (a run that would take minutes on the
quadratic paths is stopped by ``signal.alarm`` and reported as a hang: these are guards, not
timings; the numbers are in ``python scripts/bench.py reliability``); messages are short (long names
cut) and escape what a terminal would act on."""

from __future__ import annotations

import json
import signal

import pytest

from test_reliability_fuzz import Hang, _alarm, run_cli
from test_reliability_inputs import bvh_text, one_line

#: seconds a guarded call may take; the quadratic paths took minutes at these sizes
GUARD_SECONDS = 40


def guarded(fn, *args):
    old = signal.signal(signal.SIGALRM, _alarm)
    signal.alarm(GUARD_SECONDS)
    try:
        return fn(*args)
    except Hang:
        pytest.fail(f"{fn.__name__} ran over {GUARD_SECONDS} s: a path that grows quadratically")
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def children_bvh(n: int) -> str:
    """A root with ``n`` one-bone children, each ending in an End Site."""
    out = ["HIERARCHY", "ROOT root", "{", "OFFSET 0 0 0",
           "CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"]
    for i in range(n):
        out += [f"JOINT k{i}", "{", f"OFFSET {i % 7 - 3} 1 0", "CHANNELS 3 Zrotation Xrotation Yrotation",
                "End Site", "{", "OFFSET 0 1 0", "}", "}"]
    out += ["}", "MOTION", "Frames: 1", "Frame Time: 0.0333", " ".join(["0"] * (6 + 3 * n))]
    return "\n".join(out) + "\n"


# -- item 8 ---------------------------------------------------------------------------------------
def test_the_limbs_of_a_joint_with_10k_children_are_found_in_linear_time():
    from ikpose.core.limbs import limbs
    from ikpose.formats.bvh_parse import parse_bvh
    from ikpose.formats.bvh_skeleton import compile_bvh

    skel = compile_bvh(parse_bvh(children_bvh(10_000)))
    found = guarded(limbs, skel)
    assert len(found) == 10_000  # every child is a branch of the root


def test_100k_task_handles_are_read_in_linear_time():
    from ikpose.posing.taskfile import parse_task

    handles = ",\n".join(f'  {{"bone": "b{i}", "target": [{i % 10}, 1, 2]}}' for i in range(100_000))
    text = '{"handles": [\n' + handles + "\n]}"
    task = guarded(parse_task, text, "many.json")
    assert len(task.handles) == 100_000 and task.handles[-1].bone == "b99999"


def test_info_on_a_10k_deep_bvh_prints_no_megabytes_of_indentation(tmp_path):
    p = tmp_path / "deep.bvh"
    p.write_text(bvh_text(10_000))
    rc, out, err = run_cli(["info", str(p)])
    assert rc == 0, err[-1000:]
    lines = out.splitlines()
    assert len(lines) > 10_000
    assert max(len(line) for line in lines) < 300, max(lines, key=len)[:200]
    assert "[depth 10000]" in out


def test_a_huge_bone_name_makes_short_messages(tmp_path):
    p = tmp_path / "long.bvh"
    name = "x" * 2_000_000
    p.write_text(bvh_text(3).replace("JOINT j1\n", f"JOINT {name}\n"))
    rc, out, err = run_cli(["info", str(p)])
    assert rc == 0, err[-500:]
    assert max(len(line) for line in out.splitlines()) < 400 and "[2000000 characters]" in out
    one_line(*run_cli(["solve", str(p), "--effector", "nope", "--target", "1", "2", "3"]), "unknown bone 'nope'")
    line = one_line(*run_cli(["solve", str(p), "--effector", name + "y", "--target", "1", "2", "3"]),
                    "unknown bone")
    assert len(line) < 400, len(line)
    # an error naming the huge name (a joint of no OFFSET) is cut too
    bad = tmp_path / "bad.bvh"
    bad.write_text(bvh_text(3).replace("JOINT j1\n{\nOFFSET 0 1 0\n", f"JOINT {name}\n{{\n"))
    line = one_line(*run_cli(["info", str(bad)]), "bad.bvh:")
    assert len(line) < 400, len(line)


# -- item 13: terminal escapes ------------------------------------------------------------------
ESCAPES = "\x1b]0;pwned\x07\x1b[31mred\x9b2J\u202e"


def test_escape_sequences_in_bone_names_never_reach_the_terminal(tmp_path):
    p = tmp_path / "esc.bvh"
    p.write_text(bvh_text(3).replace("JOINT j1\n", f"JOINT j1{ESCAPES}\n"))
    rc, out, err = run_cli(["info", str(p)])
    assert rc == 0, err
    assert r"j1\x1b]0;pwned\x07\x1b[31mred\x9b2J\u202e" in out
    for bad in ("\x1b", "\x07", "\x9b", "\u202e"):
        assert bad not in out and bad not in err
    rc, out, err = run_cli(["info", str(p), "--json"])
    assert rc == 0 and "\x1b" not in out
    assert any(b["name"] == f"j1{ESCAPES}" for b in json.loads(out)["bones"])  # JSON keeps the name exact
    line = one_line(*run_cli(["solve", str(p), "--effector", f"x{ESCAPES}", "--target", "1", "2", "3"]))
    assert "\x1b" not in line and r"\x1b" in line


def test_a_latin1_bvh_with_c1_controls_and_a_newline_in_a_path_are_escaped(tmp_path):
    p = tmp_path / "c1.bvh"
    p.write_bytes(bvh_text(3).replace("JOINT j1\n", "JOINT j1\x9b31m\n").encode("latin-1"))
    rc, out, err = run_cli(["info", str(p)])
    assert rc == 0, err
    assert "\x9b" not in out and r"j1\x9b31m" in out
    odd = tmp_path / "a\nb\x1b[2J.asf"
    line = one_line(*run_cli(["info", str(odd)]))
    assert "\n" not in line.strip() and "\x1b" not in line


def test_printable_is_the_one_formatting_of_messages():
    from ikpose.errors import IkposeError, ParseError, printable

    assert printable("a\x1b[31mb\nc") == r"a\x1b[31mb\x0ac"
    e = ParseError("f.bvh", 3, "joint " + "n" * 10_000 + "\x1b")
    assert len(str(e)) < 300 and "\x1b" not in str(e) and "[10001 characters]" in str(e)
    assert str(IkposeError("tab\tkept")) == "tab\tkept"


def test_a_solve_on_a_joint_with_10k_children_is_refused_before_the_square_table(tmp_path):
    p = tmp_path / "wide.bvh"
    p.write_text(children_bvh(10_000))
    rc, out, err = guarded(run_cli, ["solve", str(p), "--effector", "k3", "--target", "1", "2", "3"])
    one_line(rc, out, err, "wide.bvh", "20001 bones are more than the solvers take")


def test_a_solve_on_a_joint_with_2k_children_works(tmp_path):
    p = tmp_path / "wide.bvh"
    p.write_text(children_bvh(2_000))
    rc, out, err = guarded(run_cli, ["solve", str(p), "--effector", "k3", "--target", "1", "2", "3", "--json",
                                     "--max-iterations", "10"])
    assert rc == 0, err[-1000:]
    assert json.loads(out)["effector"]

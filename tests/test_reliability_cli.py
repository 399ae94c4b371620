"""The command line (in-process through ``ikpose.cli.main.main``): negative numbers
in exponent form, empty ``--out``, streaming ``fk --all-frames`` with the same bytes as the one
JSON document, one frame read without the rest of the file, warnings only after success, no
``null`` or ``inf`` where a number is promised."""

from __future__ import annotations

import contextlib
import io
import json

import numpy as np
import pytest

from conftest import MOCAP, need_mocap
from ikpose.cli import fk as fk_cli
from ikpose.cli.main import _available, build_parser, main
from ikpose.core.fk import forward_kinematics
from ikpose.formats.amc import load_amc
from ikpose.formats.loading import load_skeleton
from ikpose.formats.textio import json_dumps
from test_asf import GOOD


def run(*argv) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in argv])
        except SystemExit as exc:  # argparse
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    return lines[0]


# -- item 11 -----------------------------------------------------------------------------------
@pytest.mark.parametrize("command", ["solve", "render", "screenshot"])
def test_negative_numbers_in_exponent_form_are_numbers(command, default_asf):
    parser = build_parser(_available())
    args = parser.parse_args([command, str(default_asf), "--effector", "lhand", "--target", "-1e1", "5", "-1e-3",
                              "--out", "x.png" if command == "screenshot" else "x.amc"])
    assert args.target == [-10.0, 5.0, -0.001]


def test_a_solve_to_a_target_written_as_minus_1e1_reaches_it(default_asf):
    rc, out, err = run(
        "solve", default_asf, "--effector", "lhand", "--target", "-1e1", "5", "-2.5E-1", "--chain", "root", "--json"
    )
    assert rc == 0, err
    res = json.loads(out)
    assert res["goals"][0]["target"] == [-10.0, 5.0, -0.25] and res["converged"]


@pytest.mark.parametrize("argv", [
    ["solve", "{asf}", "--effector", "lhand", "--target", 1, 2, 3, "--out", ""],
    ["render", "{asf}", "--effector", "lhand", "--target", 1, 2, 3, "--out", ""],
    ["screenshot", "{asf}", "--out", " "],
    ["compare", "--out", ""],
    ["gui", "--state-out", "", "--headless", "--frames", 1],
])
def test_an_empty_output_path_is_an_error(argv, default_asf, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    rc, out, err = run(*[str(default_asf) if a == "{asf}" else a for a in argv])
    assert rc == 2 and "empty string" in one_line(err)
    assert list(tmp_path.iterdir()) == []  # nothing written into the current folder


# -- item 14: fk streams the same bytes ---------------------------------------------------------
def test_streamed_fk_json_is_byte_for_byte_the_one_document(monkeypatch):
    m = need_mocap()
    skel = load_skeleton(m / "cmu/16.asf")
    motion = load_amc(m / "cmu/16_15.amc", skel)
    fk = forward_kinematics(skel, motion.poses)
    order = list(skel.file_order)
    expected = (
        json_dumps(
            {
                "units": "file",
                "bones": [skel.names[b] for b in order],
                "frames": [
                    {"frame": int(n), "start": s.tolist(), "end": e.tolist()}
                    for n, s, e in zip(motion.frame_numbers, fk.starts[:, order], fk.ends[:, order], strict=False)
                ],
            }
        )
        + "\n"
    )
    monkeypatch.setattr(fk_cli, "CHUNK_FRAMES", 100)  # five chunks
    rc, out, err = run("fk", m / "cmu/16.asf", "--amc", m / "cmu/16_15.amc", "--all-frames", "--json")
    assert rc == 0, err
    assert out == expected


def test_one_frame_needs_only_the_file_up_to_it_and_all_frames_need_all(tmp_path):
    m = need_mocap()
    bad = tmp_path / "tail.amc"
    bad.write_bytes((m / "cmu/16_15.amc").read_bytes() + b"472\r\nroot 1 2 3\r\n")  # broken at its end
    rc, out, err = run("fk", m / "cmu/16.asf", "--amc", bad, "--frame", 5, "--json")
    assert rc == 0, err
    rc0, out0, _ = run("fk", m / "cmu/16.asf", "--amc", m / "cmu/16_15.amc", "--frame", 5, "--json")
    assert out == out0
    rc, out, err = run("fk", m / "cmu/16.asf", "--amc", bad, "--all-frames", "--json")
    assert rc == 2 and out == "" and f"{bad}:" in one_line(err) and "root has 6 values" in err
    rc, out, err = run("fk", m / "cmu/16.asf", "--amc", m / "cmu/16_15.amc", "--frame", 999)
    assert rc == 2 and "frames run 1..471" in one_line(err)


def test_motion_warnings_come_after_success_and_never_with_an_error():
    m = need_mocap()
    rc, out, err = run("fk", m / "cmu/07.asf", "--amc", m / "cmu/07_12.amc", "--all-frames", "--json")
    assert rc == 0 and len(json.loads(out)["frames"]) == 244
    assert "warning:" in err and "frame 245" in err
    rc, out, err = run("solve", m / "cmu/07.asf", "--amc", m / "cmu/07_12.amc", "--frame", 245, "--effector", "lhand",
                       "--target", 1, 2, 3)
    assert rc == 2 and "no frame 245" in one_line(err)


# -- item 8: no null, no inf -------------------------------------------------------------------
def test_absurd_units_and_positions_print_no_inf_and_no_null(tmp_path):
    units = tmp_path / "u.asf"
    units.write_text(GOOD.replace("length 0.45", "length 1e-320"))
    rc, out, err = run("info", units)
    assert rc == 0 and "inf" not in out.split("units:")[1].split("\n")[0] and "nan" not in out
    rc, out, err = run("fk", units, "--units", "m", "--json")
    assert rc == 0 and "null" not in out
    far = tmp_path / "far.asf"
    far.write_text(GOOD.replace("position 0 0 0", "position 1e308 0 0"))
    for argv in (
        ["info", far],
        ["fk", far, "--json"],
        ["solve", far, "--effector", "b", "--target", 1, 2, 3, "--json"],
    ):
        rc, out, err = run(*argv)
        assert rc == 2 and out == "" and f"{far}:" in one_line(err) and "out of range" in err


def test_a_huge_bone_is_refused_before_any_solver_sees_it(tmp_path):
    huge = tmp_path / "h.asf"
    huge.write_text(GOOD.replace("length 3", "length 1e154"))
    rc, out, err = run("solve", huge, "--effector", "b", "--target", 1, 2, 3, "--solver", "dls", "--json")
    assert rc == 2 and f"{huge}:" in one_line(err)


def test_fk_of_every_frame_is_finite_for_the_shared_motions():
    m = need_mocap()
    rc, out, err = run("fk", m / "other/vicon_fullbody5_B0035.asf", "--amc",
                       m / "other/vicon_fullbody5_B0035_S02_T01.amc", "--all-frames", "--json")
    assert rc == 0, err
    frames = json.loads(out)["frames"]
    assert np.isfinite(np.array([f["end"] for f in frames], dtype=float)).all()
    assert MOCAP.is_dir()

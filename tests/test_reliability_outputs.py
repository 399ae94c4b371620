"""Nothing a user made is lost. One output policy for every
writer (docs/reliability.md): never over an input (same file by inode), never a read-only or
non-regular file, a symlink written through (the link stays), an existing file keeps its
mode, names over 255 bytes refused in one line; the compare folder written whole and swapped
in; Blender's 63-byte cap on bone names met by renaming (mapped back)."""

from __future__ import annotations

import os
import stat
import subprocess
import sys
import threading
import time

import pytest

from conftest import SRC
from ikpose.errors import WriteError
from ikpose.formats.textio import atomic_write_text, check_folder, write_folder
from test_reliability_fuzz import run_cli
from test_reliability_inputs import bvh_text, one_line

SOLVE = ["--effector", "lhand", "--target", "5", "20", "5", "--max-iterations", "5"]


@pytest.fixture
def skel_copy(tmp_path, default_asf):
    """A writable copy of the bundled skeleton and a one-frame AMC of it (made by solve)."""
    asf = tmp_path / "sk.asf"
    asf.write_bytes(default_asf.read_bytes())
    amc = tmp_path / "m.amc"
    rc, out, err = run_cli(["solve", str(asf), *SOLVE, "--out", str(amc)])
    assert rc == 0, err
    return asf, amc


# -- item 9: never over an input -------------------------------------------------------------------
def test_an_output_onto_an_input_is_refused_and_the_input_kept(tmp_path, skel_copy):
    asf, amc = skel_copy
    before = {p: p.read_bytes() for p in (asf, amc)}
    hard = tmp_path / "hard.asf"
    os.link(asf, hard)
    link = tmp_path / "link.amc"
    link.symlink_to(amc)
    runs = [
        ["solve", str(asf), *SOLVE, "--out", str(asf)],
        ["solve", str(asf), *SOLVE, "--out", str(tmp_path / "." / "sk.asf")],  # another spelling
        ["solve", str(asf), *SOLVE, "--out", str(hard)],  # a hard link: the same inode
        ["solve", str(asf), "--amc", str(amc), *SOLVE, "--out", str(amc)],
        ["solve", str(asf), "--amc", str(amc), *SOLVE, "--out", str(link)],  # through a symlink
        ["solve", str(asf), *SOLVE, "--save-task", str(asf)],
        ["export", str(asf), "--amc", str(amc), "--out", str(amc.with_suffix(".bvh"))],  # fine: a new file
    ]
    for argv in runs[:-1]:
        one_line(*run_cli(argv), "is the input")
    for p, data in before.items():
        assert p.read_bytes() == data
    rc, out, err = run_cli(runs[-1])
    assert rc == 0, err


def test_a_bvh_export_onto_its_own_bvh_is_refused(tmp_path):
    src = tmp_path / "walk.bvh"
    src.write_text(bvh_text(3, rows=5, frames="5"))
    data = src.read_bytes()
    one_line(*run_cli(["export", str(src), "--frame", "3", "--out", str(src)]), "is the input")
    assert src.read_bytes() == data


# -- item 10: read-only files, symlinks, modes -------------------------------------------------
def test_a_read_only_file_is_not_replaced(tmp_path, skel_copy):
    asf, _ = skel_copy
    ro = tmp_path / "ro.amc"
    ro.write_text("keep")
    ro.chmod(0o444)
    one_line(*run_cli(["solve", str(asf), *SOLVE, "--out", str(ro)]), "read-only")
    assert ro.read_text() == "keep" and stat.S_IMODE(ro.stat().st_mode) == 0o444
    with pytest.raises(WriteError, match="read-only"):
        atomic_write_text(ro, "x")
    assert ro.read_text() == "keep"


def test_a_replaced_file_keeps_its_mode(tmp_path):
    p = tmp_path / "p.json"
    p.write_text("old")
    p.chmod(0o600)
    atomic_write_text(p, "new")
    assert p.read_text() == "new" and stat.S_IMODE(p.stat().st_mode) == 0o600


def test_bvh_and_amc_writes_through_a_symlink_keep_the_link(tmp_path, skel_copy):
    asf, amc = skel_copy
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    for suffix, argv in ((".bvh", ["export", str(asf)]), (".amc", ["solve", str(asf), *SOLVE])):
        real = elsewhere / f"real{suffix}"
        real.write_text("old")
        link = tmp_path / f"link{suffix}"
        link.symlink_to(real)
        rc, out, err = run_cli([*argv, "--out", str(link)])
        assert rc == 0, err
        assert link.is_symlink() and real.read_text() != "old"


@pytest.mark.blender
def test_a_blend_export_through_a_symlink_keeps_the_link_and_the_mode(tmp_path, default_asf):
    from ikpose.jobs.blender.runner import find_blender

    if find_blender(None) is None:
        pytest.skip("no Blender on PATH")
    real = tmp_path / "real.blend"
    real.write_text("old")
    real.chmod(0o640)
    link = tmp_path / "rig.blend"
    link.symlink_to(real)
    rc, out, err = run_cli(["export", str(default_asf), "--out", str(link)])
    assert rc == 0, err
    assert link.is_symlink() and real.stat().st_size > 1000  # Blender's file, through the link
    assert stat.S_IMODE(real.stat().st_mode) == 0o640


# -- item 6: names over 255 bytes -----------------------------------------------------------------
@pytest.mark.parametrize("option, suffix", [("--out", ".amc"), ("--save-task", ".json")])
def test_an_output_name_over_255_bytes_is_one_line(tmp_path, default_asf, option, suffix):
    long = tmp_path / ("a" * 260 + suffix)
    one_line(*run_cli(["solve", str(default_asf), *SOLVE, option, str(long)]), "bytes", "255")


def test_the_longest_allowed_name_is_written(tmp_path, default_asf):
    name = "b" * (255 - 4) + ".amc"  # the temporary file beside it must fit too
    rc, out, err = run_cli(["solve", str(default_asf), *SOLVE, "--out", str(tmp_path / name)])
    assert rc == 0, err
    assert [p.name for p in tmp_path.iterdir()] == [name]


@pytest.mark.parametrize("argv", [["export", "{asf}", "--out", "{long}.bvh"],
                                  ["render", "{asf}", "--effector", "lhand", "--target", "5", "20", "5", "--out",
                                   "{long}.gif"],
                                  ["screenshot", "{asf}", "--out", "{long}.png"],
                                  ["compare", "--targets", "2", "--out", "{long}"]])
def test_every_command_refuses_a_long_name_before_working(tmp_path, default_asf, argv):
    long = str(tmp_path / ("c" * 300))
    one_line(*run_cli([a.format(asf=default_asf, long=long) for a in argv]), "255")


def test_a_gui_screenshot_name_over_255_bytes_is_one_line(tmp_path, default_asf):
    one_line(*run_cli(["gui", str(default_asf), "--screenshot", str(tmp_path / ("d" * 300 + ".png"))]), "255")


# -- item 11: the compare folder is one run's, whole -----------------------------------------
REPORT = __import__("ikpose.cli.compare", fromlist=["REPORT_FILES"]).REPORT_FILES


def test_write_folder_swaps_a_whole_folder_in_and_never_mixes_two_writers(tmp_path):
    out = tmp_path / "rep"

    def writer(tag: str):
        def write(folder):
            for name in ("results.json", "a.png", "b.png", "report.md"):
                (folder / name).write_text(tag)
                time.sleep(0.005)
        return write

    errors = []

    def run(tag):
        try:
            for _ in range(8):
                write_folder(out, writer(tag), REPORT)
        except Exception as exc:  # noqa: BLE001
            errors.append(exc)

    def read_whole_folder() -> set:
        """The tags in the folder a reader opened (the folder itself, not the name, which may be
        swapped meanwhile)."""
        fd = os.open(out, os.O_RDONLY | os.O_DIRECTORY)
        try:
            tags = set()
            for name in os.listdir(fd):
                f = os.open(name, os.O_RDONLY, dir_fd=fd)
                try:
                    tags.add(os.read(f, 100).decode())
                finally:
                    os.close(f)
            return tags
        finally:
            os.close(fd)

    seen = []
    threads = [threading.Thread(target=run, args=(t,)) for t in ("one", "two")]
    for t in threads:
        t.start()
    while any(t.is_alive() for t in threads):
        try:
            seen.append(read_whole_folder())
        except OSError:  # caught between rename and rename, or the old folder being removed
            pass
    for t in threads:
        t.join()
    assert not errors, errors
    assert len({p.read_text() for p in out.iterdir()}) == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rep"]  # no partial or old folder left
    assert all(len(tags) <= 1 for tags in seen), [s for s in seen if len(s) > 1][:3]


def test_a_compare_replaces_an_earlier_report_whole(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "unreachable.png").write_bytes(b"from another run")  # a picture of a run with pictures
    (out / "results.json").write_text("{}")
    rc, o, err = run_cli(["compare", "--targets", "2", "--drag-steps", "2", "--solvers", "dls", "--no-pictures",
                          "--no-dcc", "--no-posing", "--quiet", "--out", str(out)])
    assert rc == 0, err
    names = {p.name for p in out.iterdir()}
    assert "unreachable.png" not in names and {"report.md", "results.json"} <= names


def test_a_compare_never_replaces_a_folder_of_the_users(tmp_path):
    out = tmp_path / "mine"
    out.mkdir()
    (out / "notes.txt").write_text("mine")
    one_line(*run_cli(["compare", "--targets", "2", "--out", str(out)]), "did not write")
    assert (out / "notes.txt").read_text() == "mine"
    with pytest.raises(WriteError):
        check_folder(out, REPORT)


def test_two_compare_processes_into_one_folder_leave_one_runs_report(tmp_path):
    out = tmp_path / "rep"
    env = dict(os.environ, PYTHONPATH=str(SRC))
    argv = [sys.executable, "-m", "ikpose", "compare", "--targets", "2", "--drag-steps", "2", "--solvers", "dls",
            "--no-pictures", "--no-dcc", "--no-posing", "--quiet", "--out", str(out)]
    procs = [subprocess.Popen(argv + ["--seed", str(s)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
             for s in (1, 2)]
    for p in procs:
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err.decode()[-1000:]
    import json

    seed = json.loads((out / "results.json").read_text())["config"]["seed"]
    assert f"(seed {seed})" in (out / "report.md").read_text()


# -- item 14: Blender's 63-byte bone names -----------------------------------------------------------
def test_bone_names_over_63_bytes_are_renamed_uniquely_and_mapped_back():
    from ikpose.formats.bvh_parse import parse_bvh
    from ikpose.formats.bvh_skeleton import compile_bvh
    from ikpose.jobs.blender.rig_spec import BLENDER_NAME_BYTES, rig_spec

    long = "L" * 70
    text = bvh_text(4).replace("JOINT j1\n", f"JOINT {long}A\n").replace("JOINT j2\n", f"JOINT {long}B\n")
    text = text.replace("JOINT j3\n", "JOINT " + "\u00e9" * 41 + "\n")  # 82 bytes of UTF-8
    skel = compile_bvh(parse_bvh(text))
    spec = rig_spec(skel)
    names = [b["name"] for b in spec["bones"]]
    assert all(len(n.encode("utf-8")) <= BLENDER_NAME_BYTES for n in names)
    assert len(set(names)) == len(names)
    assert {spec["renamed"][n] for n in names if n in spec["renamed"]} >= {f"{long}A", f"{long}B"}
    parents = {b["parent"] for b in spec["bones"]} - {None}
    assert parents <= set(names)  # every reference renamed too
    assert set(spec["pose"]["rotations"]) <= set(names)
    assert any("63-byte" in w for w in spec["warnings"])


@pytest.mark.blender
def test_a_blend_export_of_long_bone_names_works(tmp_path):
    from ikpose.jobs.blender.runner import find_blender

    if find_blender(None) is None:
        pytest.skip("no Blender on PATH")
    src = tmp_path / "long.bvh"
    long = "L" * 70
    src.write_text(bvh_text(4).replace("JOINT j1\n", f"JOINT {long}A\n").replace("JOINT j2\n", f"JOINT {long}B\n"))
    rc, out, err = run_cli(["export", str(src), "--out", str(tmp_path / "long.blend")])
    assert rc == 0, err[-1500:]
    assert (tmp_path / "long.blend").is_file() and "renamed" in out


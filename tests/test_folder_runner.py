"""The folder runner: ``ikpose clean|export|fk DIR --out DIR2``, resumable, bad files
reported in their row, the summary, and a Dask cluster giving the local run's bytes."""

from __future__ import annotations

import csv
import json
import shutil

import numpy as np
import pytest

from conftest import need_library, need_mocap
from ikpose.cli.main import main
from ikpose.jobs.folder import SUMMARY, plan, run_folder

CLIPS = ("16_35.amc", "16_45.amc")  # two short CMU clips (162 and 135 frames)


@pytest.fixture
def folder(tmp_path):
    """A folder of clips as users have them: two CMU trials beside their subject's ASF, a BVH,
    a broken AMC and an AMC whose skeleton is missing."""
    src = tmp_path / "in"
    src.mkdir()
    for name in ("16.asf",) + CLIPS:
        shutil.copy(need_library(name), src / name)
    shutil.copy(need_mocap("bvh/imusim_16_15.bvh"), src / "imusim_16_15.bvh")
    (src / "16_98.amc").write_text(":FULLY-SPECIFIED\n:DEGREES\n1\nroot 0 0 0 0 0 zero\n")
    shutil.copy(need_library("16_45.amc"), src / "77_01.amc")  # subject 77: no 77.asf here
    return src


def rows_of(path) -> dict:
    with open(path / SUMMARY, newline="") as f:
        return {r["file"]: r for r in csv.DictReader(f)}


def test_plan_pairs_each_amc_with_its_subjects_skeleton(folder):
    items = {i.name: i for i in plan("clean", folder, folder.parent / "out")}
    assert sorted(items) == ["16_35.amc", "16_45.amc", "16_98.amc", "77_01.amc", "imusim_16_15.bvh"]
    assert items["16_35.amc"].skeleton.endswith("16.asf") and items["imusim_16_15.bvh"].skeleton is None
    assert "77.asf" in items["77_01.amc"].problem  # never a neighbour's skeleton
    assert plan("fk", folder, folder.parent / "o")[0].output.endswith("16_35.npz")


def test_clean_folder_reports_bad_files_and_resumes(folder, tmp_path):
    out = tmp_path / "out"
    res = run_folder("clean", folder, out, workers=2, progress=False)
    rows = {r["file"]: r for r in res.rows}
    assert [r["file"] for r in res.rows] == sorted(rows)
    for name in CLIPS + ("imusim_16_15.bvh",):
        assert rows[name]["status"] == "ok" and (out / rows[name]["output"]).is_file(), rows[name]
        assert rows[name]["frames"] > 100 and rows[name]["contacts"] > 0
        assert rows[name]["sliding_after_mm"] < 0.2 * rows[name]["sliding_before_mm"]
    bad = rows["16_98.amc"]
    assert bad["status"] == "error" and "16_98.amc:4" in bad["error"] and not (out / "16_98.amc").exists()
    assert rows["77_01.amc"]["status"] == "error" and "77.asf" in rows["77_01.amc"]["error"]
    table = rows_of(out)
    assert table["16_98.amc"]["status"] == "error" and table["16_35.amc"]["frames"] == "162"
    assert not list(out.glob(".*tmp*"))  # atomic writes leave no temporaries

    # run again: the finished clips are skipped (their rows kept), the bad ones tried again
    stamps = {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.name != SUMMARY}
    again = run_folder("clean", folder, out, workers=2, progress=False)
    rows2 = {r["file"]: r for r in again.rows}
    assert {n for n, r in rows2.items() if r["status"] == "skipped"} == set(CLIPS) | {"imusim_16_15.bvh"}
    assert rows2["16_35.amc"]["frames"] == 162 and rows2["16_35.amc"]["sliding_before_mm"] == \
        rows["16_35.amc"]["sliding_before_mm"]
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.name != SUMMARY} == stamps

    # an output removed (an interrupted run) is done again, the same bytes
    first = (out / "16_45.amc").read_bytes()
    (out / "16_45.amc").unlink()
    third = run_folder("clean", folder, out, workers=1, progress=False)
    assert {r["file"]: r["status"] for r in third.rows}["16_45.amc"] == "ok"
    assert (out / "16_45.amc").read_bytes() == first


def test_export_and_fk_folders_from_the_command_line(folder, tmp_path, capsys):
    bvh, npz = tmp_path / "bvh", tmp_path / "npz"
    assert main(["export", str(folder), "--out", str(bvh), "--workers", "2", "--no-progress", "--json"]) == 1
    summary = json.loads(capsys.readouterr().out)
    assert (summary["ok"], summary["error"]) == (3, 2) and (bvh / "16_35.bvh").is_file()
    assert main(["fk", str(folder), "--out", str(npz), "--no-progress"]) == 1
    line = capsys.readouterr().out
    assert "3 done" in line and "failed: 16_98.amc" in line
    from ikpose.core.fk import forward_kinematics
    from ikpose.formats.loading import load_motion, load_skeleton

    skel = load_skeleton(folder / "16.asf")
    motion = load_motion(folder / "16_35.amc", skel)
    with np.load(npz / "16_35.npz") as d:
        fk = forward_kinematics(skel, motion.poses)
        order = list(skel.file_order)
        assert np.array_equal(d["ends"], np.asarray(fk.ends)[:, order])
        assert list(d["bones"]) == [skel.names[b] for b in order] and d["frames"][0] == 1
    # the BVH export reads back as the same motion
    back = load_motion(bvh / "16_35.bvh", load_skeleton(bvh / "16_35.bvh"))
    assert len(back) == len(motion)


def test_clean_one_clip_from_the_command_line(tmp_path, capsys):
    amc = need_mocap("cmu/16_15.amc")
    out = tmp_path / "clean.amc"
    assert main(["clean", str(amc), "--out", str(out), "--json"]) == 0
    s = json.loads(capsys.readouterr().out)
    assert s["frames"] == 471 and s["contacts"] > 8 and s["sliding_after_mm"] < 0.2 * s["sliding_before_mm"]
    assert s["largest_other_change_deg"] < 1e-6 and s["limit_violations"] == 0
    assert main(["clean", str(amc), "--dry-run"]) == 0
    assert "contacts" in capsys.readouterr().out
    anim = tmp_path / "clean.json"
    assert main(["clean", str(amc), "--out", str(anim)]) == 0
    from ikpose.anim import load_animation

    a = load_animation(anim)
    assert len(a.constraints) == s["contacts"] and all(c.kind.value == "plant" and c.target for c in a.constraints)
    assert a.base is not None and len(a.base) == 471


@pytest.mark.parametrize("argv,needle", [
    (["clean", "nope.amc", "--out", "x.amc"], "no such file"),
    (["clean", "{amc}"], "--out"),
    (["clean", "{amc}", "--out", "{tmp}/x.txt"], ".amc, .bvh or .json"),
    (["clean", "{amc}", "--out", "{tmp}/x.amc", "--fps", "-3"], "--fps"),
    (["clean", "{tmp}", "--out", "{tmp}"], "another folder"),
])
def test_clean_bad_arguments_exit_2_with_one_line(argv, needle, tmp_path, capsys):
    amc = need_mocap("cmu/16_15.amc")
    args = [a.format(amc=amc, tmp=tmp_path) for a in argv]
    assert main(args) == 2
    err = capsys.readouterr().err.strip()
    assert needle in err and "\n" not in err and "Traceback" not in err


def test_a_dask_cluster_gives_the_local_run_byte_for_byte(folder, tmp_path):
    distributed = pytest.importorskip("distributed", reason="the cluster extra (pip install ikpose[cluster])")
    local, remote = tmp_path / "local", tmp_path / "dask"
    run_folder("clean", folder, local, workers=2, progress=False)
    run_folder("fk", folder, local / "fk", workers=2, progress=False)
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as cl:
        res = run_folder("clean", folder, remote, scheduler=cl.scheduler_address, progress=False)
        run_folder("fk", folder, remote / "fk", scheduler=cl.scheduler_address, progress=False)
    assert res.where.startswith("dask tcp://")
    a = sorted(p.relative_to(local) for p in local.rglob("*") if p.is_file())
    b = sorted(p.relative_to(remote) for p in remote.rglob("*") if p.is_file())
    assert a == b and len(a) == 2 * 4  # 3 outputs + the summary, for clean and for fk
    for rel in a:
        if rel.name == SUMMARY:
            ra, rb = rows_of(local / rel.parent), rows_of(remote / rel.parent)
            for r in list(ra.values()) + list(rb.values()):
                r.pop("time_s")  # the only column that may differ: wall time
            assert ra == rb
        else:
            assert (local / rel).read_bytes() == (remote / rel).read_bytes(), rel

"""``ikpose bake / info / render ANIM.json``: the JSON contract, AMC and BVH read back by
``ikpose fk`` equal to the bake, Blender's import of the baked BVH, one-line errors."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import gl_error, need_mocap
from ikpose.anim import Animation, Constraint, Key, bake, load_animation, save_animation
from ikpose.cli.main import main
from ikpose.core.fk import forward_kinematics
from ikpose.formats.loading import load_motion, load_skeleton


@pytest.fixture(scope="module")
def anim_file(tmp_path_factory):
    """A layered edit of 16_15 (a key lowering the hips at frame 200) with both feet planted once."""
    asf, amc = need_mocap("cmu/16.asf"), need_mocap("cmu/16_15.amc")
    skel = load_skeleton(asf)
    motion = load_motion(amc, skel)
    q = np.concatenate([motion.poses.dofs[199], motion.poses.root_translation[199]])
    q[skel.dof_slice(skel.index("rhumerus")).start] += 0.4
    anim = Animation(skel, 120.0, 1, len(motion), base=motion, keys=(Key(200, q, blend=20),),
                     constraints=(Constraint("plant", "lfoot", (10, 45), blend=8),
                                  Constraint("plant", "rfoot", (90, 112), blend=8)),
                     skeleton_path=str(asf), base_path=str(amc))
    path = tmp_path_factory.mktemp("anim") / "edit.json"
    save_animation(path, anim)
    return path


def fk_json(capsys, *args) -> dict:
    capsys.readouterr()
    assert main(["fk", *map(str, args), "--all-frames", "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_bake_prints_the_contract_and_writes_amc_and_bvh_that_fk_reads_back_equal(anim_file, tmp_path, capsys):
    anim = load_animation(anim_file)
    baked = bake(anim)
    skel = anim.skeleton
    fk = forward_kinematics(skel, baked.poses)
    order = list(skel.file_order)
    for suffix in ("amc", "bvh"):
        out = tmp_path / f"baked.{suffix}"
        capsys.readouterr()
        assert main(["bake", str(anim_file), "--out", str(out), "--json"]) == 0
        summary = json.loads(capsys.readouterr().out)
        assert set(summary) == {"frames", "fps", "time_ms", "constraints"}
        assert summary["frames"] == anim.n_frames and summary["fps"] == 120.0 and summary["time_ms"] > 0
        assert [c["bone"] for c in summary["constraints"]] == ["lfoot", "rfoot"]
        for c in summary["constraints"]:
            assert set(c) == {"bone", "kind", "frames", "max_slip"} and c["kind"] == "plant"
            assert 0 <= c["max_slip"] <= 1e-4 * skel.height
        got = fk_json(capsys, anim.skeleton_path, "--amc", out) if suffix == "amc" else fk_json(capsys, out)
        assert len(got["frames"]) == anim.n_frames
        col = {n: i for i, n in enumerate(got["bones"])}
        ends = np.array([f["end"] for f in got["frames"]])
        names = [skel.names[b] for b in order]
        mine = np.asarray(fk.ends)[:, order]
        theirs = ends[:, [col[n] for n in names]]
        assert np.max(np.abs(theirs - mine)) <= 1e-9 * skel.height, suffix
        if suffix == "amc":
            assert [f["frame"] for f in got["frames"]] == list(range(1, anim.n_frames + 1))


def test_bake_summary_line_and_info(anim_file, tmp_path, capsys):
    assert main(["bake", str(anim_file), "--out", str(tmp_path / "x.amc")]) == 0
    line = capsys.readouterr().out.strip()
    assert "\n" not in line and "471 frames" in line and "2 constraints" in line
    assert main(["info", str(anim_file), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["frames"] == [1, 471] and info["keys"][0]["frame"] == 200 and len(info["constraints"]) == 2
    assert main(["info", str(anim_file)]) == 0
    assert "plant lfoot: frames 10..45, blend 8" in capsys.readouterr().out


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["keys"][0].update(frame=900), "keys[0].frame: 900 is outside the range 1..471"),
    (lambda d: d["constraints"][1].update(bone="lfoot", frames=[40, 60]), "overlaps constraints[0] on lfoot"),
    (lambda d: d["constraints"][0].update(bone="lfood"), "constraints[0].bone: unknown bone 'lfood'"),
])
def test_bad_files_exit_2_with_one_line(anim_file, tmp_path, capsys, edit, message):
    d = json.loads(anim_file.read_text())
    edit(d)
    bad = anim_file.parent / "bad.json"
    bad.write_text(json.dumps(d))
    capsys.readouterr()
    assert main(["bake", str(bad), "--out", str(tmp_path / "x.bvh")]) == 2
    err = capsys.readouterr().err.strip()
    assert message in err and "\n" not in err and "Traceback" not in err
    assert not (tmp_path / "x.bvh").exists()


def test_bake_refuses_another_suffix(anim_file, tmp_path, capsys):
    assert main(["bake", str(anim_file), "--out", str(tmp_path / "x.txt")]) == 2
    assert "--out must end in .amc or .bvh" in capsys.readouterr().err


def test_render_plays_the_animation_at_its_fps_frame_by_frame(tmp_path, capsys):
    if gl_error():
        pytest.skip(gl_error())
    from pathlib import Path

    walk = Path(__file__).resolve().parents[1] / "docs" / "animation" / "walk.json"
    out = tmp_path / "frames"
    out.mkdir()
    assert main(["render", str(walk), "--out", str(out) + "/", "--size", "160x120", "--quiet"]) == 0
    line = capsys.readouterr().out
    assert "41 frames" in line and "at 30 fps" in line
    assert len(list(out.glob("*.png"))) == 41


@pytest.mark.blender
def test_blender_imports_the_baked_bvh_with_the_same_frames(anim_file, tmp_path):
    from ikpose.formats.bvh_export import bvh_joint_points
    from ikpose.formats.bvh_parse import read_bvh
    from ikpose.jobs.blender.bvh_check import blender_joint_positions, compare_with_ikpose
    from ikpose.jobs.blender.runner import find_blender

    exe = find_blender()
    if exe is None:
        pytest.fail("Blender not found (scripts/setup.sh installs it; or set IKPOSE_BLENDER)", pytrace=False)
    out = tmp_path / "baked.bvh"
    assert main(["bake", str(anim_file), "--out", str(out)]) == 0
    anim = load_animation(anim_file)
    baked = bake(anim)
    res = blender_joint_positions([(out, read_bvh(out).n_frames)], blender=exe)
    check = compare_with_ikpose(anim.skeleton, baked.poses, read_bvh(out), bvh_joint_points(anim.skeleton),
                                res["files"][0], path=str(out))
    assert check.frames == anim.n_frames
    assert check.relative <= 1e-4, check

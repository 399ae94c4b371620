"""``ikpose render`` / ``ikpose screenshot`` as a user runs them (subprocesses)."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from conftest import gl_error
from ikpose.cli.main import main

ROOT = Path(__file__).resolve().parents[1]
pytest.importorskip("moderngl")


pytestmark = pytest.mark.skipif(gl_error() is not None, reason=str(gl_error()))


def ikpose(*args, **kw):
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src") + os.pathsep + os.environ.get("PYTHONPATH", ""))
    return subprocess.run([sys.executable, "-m", "ikpose", *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=120, **kw)


def decode(path):
    import imageio.v2 as imageio

    with imageio.get_reader(str(path)) as r:
        return [np.asarray(f) for f in r]


def test_render_compare_mp4(tmp_path, default_asf):
    out = tmp_path / "cmp.mp4"
    r = ikpose(
        "render",
        default_asf,
        "--effector",
        "lhand",
        "--target",
        12,
        17,
        5,
        "--compare",
        "ccd,jacobian-numeric,dls",
        "--chain",
        4,
        "--max-iterations",
        20,
        "--iterations-per-frame",
        2,
        "--hold",
        0.5,
        "--fps",
        20,
        "--size",
        "480x200",
        "--out",
        out,
    )
    assert r.returncode == 0, r.stderr
    assert "render: " in r.stderr and "100%" in r.stderr  # the progress bar
    assert "wrote" in r.stdout
    frames = decode(out)
    # 1 start frame + at most 20 iterations / 2 per frame + 10 hold frames
    assert 12 <= len(frames) <= 21 and frames[0].shape == (200, 480, 3)
    n = int(r.stdout.split(": ")[1].split(" frames")[0])
    assert n == len(frames)


def test_render_png_sequence_and_jacobian_flag(tmp_path, default_asf):
    out = tmp_path / "seq"
    r = ikpose(
        "render",
        default_asf,
        "--effector",
        "rfoot",
        "--target",
        -3,
        3,
        4,
        "--solver",
        "jacobian",
        "--jacobian",
        "numeric",
        "--chain",
        3,
        "--hold",
        0,
        "--size",
        "96x64",
        "--quiet",
        "--out",
        str(out) + "/",
    )
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""  # --quiet: no progress bar
    assert len(list(out.glob("frame_*.png"))) >= 2


def test_play_motion(tmp_path, default_asf):
    from ikpose.core.skeleton import Pose
    from ikpose.formats.amc import save_amc
    from ikpose.formats.loading import load_skeleton

    skel = load_skeleton(default_asf)
    F = 25
    dofs = np.zeros((F, skel.n_dofs))
    dofs[:, skel.dof_slice("ltibia").start] = np.linspace(0, 1.5, F)
    root = np.tile(skel.rest_pose().root_translation, (F, 1))
    amc = tmp_path / "m.amc"
    save_amc(amc, skel, Pose(root, dofs))
    out = tmp_path / "m.gif"
    r = ikpose("render", default_asf, "--amc", amc, "--motion-fps", 60, "--fps", 20, "--size", "80x60", "--out", out)
    assert r.returncode == 0, r.stderr
    from PIL import Image

    with Image.open(out) as im:
        assert im.n_frames == 9 and im.size == (80, 60)  # 24 / 60 s at 20 fps -> frames 0..8


def test_screenshot_solved_pose(tmp_path, default_asf):
    out = tmp_path / "s.png"
    r = ikpose("screenshot", default_asf, "--effector", "lhand", "--target", 12, 17, 5, "--chain", 4,
               "--size", "200x150", "--out", out)
    assert r.returncode == 0, r.stderr
    from PIL import Image

    with Image.open(out) as im:
        assert im.size == (200, 150)
        img = np.asarray(im.convert("RGB"))
    assert img.std() > 5  # not blank


@pytest.mark.parametrize("argv, message", [
    (["--effector", "lhand", "--target", "1", "2", "3", "--compare", "ccd,nope"], "unknown solver"),
    (["--effector", "lhand", "--target", "1", "2", "3", "--solver", "spline-ik"], "unknown solver"),
    (["--effector", "lhand"], "go together"),
    (["--effector", "nohand", "--target", "1", "2", "3"], "unknown bone"),
    (["--effector", "lhand", "--target", "1", "2", "3", "--size", "big"], "--size"),
    (["--effector", "lhand", "--target", "1", "2", "3", "--size", "4x4"], "--size"),
    (["--effector", "lhand", "--target", "1", "2", "3", "--iterations-per-frame", "0"], "iterations-per-frame"),
    (["--effector", "lhand", "--target", "1", "2", "3", "--hold", "-1"], "--hold"),
    (["--effector", "lhand", "--target", "1", "2", "3", "--fps", "0"], "--fps"),
    (["--effector", "lhand", "--target", "1", "2", "3", "--compare", "dls,dls"], "twice"),
    (["--effector", "lhand", "--target", "nan", "2", "3"], "finite"),
    ([], "--amc"),
    (["--compare", "ccd,dls"], "--effector"),
    (["--effector", "lhand", "--target", "1", "2", "3", "--amc", "missing.amc"], "missing.amc"),
])
def test_bad_arguments_exit_2(tmp_path, default_asf, capsys, argv, message):
    out = tmp_path / "x.mp4"
    assert main(["render", str(default_asf), *argv, "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not out.exists()


def test_bad_output_paths_exit_2(tmp_path, default_asf, capsys):
    base = ["render", str(default_asf), "--effector", "lhand", "--target", "1", "2", "3"]
    assert main(base + ["--out", str(tmp_path / "x.avi")]) == 2
    assert "suffix" in capsys.readouterr().err
    assert main(base + ["--out", str(tmp_path / "nodir" / "x.mp4")]) == 2
    assert "does not exist" in capsys.readouterr().err
    assert main(["screenshot", str(default_asf), "--out", str(tmp_path / "x.jpg")]) == 2
    assert ".png" in capsys.readouterr().err
    assert main(["screenshot", str(default_asf), "--effector", "lhand", "--target", "1", "2", "3",
                 "--out", str(tmp_path / "no" / "x.png")]) == 2


def test_sigint_mid_render_leaves_a_file_that_decodes(tmp_path, default_asf):
    out = tmp_path / "cut.mp4"
    env = dict(os.environ, PYTHONPATH=str(ROOT / "src"))
    # a long clip: a CCD chase of an unreachable target, then an hour of hold (never finishes in time)
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "ikpose",
            "render",
            str(default_asf),
            "--effector",
            "lhand",
            "--target",
            "40",
            "40",
            "40",
            "--solver",
            "ccd",
            "--max-iterations",
            "400",
            "--hold",
            "3600",
            "--size",
            "160x120",
            "--out",
            str(out),
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=env,
    )
    try:
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and not list(tmp_path.glob("cut.partial-*.mp4")):
            time.sleep(0.05)
        time.sleep(1.0)  # some frames in
        assert proc.poll() is None, "render finished before it could be interrupted"
        proc.send_signal(signal.SIGINT)
        stdout, stderr = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130, stderr
    assert "interrupted" in stderr and "Traceback" not in stderr
    frames = decode(out)
    assert 5 <= len(frames) < 1 + 400 + 3600 * 30 and frames[0].shape == (120, 160, 3)
    assert not list(tmp_path.glob("*.partial-*"))

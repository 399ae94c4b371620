"""Writing: never replace what is not a regular file (a device, a fifo, a folder), no
traceback and no litter on a full disk or in a read-only folder, SIGTERM finishes a render,
stale partial files of ours are swept, the GUI carries on when its state file cannot be
written. Full disks are a filled 64 KiB tmpfs where the tests may mount (root), else a zero
file-size limit (see ``conftest.FullDisk``); read-only folders a read-only bind mount for root."""

from __future__ import annotations

import os
import signal
import stat
import subprocess
import sys
import time

import numpy as np
import pytest
from PIL import Image

from conftest import SRC, need_gl, need_mocap
from ikpose.errors import RecordError, WriteError
from ikpose.formats.textio import STALE_SECONDS, atomic_write_bytes, atomic_write_text


def ikpose(*args, **kw) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(SRC))
    return subprocess.run([sys.executable, "-m", "ikpose", *map(str, args)], capture_output=True, text=True,
                          env=env, timeout=kw.pop("timeout", 180), **kw)


def one_line_error(r: subprocess.CompletedProcess, *needles: str) -> str:
    assert r.returncode == 2, (r.returncode, r.stderr[-2000:])
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in r.stderr, r.stderr
    for n in needles:
        assert n in lines[0], lines[0]
    return lines[0]


@pytest.fixture
def fifo(tmp_path):
    p = tmp_path / "pipe.amc"
    os.mkfifo(p)
    return p


def still_fifo(p) -> bool:
    return stat.S_ISFIFO(os.lstat(p).st_mode)


# -- item 6: never replace what is not a regular file -----------------------------------------
def test_the_atomic_writer_refuses_a_fifo_a_folder_and_a_symlink_to_a_fifo(tmp_path, fifo):
    with pytest.raises(WriteError, match="a fifo"):
        atomic_write_text(fifo, "x")
    assert still_fifo(fifo)
    link = tmp_path / "link.amc"
    link.symlink_to(fifo)
    with pytest.raises(WriteError, match="not a regular file"):
        atomic_write_bytes(link, b"x")
    assert link.is_symlink() and still_fifo(fifo)
    folder = tmp_path / "d.amc"
    folder.mkdir()
    with pytest.raises(WriteError, match="a directory"):
        atomic_write_text(folder, "x")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["d.amc", "link.amc", "pipe.amc"]  # no temporary left


def test_the_atomic_writer_refuses_a_device_node(tmp_path):
    dev = tmp_path / "null"
    try:
        os.mknod(dev, stat.S_IFCHR | 0o666, os.makedev(1, 3))  # a /dev/null of our own, never the real one
    except PermissionError:
        pytest.skip("mknod of a character device needs root")
    with pytest.raises(WriteError, match="a character device"):
        atomic_write_text(dev, "x")
    assert stat.S_ISCHR(os.lstat(dev).st_mode)


def test_a_symlink_to_a_regular_file_is_written_through(tmp_path):
    real = tmp_path / "real.json"
    real.write_text("old")
    link = tmp_path / "link.json"
    link.symlink_to(real)
    atomic_write_text(link, "new")
    assert link.is_symlink() and real.read_text() == "new"


def test_every_writer_refuses_a_fifo(tmp_path, fifo, default_asf):
    from ikpose.app import commands as C
    from ikpose.app.files import save_pose
    from ikpose.app.statefile import write_state
    from ikpose.formats.loading import load_skeleton
    from ikpose.video.recorder import open_recorder

    r = ikpose("solve", default_asf, "--effector", "lhand", "--target", 5, 20, 5, "--out", fifo)
    one_line_error(r, str(fifo), "not a regular file")
    skel = load_skeleton(default_asf)
    st = C.new_state(skel, window=(640, 480))
    with pytest.raises(WriteError, match="not a regular file"):
        save_pose(st, fifo)  # the GUI's Save
    with pytest.raises(WriteError):
        write_state(fifo, st)  # --state-out
    for suffix in (".gif", ".mp4"):
        target = tmp_path / f"v{suffix}"
        os.mkfifo(target)
        with pytest.raises(RecordError, match="not a regular file"):
            open_recorder(target, fps=10)
        assert still_fifo(target)
        link = tmp_path / f"l{suffix}"
        link.symlink_to(target)
        with pytest.raises(RecordError):
            open_recorder(link, fps=10)
    assert still_fifo(fifo)


def test_compare_refuses_a_fifo_among_its_outputs(tmp_path):
    out = tmp_path / "rep"
    out.mkdir()
    os.mkfifo(out / "results.json")
    r = ikpose("compare", "--targets", 2, "--drag-steps", 2, "--solvers", "dls", "--no-pictures", "--quiet",
               "--out", out)
    one_line_error(r, "results.json", "not a regular file")
    assert still_fifo(out / "results.json")


# -- item 4: a read-only folder --------------------------------------------------------------
def test_screenshot_into_a_read_only_folder_is_one_line(readonly_dir, default_asf):
    need_gl()
    r = ikpose("screenshot", default_asf, "--size", "64x48", "--out", readonly_dir / "s.png")
    one_line_error(r, "s.png")
    assert list(readonly_dir.iterdir()) == []


# -- items 5, 13: a full disk leaves no traceback and no litter -----------------------------------
def test_compare_on_a_full_disk_is_one_line_and_leaves_no_empty_files(full_disk):
    r = full_disk.run([sys.executable, "-m", "ikpose", "compare", "--targets", 2, "--drag-steps", 2, "--solvers",
                       "dls", "--no-pictures", "--quiet", "--out", full_disk.dir / "rep"])
    one_line_error(r, "cannot write")
    rep = full_disk.dir / "rep"
    assert not rep.exists() or list(rep.iterdir()) == [], full_disk.mode


@pytest.mark.parametrize("out", ["v.gif", "seq/"])
def test_a_render_on_a_full_disk_leaves_no_partial_files(full_disk, default_asf, out):
    need_gl()
    r = full_disk.run([sys.executable, "-m", "ikpose", "render", default_asf, "--effector", "lhand", "--target", 5,
                       20, 5, "--size", "64x48", "--hold", 0, "--quiet", "--out", str(full_disk.dir / out)])
    one_line_error(r, "v.gif" if out.endswith(".gif") else "seq")
    left = [f for f in full_disk.files() if f != "seq"]
    if (full_disk.dir / "seq").is_dir():
        left += os.listdir(full_disk.dir / "seq")
    assert left == [], (left, full_disk.mode)


def test_the_atomic_writer_on_a_full_disk_leaves_the_old_file_and_no_temporary(full_disk):
    if not full_disk.mounted:
        pytest.skip("needs the tmpfs (in-process writes): " + full_disk.mode)
    full_disk.free()
    (full_disk.dir / "big").write_bytes(b"\0" * 40_000)  # most of the 64 KiB
    target = full_disk.dir / "state.json"
    atomic_write_text(target, "old")
    with pytest.raises(WriteError, match="No space left"):
        atomic_write_bytes(target, b"x" * 60_000)
    assert target.read_text() == "old" and full_disk.files() == ["big", "state.json"]


# -- item 13: SIGTERM finishes a render; stale partials are swept ---------------------------
def test_sigterm_during_a_gif_render_finishes_a_valid_file(tmp_path):
    """A motion played to GIF (535 frames that all differ, about 5 s): SIGTERM part-way."""
    need_gl()
    m = need_mocap()
    out = tmp_path / "v.gif"
    env = dict(os.environ, PYTHONPATH=str(SRC))
    cmd = [
        sys.executable,
        "-m",
        "ikpose",
        "render",
        m / "other/blade_trial1.asf",
        "--amc",
        m / "other/blade_trial1.amc",
        "--fps",
        50,
        "--size",
        "160x120",
        "--out",
        out,
    ]
    proc = subprocess.Popen([str(c) for c in cmd],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 60
        while not any(".partial-" in p.name and p.stat().st_size > 2000 for p in tmp_path.iterdir()):
            assert time.monotonic() < deadline and proc.poll() is None, proc.stderr.read()
            time.sleep(0.05)
        proc.send_signal(signal.SIGTERM)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    with Image.open(out) as im:  # the frames written before the signal (one, on a loaded machine), each whole
        assert 1 <= im.n_frames < 535
        for k in range(im.n_frames):
            im.seek(k)
            im.load()
    assert out.read_bytes().endswith(b";")
    assert [p.name for p in tmp_path.iterdir()] == ["v.gif"]


def test_stale_partials_of_the_same_output_are_swept_and_nothing_else(tmp_path):
    from ikpose.video.recorder import open_recorder

    old = time.time() - STALE_SECONDS - 5
    names = {"stale": "v.partial-abcd_123.gif", "fresh": "v.partial-zzzz9999.gif", "other": "w.partial-abcd1234.gif",
             "mine": "v.partial-notours.gif.bak", "link": "v.partial-link0000.gif"}
    for key, name in names.items():
        if key == "link":
            (tmp_path / name).symlink_to(tmp_path / names["other"])
        else:
            (tmp_path / name).write_bytes(b"GIF89a")
        if key != "fresh":
            os.utime(tmp_path / name, (old, old), follow_symlinks=False)
    rec = open_recorder(tmp_path / "v.gif", fps=10)
    rec.write(np.zeros((16, 16, 3), np.uint8))
    rec.close()
    left = sorted(p.name for p in tmp_path.iterdir())
    assert left == sorted(["v.gif"] + [n for k, n in names.items() if k != "stale"])
    # the atomic writer sweeps its own temporaries the same way
    tmp = tmp_path / ".pose.amc.abcd1234.tmp"
    tmp.write_text("half")
    os.utime(tmp, (old, old))
    atomic_write_text(tmp_path / "pose.amc", "x")
    assert not tmp.exists() and (tmp_path / "pose.amc").read_text() == "x"


# -- item 12: the GUI carries on when its state file cannot be written -----------------------------
def test_the_gui_reports_a_failing_state_file_and_keeps_running(full_disk):
    code = """
import sys
from ikpose.app import commands as C
from ikpose.app.gui.main import App, AppOptions
from ikpose.formats.loading import load_skeleton
from ikpose.formats.resources import default_skeleton_path
skel = load_skeleton(default_skeleton_path())
state = C.new_state(skel, window=(320, 240))
def hook(app, frame):
    if frame == 30:
        print("ERRORS", sum("state file" in m.text for m in app.state.messages), flush=True)
        C.set_target(app.state, "lhand", C.end_position(app.state, "lhand") + 1.0)
app = App(state, AppOptions(size=(320, 240), headless=True, frames=40, msaa=0, script=hook,
                            state_out=sys.argv[1]))
C.frame_all(state)
rc = app.run()
print("FRAMES", app.frame_count, "ERRORS", sum("state file" in m.text for m in state.messages))
raise SystemExit(rc)
"""
    r = full_disk.run([sys.executable, "-c", code, full_disk.dir / "state.json"])
    assert r.returncode == 0, r.stderr[-2000:]
    lines = [line.split() for line in r.stdout.splitlines()]
    assert ["ERRORS", "1"] in lines  # reported once, not every frame
    assert ["FRAMES", "40", "ERRORS", "1"] in lines  # it ran every frame
    assert "warning: state file: cannot write" in r.stderr and "Traceback" not in r.stderr
    assert full_disk.files() == []

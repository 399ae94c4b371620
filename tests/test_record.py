"""Tests for ikpose.video (recorder and sinks): decode what was written and check count, size, timing and content."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import imageio_ffmpeg
import numpy as np
import pytest
from PIL import Image, ImageSequence

from ikpose.errors import IkposeError, RecordError
from ikpose.video.recorder import FixedStepClock, Format, frame_times, open_recorder

SRC = str(Path(__file__).resolve().parents[1] / "src")
W, H = 160, 120
BG = (40, 40, 40)
RED = (230, 30, 30)
SQ = 20


def square_x(k: int, width: int = W) -> int:
    return 10 + (6 * k) % (width - SQ - 20)


def frame(k: int, width: int = W, height: int = H) -> np.ndarray:
    f = np.empty((height, width, 3), np.uint8)
    f[:] = BG
    x = square_x(k, width)
    f[40 : 40 + SQ, x : x + SQ] = RED
    return f


def decode_mp4(path) -> tuple[dict, list[np.ndarray]]:
    gen = imageio_ffmpeg.read_frames(str(path))
    meta = next(gen)
    w, h = meta["size"]
    frames = [np.frombuffer(b, np.uint8).reshape(h, w, 3) for b in gen]
    return meta, frames


def mp4_frame_count(path) -> int:
    return len(decode_mp4(path)[1])


def assert_square_at(img: np.ndarray, k: int, tol: float = 40) -> None:
    x = square_x(k)
    inner = img[44 : 36 + SQ, x + 4 : x + SQ - 4].reshape(-1, 3).mean(0)
    assert np.abs(inner - RED).max() < tol, (k, inner)
    far = img[80:110, 5:150].reshape(-1, 3).mean(0)  # below the square's row: background
    assert np.abs(far - BG).max() < tol, (k, far)


def no_partials(directory: Path) -> bool:
    return not [p for p in directory.iterdir() if ".partial" in p.name]


# ----------------------------------------------------------------------- clock


def test_frame_times_and_clock():
    np.testing.assert_allclose(frame_times(4, 20), [0.0, 0.05, 0.1, 0.15])
    clock = FixedStepClock(30)
    ts = [clock.tick() for _ in range(301)]
    assert ts[0] == 0.0 and ts[300] == 10.0  # k/fps exactly, no drift
    assert clock.frame == 301 and clock.dt == pytest.approx(1 / 30)
    with pytest.raises(RecordError):
        FixedStepClock(0)


# ------------------------------------------------------------------------- mp4


def test_mp4_roundtrip(tmp_path):
    out = tmp_path / "clip.mp4"
    n, fps = 24, 12
    with open_recorder(out, fps=fps, queue_frames=2) as rec:  # tiny queue: write blocks, never drops
        assert rec.format is Format.MP4
        for k in range(n):
            rec.write(frame(k))
        assert rec.seconds == pytest.approx(n / fps)
    assert rec.frames_written == n and rec.frames_queued == 0 and rec.error is None
    meta, frames = decode_mp4(out)
    assert meta["size"] == (W, H)
    assert meta["fps"] == pytest.approx(fps)
    assert meta["duration"] == pytest.approx(n / fps, abs=0.02)
    assert len(frames) == n
    for k in (0, 7, 23):
        assert_square_at(frames[k], k)
    assert no_partials(tmp_path)


def test_mp4_odd_size_is_padded(tmp_path):
    out = tmp_path / "odd.mp4"
    with open_recorder(out, fps=10) as rec:
        for k in range(5):
            f = frame(k, 161, 121)
            f[:, -1] = (0, 200, 0)  # last column green: the pad column repeats it
            rec.write(f)
    assert rec.output_size == (162, 122)
    meta, frames = decode_mp4(out)
    assert meta["size"] == (162, 122) and len(frames) == 5
    right = frames[2][10:100, -2:].reshape(-1, 3).mean(0)
    assert right[1] > 150 and right[0] < 60
    assert_square_at(frames[2], 2)


def test_mp4_size_option_resizes(tmp_path):
    out = tmp_path / "small.mp4"
    with open_recorder(out, fps=10, size=(81, 61)) as rec:
        for k in range(3):
            rec.write(frame(k))
    meta, frames = decode_mp4(out)
    assert meta["size"] == (82, 62) and len(frames) == 3


def test_mp4_failure_keeps_existing_file(tmp_path, monkeypatch):
    import ikpose.video.sinks as sinks

    out = tmp_path / "keep.mp4"
    out.write_bytes(b"precious")
    with pytest.raises(RecordError, match="preset"):
        open_recorder(out, fps=10, preset="no-such-preset")
    real = sinks.Mp4Sink.command
    # An encoder option ffmpeg rejects: it exits as soon as it sees the first frame.
    monkeypatch.setattr(
        sinks.Mp4Sink,
        "command",
        lambda self, w, h: real(self, w, h)[:-3] + ["-x264opts", "bogus=1", "-f", "mp4", str(self.tmp)],
    )
    rec = open_recorder(out, fps=10)
    t0 = time.monotonic()
    with pytest.raises(RecordError, match="keep.mp4"):
        for k in range(200):
            rec.write(frame(k))
        rec.close()
    assert time.monotonic() - t0 < 10  # never a hang
    assert rec.error is not None and "keep.mp4" in rec.error
    rec.close()  # idempotent; the error was already raised
    with pytest.raises(RecordError):
        rec.write(frame(0))
    assert out.read_bytes() == b"precious"
    assert no_partials(tmp_path)


def test_no_frames_no_file(tmp_path):
    for name in ("empty.mp4", "empty.gif"):
        rec = open_recorder(tmp_path / name, fps=10)
        rec.close()
        assert not (tmp_path / name).exists()
    assert list(tmp_path.iterdir()) == []


def test_abort_keeps_valid_prefix(tmp_path):
    out = tmp_path / "abort.mp4"
    rec = open_recorder(out, fps=10)
    for k in range(10):
        rec.write(frame(k))
    while rec.frames_written < 10:
        time.sleep(0.01)
    rec.abort()
    rec.abort()
    n = mp4_frame_count(out)
    assert n == 10


# ------------------------------------------------------------------------- gif


def test_gif_roundtrip(tmp_path):
    out = tmp_path / "clip.gif"
    n, fps = 15, 30  # 3.33 cs per frame: delays 3/3/4 cs
    with open_recorder(out, fps=fps) as rec:
        for k in range(n):
            rec.write(frame(k))
        rec.write(frame(n - 1))  # an unchanged frame still counts
    n += 1
    with Image.open(out) as im:
        assert im.size == (W, H)
        assert im.n_frames == n
        assert im.info.get("loop") == 0
        durations, frames = [], []
        for fr in ImageSequence.Iterator(im):
            durations.append(fr.info["duration"])
            frames.append(np.asarray(fr.convert("RGB")))
    assert sum(durations) == pytest.approx(1000 * n / fps, abs=10)
    assert max(durations) - min(durations) <= 10
    for k in (0, 5, 14, 15):
        assert_square_at(frames[k], min(k, 14), tol=12)
    assert no_partials(tmp_path)


def test_gif_downscale(tmp_path):
    out = tmp_path / "small.gif"
    with open_recorder(out, fps=10, size=(80, 60)) as rec:
        for k in range(4):
            rec.write(frame(k))
    with Image.open(out) as im:
        assert im.size == (80, 60) and im.n_frames == 4


def test_gif_rejects_high_fps(tmp_path):
    with pytest.raises(RecordError, match="fps"):
        open_recorder(tmp_path / "fast.gif", fps=60)


# ------------------------------------------------------------------------- png


@pytest.mark.parametrize("spec", ["seq/", "seq", "existing"])
def test_png_sequence(tmp_path, spec):
    if spec == "existing":
        (tmp_path / "existing.d").mkdir()
        target = tmp_path / "existing.d"
    else:
        target = str(tmp_path / spec)
    with open_recorder(target, fps=10) as rec:
        assert rec.format is Format.PNG_SEQUENCE
        for k in range(3):
            rec.write(frame(k))
    d = Path(target)
    assert sorted(p.name for p in d.iterdir()) == ["frame_000000.png", "frame_000001.png", "frame_000002.png"]
    np.testing.assert_array_equal(np.asarray(Image.open(d / "frame_000001.png")), frame(1))
    with pytest.raises(RecordError, match="frame_"):
        open_recorder(target, fps=10)  # never mixes with an older sequence


# ---------------------------------------------------------------------- errors


def test_errors(tmp_path):
    with pytest.raises(RecordError, match="clip.avi"):
        open_recorder(tmp_path / "clip.avi", fps=10)
    with pytest.raises(RecordError, match="does not exist"):
        open_recorder(tmp_path / "missing" / "clip.mp4", fps=10)
    (tmp_path / "afile").write_text("x")
    for name in ("clip.mp4", "clip.gif", "seq/"):
        with pytest.raises(RecordError, match="afile"):
            open_recorder(str(tmp_path / "afile" / name), fps=10)
    with pytest.raises(RecordError):
        open_recorder(tmp_path / "x.mp4", fps=-1)
    assert issubclass(RecordError, IkposeError)

    rec = open_recorder(tmp_path / "v.mp4", fps=10)
    with pytest.raises(RecordError, match="uint8"):
        rec.write(frame(0).astype(np.float32))
    with pytest.raises(RecordError, match="shape"):
        rec.write(np.zeros((H, W, 4), np.uint8))
    with pytest.raises(RecordError, match="shape"):
        rec.write(np.zeros((H, W), np.uint8))
    rec.write(frame(0))
    with pytest.raises(RecordError, match="differs"):
        rec.write(frame(0, 100, 80))
    rec.write(frame(1)[::-1])  # non-contiguous views are fine
    rec.close()
    with pytest.raises(RecordError, match="closed"):
        rec.write(frame(2))
    assert mp4_frame_count(tmp_path / "v.mp4") == 2


# ---------------------------------------------------------------- interruption

RECORD_SCRIPT = textwrap.dedent(
    """
    import sys, time, numpy as np
    sys.path.insert(0, {src!r})
    from ikpose.video.recorder import open_recorder
    rec = open_recorder({out!r}, fps=20)
    try:
        for k in range(100000):
            f = np.full((120, 160, 3), 40, np.uint8)
            x = 10 + (6 * k) % 120
            f[40:60, x:x + 20] = (230, 30, 30)
            rec.write(f)
            if k == 30:
                print("recording", flush=True)
            time.sleep(0.005)
    finally:
        rec.close()
    """
)


def run_and_signal(tmp_path, name: str, sig: int) -> tuple[Path, subprocess.Popen]:
    out = tmp_path / name
    script = RECORD_SCRIPT.format(src=SRC, out=str(out))
    # Own process group, signalled as a whole: what a terminal's Ctrl+C does to the
    # foreground job (ffmpeg must not be in it).
    proc = subprocess.Popen(
        [sys.executable, "-c", script],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        start_new_session=True,
    )
    try:
        assert proc.stdout.readline().strip() == "recording", proc.stderr.read()
        time.sleep(0.2)
        os.killpg(proc.pid, sig)
        proc.wait(timeout=20)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    return out, proc


def test_sigint_leaves_valid_mp4(tmp_path):
    out, proc = run_and_signal(tmp_path, "int.mp4", signal.SIGINT)
    assert proc.returncode != 0  # KeyboardInterrupt propagated after close()
    assert "KeyboardInterrupt" in proc.stderr.read()
    assert mp4_frame_count(out) > 30
    assert no_partials(tmp_path)


def test_sigkill_leaves_valid_mp4(tmp_path):
    # The process dies without close(); ffmpeg (own session) sees end-of-input,
    # finishes the fragmented MP4 and the sh wrapper renames it onto the target.
    if os.name != "posix":
        pytest.skip("the rename-on-hard-kill wrapper is POSIX only")
    out, proc = run_and_signal(tmp_path, "kill.mp4", signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    deadline = time.monotonic() + 15
    while not out.exists() and time.monotonic() < deadline:
        time.sleep(0.05)
    assert out.exists()
    assert mp4_frame_count(out) > 20
    assert no_partials(tmp_path)


def test_sigint_leaves_valid_gif(tmp_path):
    out, proc = run_and_signal(tmp_path, "int.gif", signal.SIGINT)
    assert proc.returncode != 0
    with Image.open(out) as im:
        n = im.n_frames
        assert n > 30
        im.seek(n - 1)
        im.convert("RGB")
    assert out.read_bytes().endswith(b";")  # trailer written by close()
    assert no_partials(tmp_path)


def test_sigkill_gif_leaves_decodable_partial(tmp_path):
    # A hard kill cannot rename a GIF (no helper process): the temporary file stays
    # next to the target, without its trailer, and decodes up to its last frame.
    out, proc = run_and_signal(tmp_path, "kill.gif", signal.SIGKILL)
    assert not out.exists()
    (partial,) = [p for p in tmp_path.iterdir() if ".partial" in p.name]
    assert partial.name.startswith("kill.partial-") and partial.suffix == ".gif"
    with Image.open(partial) as im:
        assert im.n_frames > 30


def test_ffmpeg_dying_mid_recording(tmp_path):
    out = tmp_path / "dies.mp4"
    out.write_bytes(b"precious")
    rec = open_recorder(out, fps=10, queue_frames=4)
    for k in range(5):
        rec.write(frame(k))
    while rec.frames_written < 5:
        time.sleep(0.01)
    os.killpg(rec._sink.proc.pid, signal.SIGKILL)  # the process group we started
    t0 = time.monotonic()
    with pytest.raises(RecordError, match="dies.mp4"):
        for k in range(10000):
            rec.write(frame(k))
            time.sleep(0.001)
    assert time.monotonic() - t0 < 10
    assert "ffmpeg" in rec.error
    rec.close()
    assert out.read_bytes() == b"precious"
    assert no_partials(tmp_path)


@pytest.mark.parametrize("name", ["exit.mp4", "exit.gif"])
def test_atexit_closes_forgotten_recorder(tmp_path, name):
    out = tmp_path / name
    script = textwrap.dedent(
        f"""
        import sys, numpy as np
        sys.path.insert(0, {SRC!r})
        from ikpose.video.recorder import open_recorder
        rec = open_recorder({str(out)!r}, fps=10)
        for k in range(12):
            rec.write(np.full((120, 160, 3), 20 * k, np.uint8))
        # no close(): the atexit hook finishes the file
        """
    )
    subprocess.run([sys.executable, "-c", script], check=True, timeout=30)
    if name.endswith(".mp4"):
        assert mp4_frame_count(out) == 12
    else:
        with Image.open(out) as im:
            assert im.n_frames == 12
    assert no_partials(tmp_path)


def test_finished_files_get_normal_permissions(tmp_path):
    from ikpose.formats.textio import NEW_FILE_MODE

    frame = np.zeros((32, 48, 3), np.uint8)
    for name in ("a.gif", "a.mp4"):
        rec = open_recorder(tmp_path / name, fps=10)
        for _ in range(3):
            rec.write(frame)
        rec.close()
        assert (tmp_path / name).stat().st_mode & 0o777 == NEW_FILE_MODE, name

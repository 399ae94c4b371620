"""The three ways frames are written: an MP4 through ffmpeg, an animated GIF through Pillow,
a directory of PNGs. Each sink writes to a temporary name and renames on success (see
:mod:`ikpose.video.recorder` for the guarantees); :class:`~ikpose.video.recorder.Recorder`
drives one from its encoder thread.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import tempfile
from fractions import Fraction
from pathlib import Path

import numpy as np

from ikpose.errors import RecordError, WriteError
from ikpose.formats.textio import cut_name, kept_mode, remove_stale, replace_file, replaceable_target


def partial_pattern(target: Path) -> re.Pattern:
    """The names of this module's temporary files for ``target``: ``<stem>.partial-XXXXXXXX<suffix>``."""
    return re.compile(re.escape(f"{cut_name(target.stem)}.partial-") + r"[a-z0-9_]{8}" + re.escape(target.suffix))


def _partial_name(target: Path) -> Path:
    """A fresh temporary path next to ``target``; checks that the directory is writable.
    Leftovers of a killed recording to the same target (untouched for a minute) go first."""
    parent = target.parent
    if not parent.is_dir():
        raise RecordError(f"cannot record to {str(target)!r}: directory {str(parent)!r} does not exist")
    remove_stale(parent, partial_pattern(target))
    try:
        fd, name = tempfile.mkstemp(
            prefix=f"{cut_name(target.stem)}.partial-", suffix=target.suffix, dir=parent
        )
    except OSError as exc:
        raise RecordError(f"cannot record to {str(target)!r}: {exc.strerror or exc}") from exc
    os.close(fd)
    os.chmod(name, kept_mode(target))  # the finished file: the replaced file's permissions or the usual, not 0600
    return Path(name)


# A sink runs entirely on the encoder thread: start(w, h) on the first frame,
# add(frame) per frame, then finish() (success: file in place) or discard().


class Sink:
    def __init__(self, target: Path) -> None:
        self.target = target

    def start(self, width: int, height: int) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def add(self, frame: np.ndarray) -> None:  # pragma: no cover - interface
        raise NotImplementedError

    def finish(self) -> None:
        pass

    def discard(self) -> None:
        pass

    @property
    def output_size(self) -> tuple[int, int] | None:
        return None


class Mp4Sink(Sink):
    """H.264 through the bundled ffmpeg, raw rgb24 on stdin, fragmented MP4."""

    FINISH_TIMEOUT = 120.0

    def __init__(self, target: Path, fps: float, crf: int, preset: str) -> None:
        super().__init__(replaceable_target(target, RecordError))  # a symlink: the file it points to
        self.fps = fps
        self.crf = crf
        self.preset = preset
        self.tmp = _partial_name(self.target)
        # The probe file is removed until ffmpeg creates it on the first frame, so a
        # recording that never got a frame leaves nothing behind.
        self.tmp.unlink()
        self.proc: subprocess.Popen[bytes] | None = None
        self.log = None
        self._size: tuple[int, int] | None = None
        self._pad = (0, 0)
        self._renames_itself = False

    @property
    def output_size(self) -> tuple[int, int] | None:
        return self._size

    def command(self, width: int, height: int) -> list[str]:
        import imageio_ffmpeg

        rate = Fraction(self.fps).limit_denominator(1001)
        gop = max(1, round(2 * self.fps))  # a keyframe (and fragment) at least every 2 s
        return [
            imageio_ffmpeg.get_ffmpeg_exe(),
            "-hide_banner", "-nostats", "-loglevel", "error", "-y",
            "-f", "rawvideo", "-pix_fmt", "rgb24", "-s", f"{width}x{height}",
            "-framerate", f"{rate.numerator}/{rate.denominator}", "-i", "pipe:0",
            "-an",
            "-vf", "scale=out_color_matrix=bt709:out_range=tv,format=yuv420p,"
            "setparams=range=tv:color_primaries=bt709:color_trc=bt709:colorspace=bt709",
            "-c:v", "libx264", "-preset", self.preset, "-crf", str(self.crf),
            "-g", str(gop),
            "-movflags", "+frag_keyframe+empty_moov+default_base_moof",
            "-frag_duration", "1000000",
            "-f", "mp4", str(self.tmp),
        ]

    def start(self, width: int, height: int) -> None:
        self._pad = (height % 2, width % 2)
        self._size = (width + self._pad[1], height + self._pad[0])
        cmd = self.command(*self._size)
        if os.name == "posix":
            # ffmpeg finishes the file on end-of-input -- which also happens when this
            # process dies -- and the wrapper then renames it onto the target.
            script = 'tmp=$1 dst=$2; shift 2; "$@" || exit $?; exec mv -f -- "$tmp" "$dst"'
            cmd = ["/bin/sh", "-c", script, "ikpose-record", str(self.tmp), str(self.target), *cmd]
            self._renames_itself = True
        # stderr goes to a file, not a pipe: if we die, ffmpeg must not get SIGPIPE
        # while it finishes the file.
        self.log = tempfile.TemporaryFile()
        kwargs: dict = {}
        if os.name == "posix":
            kwargs["start_new_session"] = True  # Ctrl+C in the terminal must not hit ffmpeg
        else:  # pragma: no cover - Windows
            kwargs["creationflags"] = subprocess.CREATE_NEW_PROCESS_GROUP
        try:
            self.proc = subprocess.Popen(
                cmd, stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=self.log, **kwargs
            )
        except OSError as exc:
            raise RuntimeError(f"cannot start ffmpeg: {exc}") from exc

    def _ffmpeg_failure(self, what: str) -> RuntimeError:
        rc = self.proc.poll() if self.proc else None
        detail = ""
        if self.log is not None:
            try:
                self.log.seek(0)
                lines = self.log.read().decode("utf-8", "replace").strip().splitlines()
                detail = " | ".join(lines[-3:])
            except OSError:
                pass
        if rc is None:
            msg = what
        elif rc < 0:
            msg = f"{what} (ffmpeg killed by signal {-rc})"
        else:
            msg = f"{what} (ffmpeg exit code {rc})"
        return RuntimeError(f"{msg}: {detail}" if detail else msg)

    def add(self, frame: np.ndarray) -> None:
        if any(self._pad):
            h, w = frame.shape[:2]
            out = np.empty((h + self._pad[0], w + self._pad[1], 3), np.uint8)
            out[:h, :w] = frame
            if self._pad[1]:
                out[:h, w] = frame[:, -1]
            if self._pad[0]:
                out[h] = out[h - 1]
            frame = out
        try:
            self.proc.stdin.write(frame.data)
        except (BrokenPipeError, OSError, ValueError):
            try:
                self.proc.wait(timeout=5)
            except subprocess.TimeoutExpired:
                pass
            raise self._ffmpeg_failure("ffmpeg stopped accepting frames") from None

    def finish(self) -> None:
        if self.proc is None:  # no frame was ever written: no file
            self._cleanup()
            return
        try:
            self.proc.stdin.close()
        except OSError:
            pass
        try:
            rc = self.proc.wait(timeout=self.FINISH_TIMEOUT)
        except subprocess.TimeoutExpired:
            self._kill()
            raise RuntimeError(f"ffmpeg did not finish within {self.FINISH_TIMEOUT:.0f} s") from None
        if rc != 0:
            err = self._ffmpeg_failure("ffmpeg failed")
            self._cleanup()
            raise err
        if not self._renames_itself:  # pragma: no cover - Windows
            os.replace(self.tmp, self.target)
        self._cleanup()

    def discard(self) -> None:
        self._kill()
        self._cleanup()

    def _kill(self) -> None:
        if self.proc is None or self.proc.poll() is not None:
            return
        try:
            if os.name == "posix":
                os.killpg(self.proc.pid, signal.SIGKILL)  # our own session: sh + ffmpeg
            else:  # pragma: no cover
                self.proc.kill()
        except OSError:
            pass
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:  # pragma: no cover
            pass

    def _cleanup(self) -> None:
        if self.proc is not None and self.proc.stdin and not self.proc.stdin.closed:
            try:
                self.proc.stdin.close()
            except OSError:
                pass
        if self.log is not None:
            self.log.close()
            self.log = None
        try:
            self.tmp.unlink()
        except FileNotFoundError:
            pass


class GifSink(Sink):
    """Animated GIF appended frame by frame; the trailer byte is written on finish."""

    MAX_FPS = 50.0

    def __init__(self, target: Path, fps: float) -> None:
        super().__init__(target)
        if fps > self.MAX_FPS:
            raise RecordError(
                f"cannot record {str(target)!r} at {fps:g} fps: GIF frame delays are whole "
                f"centiseconds and players clamp delays below 2 cs; use fps <= {self.MAX_FPS:g}"
            )
        self.target = replaceable_target(target, RecordError)  # a symlink: the file it points to
        self.fps = fps
        self.tmp = _partial_name(self.target)
        self.fp = None
        self.prev: np.ndarray | None = None
        self.k = 0
        self._size: tuple[int, int] | None = None

    @property
    def output_size(self) -> tuple[int, int] | None:
        return self._size

    def start(self, width: int, height: int) -> None:
        if width > 65535 or height > 65535:
            raise RuntimeError(f"GIF frames are limited to 65535x65535, got {width}x{height}")
        self._size = (width, height)
        self.fp = open(self.tmp, "wb")
        # GIF89a header, logical screen (no global colour table), loop forever.
        self.fp.write(b"GIF89a" + width.to_bytes(2, "little") + height.to_bytes(2, "little") + b"\x00\x00\x00")
        self.fp.write(b"!\xff\x0bNETSCAPE2.0\x03\x01\x00\x00\x00")

    def add(self, frame: np.ndarray) -> None:
        from PIL import GifImagePlugin, Image

        # Frame k starts at round(100 k / fps) centiseconds.
        delay_cs = round(100 * (self.k + 1) / self.fps) - round(100 * self.k / self.fps)
        if self.prev is None:
            x0, y0, crop = 0, 0, frame
        else:
            changed = np.any(frame != self.prev, axis=2)
            rows = np.flatnonzero(changed.any(axis=1))
            if rows.size == 0:  # nothing changed: a 1x1 frame keeps the timing
                x0, y0, crop = 0, 0, frame[:1, :1]
            else:
                cols = np.flatnonzero(changed.any(axis=0))
                y0, y1 = int(rows[0]), int(rows[-1]) + 1
                x0, x1 = int(cols[0]), int(cols[-1]) + 1
                crop = frame[y0:y1, x0:x1]
        im = Image.fromarray(np.ascontiguousarray(crop), "RGB").quantize(
            256, method=Image.Quantize.FASTOCTREE, dither=Image.Dither.NONE
        )
        chunks = GifImagePlugin.getdata(
            im, offset=(x0, y0), duration=10 * delay_cs, disposal=1, include_color_table=True
        )
        self.fp.write(b"".join(chunks))
        self.fp.flush()  # a GIF cut short decodes up to its last complete frame
        self.prev = frame
        self.k += 1

    def finish(self) -> None:
        if self.fp is None:  # no frame: no file
            self._remove_tmp()
            return
        self.fp.write(b";")
        self.fp.flush()
        os.fsync(self.fp.fileno())
        self.fp.close()
        self.fp = None
        try:
            replace_file(self.tmp, self.target)  # it may have become a fifo or a device meanwhile
        except WriteError as exc:
            raise RecordError(str(exc)) from None

    def discard(self) -> None:
        fp, self.fp = self.fp, None
        try:
            if fp is not None:
                fp.close()  # flushes: on a full disk this raises too
        except OSError:
            pass
        finally:
            self._remove_tmp()

    def _remove_tmp(self) -> None:
        try:
            self.tmp.unlink()
        except FileNotFoundError:
            pass


class PngSequenceSink(Sink):
    """``frame_000000.png`` ... in a directory; each frame written atomically."""

    PATTERN = "frame_{:06d}.png"
    PARTIAL = re.compile(r"\.frame_[0-9]{6,}\.png\.partial")  # a frame being written

    def __init__(self, target: Path) -> None:
        super().__init__(target)
        try:
            target.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RecordError(f"cannot record to {str(target)!r}: {exc.strerror or exc}") from exc
        if any(target.glob("frame_*.png")):
            raise RecordError(
                f"cannot record to {str(target)!r}: the directory already holds frame_*.png files "
                "(choose an empty or new directory)"
            )
        remove_stale(target, self.PARTIAL)
        probe = _partial_name(target / "probe.png")  # writability check
        probe.unlink()
        self.k = 0
        self._size: tuple[int, int] | None = None

    @property
    def output_size(self) -> tuple[int, int] | None:
        return self._size

    def start(self, width: int, height: int) -> None:
        self._size = (width, height)

    def add(self, frame: np.ndarray) -> None:
        from PIL import Image

        final = self.target / self.PATTERN.format(self.k)
        tmp = self.target / f".{final.name}.partial"
        try:
            Image.fromarray(frame, "RGB").save(tmp, format="PNG", compress_level=1)
            os.replace(tmp, final)
        except BaseException:
            try:
                os.unlink(tmp)  # a full disk must not leave a half-written frame
            except OSError:
                pass
            raise
        self.k += 1



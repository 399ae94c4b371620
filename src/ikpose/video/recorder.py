"""Record frames to an MP4 video, an animated GIF or a PNG sequence.

(Over 400 lines because of this docstring: the guarantees below are the contract.)

No GL and no window code lives here: a frame is a ``(height, width, 3)``
``uint8`` numpy array (RGB, top row first) and this module only needs numpy,
Pillow, the ffmpeg binary bundled with ``imageio-ffmpeg`` and the stdlib.

Typical use (the GUI's frame loop, or ``ikpose render``)::

    clock = FixedStepClock(fps=30)
    with open_recorder("solve.mp4", fps=30) as rec:
        for _ in range(n):
            scene.advance_to(clock.tick())   # exactly 1/fps per recorded frame
            rec.write(read_pixels())

Formats (picked from the path by :meth:`Format.for_path`):

``.mp4``
    H.264 (libx264, ``yuv420p``, BT.709) through the bundled ffmpeg, fed raw
    ``rgb24`` on stdin.  Default ``preset="superfast"``, ``crf=23``: on the
    2-core reference machine ``veryfast`` managed only 52-68 fps at 1280x720,
    ``superfast`` 90-105 fps (``scripts/bench.py record``); pass
    ``preset="veryfast"`` for smaller files when speed does not matter
    (``ikpose render``).  yuv420p needs even dimensions: an odd width or height
    is **padded** by one pixel on the right / bottom, repeating the last
    column / row (nothing of the picture is lost; a 161x121 recording becomes
    162x122).  The file is a *fragmented* MP4 (``empty_moov``, a fragment at
    every keyframe and at least every second, a keyframe every 2 s), so it
    decodes even if it is cut short.
``.gif``
    Pillow, looping forever, one adaptive 256-colour palette per frame (fast
    octree, no dithering, so flat viewport colours stay flat).  Only the
    rectangle that changed since the previous frame is stored.  Frame delays
    are whole centiseconds; they are distributed so that frame *k* starts at
    ``round(100 * k / fps)`` cs, so the total duration is ``n / fps`` to within
    10 ms.  fps above 50 is refused (players clamp delays below 2 cs).  GIF
    encoding is slow at 1280x720: pass ``size=(640, 360)`` to downscale.
    Frames are appended to the (temporary) file as they are encoded, so memory
    use does not grow with the recording, and a GIF cut short (without its
    trailer byte) still decodes up to its last complete frame.
a directory
    (an existing directory, or a path ending in ``/`` or without a suffix):
    ``frame_000000.png``, ``frame_000001.png``, ... written into that
    directory (created if needed; refused if it already holds ``frame_*.png``
    files, so an older sequence is never mixed with a new one).

Encoding runs on a background thread.  :meth:`Recorder.write` copies the frame
into a bounded queue and returns; when the queue is full it *blocks* until the
encoder catches up, so frames are never dropped and a recording does not
depend on machine speed.

Atomicity and interruption (what is guaranteed):

* MP4 and GIF are written to a temporary file next to the target
  (``<stem>.partial-<random><suffix>``) and renamed onto the target when the
  recording ends, so an existing file is only replaced by a finished, valid
  recording.  A failed recording (bad frame data, ffmpeg dying, disk full)
  removes the temporary file and leaves an existing target untouched.
* PNG sequences are written frame by frame straight into the directory; each
  PNG is written to a temporary name and renamed, so every ``frame_*.png``
  present is complete.  After a failure or an interruption the frames written
  so far stay.
* :meth:`Recorder.close` (also on window close, and in the ``finally`` that
  runs after Ctrl+C / ``KeyboardInterrupt``) drains the queue and finishes the
  file.  ffmpeg is started in its own session (``start_new_session=True``), so
  a Ctrl+C in the terminal does not reach it and cannot abort it mid-file.
  Open recorders are also closed from an ``atexit`` hook, for code paths that
  forget to.
* If the process is killed hard (SIGKILL, a crash in the GL driver) during an
  MP4 recording, ffmpeg survives (own session), sees end-of-input, finishes the
  fragmented MP4 and, on POSIX, a tiny ``sh`` wrapper renames it onto the
  target: the target is a valid MP4 holding every frame that reached ffmpeg
  (frames still in this process's queue are lost).  On Windows the valid file
  stays at the temporary name.  A hard-killed GIF recording leaves its
  temporary file, which decodes up to its last complete frame, but it is not
  renamed; the next recording to the same target removes such leftovers once
  nothing has written to them for a minute (only ``<stem>.partial-XXXXXXXX<suffix>``
  files, only in the target's folder).
* A target that exists and is not a regular file (a device such as
  ``/dev/null``, a fifo, a socket) is refused with a :class:`RecordError`, never
  replaced; a symlink is followed (the file it points to gets the recording).
"""

from __future__ import annotations

import atexit
import enum
import math
import os
import queue
import threading
import weakref
from collections.abc import Callable
from pathlib import Path

import numpy as np

from ikpose.errors import RecordError
from ikpose.video.sinks import GifSink, Mp4Sink, PngSequenceSink, Sink

__all__ = [
    "Format",
    "Recorder",
    "RecordError",
    "FixedStepClock",
    "frame_times",
    "open_recorder",
]


# --------------------------------------------------------------------------- time


def frame_times(n_frames: int, fps: float) -> np.ndarray:
    """Timestamps (seconds) of ``n_frames`` frames recorded at ``fps``: frame k is at k/fps."""
    _check_fps(fps)
    return np.arange(int(n_frames), dtype=np.float64) / float(fps)


class FixedStepClock:
    """A clock that advances by exactly ``1/fps`` per recorded frame, whatever the wall clock does.

    ``tick()`` returns the time of the next frame (0.0 first) and advances.
    Times are computed as ``k / fps`` (no accumulated rounding error).
    """

    def __init__(self, fps: float) -> None:
        _check_fps(fps)
        self.fps = float(fps)
        self.frame = 0  # index of the next frame tick() will return

    @property
    def dt(self) -> float:
        return 1.0 / self.fps

    @property
    def time(self) -> float:
        """Time of the next frame (= frames ticked so far / fps)."""
        return self.frame / self.fps

    def tick(self) -> float:
        t = self.frame / self.fps
        self.frame += 1
        return t

    def reset(self) -> None:
        self.frame = 0


def _check_fps(fps: float) -> None:
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and fps > 0):
        raise RecordError(f"fps must be a positive number, got {fps!r}")


# ------------------------------------------------------------------------ formats


class Format(enum.Enum):
    """Output formats; :meth:`for_path` picks one from a path."""

    MP4 = ".mp4"
    GIF = ".gif"
    PNG_SEQUENCE = "/"

    @classmethod
    def for_path(cls, path: str | os.PathLike[str]) -> Format:
        text = os.fspath(path)
        p = Path(text)
        if text.endswith(("/", os.sep)) or p.is_dir():
            return cls.PNG_SEQUENCE
        suffix = p.suffix.lower()
        if suffix == "":
            return cls.PNG_SEQUENCE
        for fmt in cls:
            if fmt.value == suffix:
                return fmt
        raise RecordError(
            f"cannot record to {text!r}: unknown file suffix {p.suffix!r} "
            "(use .mp4, .gif, or a directory for a PNG sequence)"
        )


# ------------------------------------------------------------------------ recorder

_STOP = object()
_open_recorders: weakref.WeakSet[Recorder] = weakref.WeakSet()


@atexit.register
def _close_open_recorders() -> None:
    for rec in list(_open_recorders):
        try:
            rec.close()
        except Exception:  # noqa: BLE001 - nothing sensible to do at exit
            pass


class Recorder:
    """Feeds frames to a format's encoder on a background thread.  Build with :func:`open_recorder`."""

    def __init__(
        self,
        path: Path,
        fmt: Format,
        fps: float,
        sink: Sink,
        *,
        size: tuple[int, int] | None,
        queue_frames: int,
    ) -> None:
        self.path = path
        self.format = fmt
        self.fps = float(fps)
        self.size = size
        self._sink = sink
        self._queue: queue.Queue = queue.Queue(maxsize=max(1, int(queue_frames)))
        self._shape: tuple[int, ...] | None = None
        self._accepted = 0
        self._written = 0
        self._error: str | None = None
        self._error_reported = False
        self._aborting = False
        self._closing = False
        self._closed = False
        self._lock = threading.Lock()
        self._thread = threading.Thread(
            target=self._run, name=f"ikpose-record:{path.name}", daemon=True
        )
        self._thread.start()
        _open_recorders.add(self)

    # ---- indicator properties
    @property
    def frames_written(self) -> int:
        """Frames the encoder has handed to the output."""
        return self._written

    @property
    def frames_queued(self) -> int:
        """Frames accepted by :meth:`write` and still waiting for the encoder."""
        return max(0, self._accepted - self._written) if self._error is None else 0

    @property
    def frame_count(self) -> int:
        """Frames accepted by :meth:`write` so far."""
        return self._accepted

    @property
    def seconds(self) -> float:
        """Length of the recording so far (accepted frames / fps) -- recording time, not wall clock."""
        return self._accepted / self.fps

    @property
    def error(self) -> str | None:
        """Why the recording failed, or None."""
        return self._error

    @property
    def closed(self) -> bool:
        return self._closed

    @property
    def output_size(self) -> tuple[int, int] | None:
        """(width, height) of the encoded frames (after ``size=`` and MP4 even-padding), once known."""
        return self._sink.output_size

    # ---- feeding
    def write(self, frame: np.ndarray) -> None:
        """Queue one ``(height, width, 3)`` uint8 RGB frame (copied).  Blocks while the queue is full."""
        if self._error is not None:
            self._raise_error()
        if self._closing:
            raise RecordError(f"recording to {str(self.path)!r} is closed")
        if not isinstance(frame, np.ndarray):
            raise RecordError(
                f"recording to {str(self.path)!r}: a frame must be a numpy array, got {type(frame).__name__}"
            )
        if frame.dtype != np.uint8:
            raise RecordError(f"recording to {str(self.path)!r}: frames must be uint8, got {frame.dtype}")
        if frame.ndim != 3 or frame.shape[2] != 3 or frame.shape[0] < 1 or frame.shape[1] < 1:
            raise RecordError(
                f"recording to {str(self.path)!r}: a frame must have shape (height, width, 3), got {frame.shape}"
            )
        if self._shape is None:
            self._shape = frame.shape
        elif frame.shape != self._shape:
            raise RecordError(
                f"recording to {str(self.path)!r}: frame size {frame.shape[1]}x{frame.shape[0]} differs from "
                f"the first frame's {self._shape[1]}x{self._shape[0]}"
            )
        self._put(np.array(frame, dtype=np.uint8, order="C", copy=True))
        self._accepted += 1

    def _put(self, item: object) -> None:
        while True:
            try:
                self._queue.put(item, timeout=0.05)
                return
            except queue.Full:
                if self._error is not None:
                    self._raise_error()
                if not self._thread.is_alive():  # pragma: no cover - worker catches everything
                    self._set_error("the encoder thread stopped")
                    self._raise_error()

    # ---- finishing
    def close(self) -> None:
        """Drain the queue and finish the file.  Idempotent.

        Raises :class:`RecordError` if the recording failed and that was not
        already raised by :meth:`write`.  If interrupted (a second Ctrl+C), the
        encoder thread keeps finishing and a later ``close()`` (or the atexit
        hook) waits for it.
        """
        if not self._closed:
            if not self._closing:
                self._closing = True
                self._put_stop()
            while self._thread.is_alive():
                self._thread.join(timeout=0.1)
            self._closed = True
            _open_recorders.discard(self)
        if self._error is not None and not self._error_reported:
            self._raise_error()

    def abort(self) -> None:
        """Stop now: drop frames still queued, keep (and finish) what was already encoded."""
        self._aborting = True
        self.close()

    def _put_stop(self) -> None:
        # Never blocks on a dead or failed encoder: it drains the queue until _STOP.
        while True:
            try:
                self._queue.put(_STOP, timeout=0.05)
                return
            except queue.Full:
                if not self._thread.is_alive():  # pragma: no cover
                    return

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is None:
            self.close()
        else:  # do not mask the exception that is already in flight
            try:
                self.close()
            except RecordError:
                pass

    def __repr__(self) -> str:
        state = "failed" if self._error else "closed" if self._closed else "recording"
        return f"<Recorder {self.format.name} {str(self.path)!r} {self.fps:g} fps {self._accepted} frames {state}>"

    # ---- encoder thread
    def _set_error(self, reason: str) -> None:
        with self._lock:
            if self._error is None:
                self._error = f"recording to {str(self.path)!r} failed: {reason}"

    def _raise_error(self) -> None:
        self._error_reported = True
        raise RecordError(self._error)

    def _prepare(self, frame: np.ndarray) -> np.ndarray:
        if self.size is not None and (frame.shape[1], frame.shape[0]) != self.size:
            from PIL import Image

            im = Image.fromarray(frame, "RGB").resize(self.size, Image.Resampling.BILINEAR, reducing_gap=2.0)
            frame = np.asarray(im)
        return frame

    def _run(self) -> None:
        sink = self._sink
        started = False
        failed = False
        while True:
            item = self._queue.get()
            if item is _STOP:
                break
            if failed or self._aborting:
                continue  # keep draining so write()/close() never block
            try:
                frame = self._prepare(item)
                if not started:
                    sink.start(frame.shape[1], frame.shape[0])
                    started = True
                sink.add(frame)
                self._written += 1
            except BaseException as exc:  # noqa: BLE001 - surfaced via write()/close()/error
                failed = True
                self._set_error(_describe(exc))
                try:
                    sink.discard()
                except BaseException:  # noqa: BLE001
                    pass
        if failed:
            return
        try:
            sink.finish()
        except BaseException as exc:  # noqa: BLE001
            self._set_error(_describe(exc))
            try:
                sink.discard()
            except BaseException:  # noqa: BLE001
                pass


def _describe(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        return f"{exc.strerror}" + (f" ({exc.filename})" if exc.filename else "")
    return str(exc) or type(exc).__name__


# -------------------------------------------------------------------------- open


_SINKS: dict[Format, Callable[..., Sink]] = {
    Format.MP4: lambda target, fps, crf, preset: Mp4Sink(target, fps, crf, preset),
    Format.GIF: lambda target, fps, crf, preset: GifSink(target, fps),
    Format.PNG_SEQUENCE: lambda target, fps, crf, preset: PngSequenceSink(target),
}

#: the most frames one video may have (over 3 hours at 30 fps): a longer one is a slip of
#: ``--motion-fps`` / ``--hold`` / a frame time, refused before its frames are computed
MAX_VIDEO_FRAMES = 360_000
DEFAULT_PRESET = "superfast"  # veryfast measured 52-68 fps at 1280x720 on 2 busy cores: below the 60 fps target
DEFAULT_CRF = 23
X264_PRESETS = (
    "ultrafast", "superfast", "veryfast", "faster", "fast", "medium", "slow", "slower", "veryslow", "placebo",
)


def open_recorder(
    path: str | os.PathLike[str],
    *,
    fps: float,
    size: tuple[int, int] | None = None,
    crf: int = DEFAULT_CRF,
    preset: str = DEFAULT_PRESET,
    queue_frames: int = 32,
) -> Recorder:
    """Start a recording; the format comes from ``path`` (see :class:`Format`).

    ``size=(width, height)`` resizes every frame (bilinear) before encoding --
    use it to keep GIFs small and fast.  ``crf`` (0-51, lower is better) and
    ``preset`` (a libx264 preset) apply to MP4 only.  ``queue_frames`` bounds
    the number of frames waiting for the encoder (memory: frames x w x h x 3
    bytes); when it is full, :meth:`Recorder.write` blocks.
    """
    _check_fps(fps)
    fmt = Format.for_path(path)
    if size is not None:
        if len(size) != 2 or not all(isinstance(v, (int, np.integer)) and v > 0 for v in size):
            raise RecordError(f"cannot record to {os.fspath(path)!r}: size must be (width, height), got {size!r}")
        size = (int(size[0]), int(size[1]))
    if not (isinstance(crf, (int, np.integer)) and 0 <= crf <= 51):
        raise RecordError(f"cannot record to {os.fspath(path)!r}: crf must be an integer 0..51, got {crf!r}")
    if fmt is Format.MP4 and preset not in X264_PRESETS:
        raise RecordError(
            f"cannot record to {os.fspath(path)!r}: unknown libx264 preset {preset!r} "
            f"(one of {', '.join(X264_PRESETS)})"
        )
    target = Path(os.fspath(path)).absolute()
    sink = _SINKS[fmt](target, float(fps), int(crf), str(preset))
    return Recorder(target, fmt, fps, sink, size=size, queue_frames=queue_frames)

"""Recording the GUI's viewport to a video: a small controller the main loop calls each frame.

No GL, glfw or imgui here: the app hands :meth:`RecordingController.on_frame` a callback
that reads its framebuffer (``(h, w, 3)`` uint8 RGB, top row first), and the callback runs
only while recording. Encoding runs on the recorder's background thread
(:mod:`ikpose.video.recorder`), so the UI stays responsive; frames are never dropped (a full queue
makes ``write`` wait), and time advances by exactly ``1/fps`` per recorded frame
(:class:`~ikpose.video.recorder.FixedStepClock`), so a recording does not depend on machine speed.

Wiring in the main loop (see also the module's tests)::

    rec = RecordingController()
    while not window_should_close:
        poll_events()
        shown = rec.begin_frame()          # "solve and record": poses to show this frame
        if shown is not None: put shown[i].pose into the viewport copy i
        dt = rec.frame_dt(wall_dt)         # 1/fps while recording, else wall_dt
        ... solve / draw the viewport ...
        if not rec.include_panels: rec.on_frame(read_viewport)
        ... imgui panels (show rec.status, rec.error) ...
        if rec.include_panels: rec.on_frame(read_window)
        swap_buffers()
    rec.close()                            # also in the finally that runs on Ctrl+C

Failures (bad path, disk full, ffmpeg dying, a frame read that raises) never raise out of
the controller: the recording is aborted (what was encoded so far is kept and finished
where the format allows), :attr:`error` holds the message for the window, and the app
keeps running.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from ikpose.errors import RecordError
from ikpose.jobs.solve_plan import SolveDriver, SolveFrame
from ikpose.video.recorder import FixedStepClock, Format, open_recorder

__all__ = ["RecordingController", "SolveDriver", "SolveFrame", "default_record_path"]


def default_record_path(directory: str | os.PathLike | None = None, suffix: str = ".mp4") -> str:
    """A fresh ``ikpose-YYYYmmdd-HHMMSS.mp4`` in ``directory`` (default the working dir)."""
    import time

    d = os.fspath(directory) if directory is not None else os.getcwd()
    stem = time.strftime("ikpose-%Y%m%d-%H%M%S")
    path = os.path.join(d, stem + suffix)
    n = 1
    while os.path.exists(path):
        path = os.path.join(d, f"{stem}-{n}{suffix}")
        n += 1
    return path


# ------------------------------------------------------------------------- controller


@dataclass
class _Session:
    path: str
    fps: float
    include_panels: bool
    recorder: object
    clock: FixedStepClock
    shape: tuple | None = None
    driver: SolveDriver | None = None
    pending_shown: bool = False


class RecordingController:
    """Start/stop a recording, feed it one frame per app frame, report status and errors.

    ``opener`` (default :func:`ikpose.video.recorder.open_recorder`) is injectable for tests.
    """

    def __init__(self, *, opener: Callable = open_recorder, preset: str = "superfast", crf: int = 23):
        self._opener = opener
        self.preset = preset
        self.crf = crf
        self._s: _Session | None = None
        self.error: str | None = None  # last failure, for the window (cleared by start / clear_error)
        self.last_saved: str | None = None  # path of the last finished recording
        self.last_frames = 0

    # ---- state
    @property
    def active(self) -> bool:
        return self._s is not None

    @property
    def include_panels(self) -> bool:
        return bool(self._s and self._s.include_panels)

    @property
    def frames(self) -> int:
        return self._s.clock.frame if self._s else 0

    @property
    def seconds(self) -> float:
        """Recording time (frames / fps: the fixed-step clock, not wall clock)."""
        return self._s.clock.time if self._s else 0.0

    @property
    def fps(self) -> float | None:
        return self._s.fps if self._s else None

    @property
    def path(self) -> str | None:
        return self._s.path if self._s else None

    @property
    def solving(self) -> bool:
        """A "solve and record" is running."""
        return bool(self._s and self._s.driver is not None)

    @property
    def status(self) -> str:
        """One line for the on-screen indicator ("" when idle and nothing to report)."""
        if self._s is not None:
            s = self.seconds
            m, sec = divmod(s, 60.0)
            what = " solve" if self._s.driver is not None else ""
            return f"REC{what} {int(m):02d}:{sec:05.2f}  {self.frames} frames  {os.path.basename(self._s.path)}"
        if self.error:
            return f"Recording failed: {self.error}"
        if self.last_saved:
            return f"Saved {self.last_saved} ({self.last_frames} frames)"
        return ""

    def frame_dt(self, wall_dt: float) -> float:
        """The time step the app should advance animations by: ``1/fps`` while recording
        (fixed step, so the video does not depend on machine speed), else ``wall_dt``."""
        return 1.0 / self._s.fps if self._s is not None else wall_dt

    # ---- start / stop
    def start(self, path, fps: float = 30.0, size: tuple[int, int] | None = None, include_panels: bool = False,
              *, driver: SolveDriver | None = None) -> bool:
        """Begin recording to ``path`` (.mp4, .gif or a directory for PNGs). ``size``
        (w, h) scales frames (None: framebuffer size). ``include_panels``: the app should
        read the framebuffer after drawing imgui. False (and :attr:`error` set) on failure;
        a recording already running is stopped first."""
        if self._s is not None:
            self.stop()
        self.error = None
        try:
            path = os.fspath(path)
            Format.for_path(path)
            rec = self._opener(path, fps=fps, size=size, preset=self.preset, crf=self.crf)
        except (RecordError, OSError, ValueError, TypeError) as exc:
            self.error = str(exc)
            return False
        self._s = _Session(path, float(fps), bool(include_panels), rec, FixedStepClock(fps), driver=driver)
        return True

    def start_solve(
        self, path, driver: SolveDriver, fps: float = 30.0, size=None, include_panels: bool = False
    ) -> bool:
        """"Solve and record": start recording and drive ``driver`` one frame per recorded
        frame (:meth:`begin_frame` returns the poses to show); the recording stops by
        itself after the driver's last hold frame."""
        return self.start(path, fps, size, include_panels, driver=driver)

    def stop(self) -> str | None:
        """Finish the file; returns its path (None if nothing was recorded or it failed).
        Idempotent; never raises (a failure goes to :attr:`error`)."""
        s, self._s = self._s, None
        if s is None:
            return None
        frames = s.clock.frame
        try:
            s.recorder.close()
        except (RecordError, OSError) as exc:
            self.error = str(exc)
            return None
        except BaseException:
            # e.g. a second Ctrl+C while draining: the atexit hook in ikpose.record finishes it
            self.error = "recording interrupted while finishing"
            raise
        if frames == 0:
            return None
        self.last_saved, self.last_frames = s.path, frames
        return s.path

    close = stop

    def _fail(self, msg: str) -> None:
        s, self._s = self._s, None
        self.error = msg
        if s is not None:
            try:
                s.recorder.abort()
            except Exception as exc:  # already failed: keep the first message
                if not msg:
                    self.error = str(exc)

    # ---- per frame
    def begin_frame(self):
        """Call once per app frame before drawing. During "solve and record": advances the
        driver and returns the :class:`SolveFrame` list to show this frame (one per method);
        otherwise None."""
        s = self._s
        if s is None or s.driver is None:
            return None
        try:
            shown = s.driver.advance()
        except Exception as exc:  # a solver error must not take the app down
            self._fail(f"solve: {exc}")
            return None
        s.pending_shown = True
        return shown

    def on_frame(self, frame_getter: Callable[[], np.ndarray]) -> bool:
        """Call once per app frame after drawing what should be recorded (before swap).
        Reads a frame through ``frame_getter`` only while recording. Returns True if a
        frame was recorded."""
        s = self._s
        if s is None:
            return False
        if s.driver is not None and not s.pending_shown:
            return False  # begin_frame() was not called this frame: nothing new to show
        try:
            frame = np.asarray(frame_getter())
            frame = self._conform(s, frame)
            s.recorder.write(frame)
        except (RecordError, OSError, ValueError) as exc:
            self._fail(str(exc))
            return False
        except Exception as exc:  # reading the framebuffer failed
            self._fail(f"cannot read the frame: {exc}")
            return False
        s.clock.tick()
        s.pending_shown = False
        if s.driver is not None and s.driver.finished:
            self.stop()
        return True

    @staticmethod
    def _conform(s: _Session, frame: np.ndarray) -> np.ndarray:
        """Keep every frame the size of the first (the window may be resized mid-way)."""
        if frame.dtype != np.uint8:
            frame = np.clip(frame, 0, 255).astype(np.uint8)
        if frame.ndim == 3 and frame.shape[2] == 4:
            frame = frame[..., :3]
        if s.shape is None:
            s.shape = frame.shape
        elif frame.shape != s.shape and frame.ndim == 3:
            from PIL import Image

            frame = np.asarray(Image.fromarray(np.ascontiguousarray(frame)).resize((s.shape[1], s.shape[0]),
                                                                                Image.BILINEAR))
        return frame

"""Recording the GUI's viewport to a video: a small controller the main loop calls each frame.

No GL, glfw or imgui here: the app hands :meth:`RecordingController.on_frame` a callback
that reads its framebuffer (``(h, w, 3)`` uint8 RGB, top row first), and the callback runs
only while recording. Encoding runs on the recorder's background thread
(:mod:`ikpose.record`), so the UI stays responsive; frames are never dropped (a full queue
makes ``write`` wait), and time advances by exactly ``1/fps`` per recorded frame
(:class:`~ikpose.record.FixedStepClock`), so a recording does not depend on machine speed.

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
from dataclasses import dataclass
from typing import Callable, Sequence

import numpy as np

from ..record import FixedStepClock, Format, RecordError, open_recorder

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


# ----------------------------------------------------------------------- solve driver


@dataclass
class SolveFrame:
    """What one method shows in the current frame."""

    key: str
    label: str
    pose: object
    iterations: int
    error: float
    reason: str  # "running" while it moves
    history: tuple = ()

    @property
    def done(self) -> bool:
        return self.reason != "running"


class SolveDriver:
    """From ``start`` toward the goals, one :meth:`Solver.step` of ``iterations_per_frame``
    iterations per :meth:`advance` call, for each of ``methods`` (its own copy of the
    skeleton each: compare mode passes several). The first call shows the start pose;
    after every method has stopped, ``hold_frames`` more calls show the result, then
    :attr:`finished` is True.

    ``goals``: :class:`ikpose.solvers.Goal` list (effector first, pins after), or pass
    ``effector`` + ``target``. ``methods``: names as in :func:`ikpose.offline.method_spec`
    (``ccd``, ``jacobian-analytic``, ``jacobian-numeric``, ``dls``, ...) or MethodSpecs.
    """

    def __init__(self, skel, start, methods: Sequence, *, goals=None, effector: str | None = None, target=None,
                 settings=None, iterations_per_frame: int = 1, hold_frames: int = 0):
        from ..offline import MethodSpec, method_spec
        from ..solvers import Goal, IKInputError, IKProblem, get_solver

        if goals is None:
            if effector is None or target is None:
                raise IKInputError("SolveDriver needs goals, or an effector and a target")
            goals = [Goal(effector, tuple(float(v) for v in np.asarray(target, float).reshape(3)))]
        if int(iterations_per_frame) < 1:
            raise IKInputError(f"iterations per frame must be >= 1, not {iterations_per_frame}")
        if not methods:
            raise IKInputError("SolveDriver needs at least one method")
        self.skeleton = skel
        self.k = int(iterations_per_frame)
        self.hold_frames = max(0, int(hold_frames))
        self.specs = [m if isinstance(m, MethodSpec) else method_spec(str(m)) for m in methods]
        self._problems = [IKProblem.build(skel, goals, s.settings(settings)) for s in self.specs]
        self._solvers = [get_solver(s.solver) for s in self.specs]
        self._results: list = [None] * len(self.specs)
        self._start = start
        self.frames = 0  # advance() calls so far
        self._held = 0
        self.current: list[SolveFrame] = []

    @property
    def problem(self):
        return self._problems[0]

    @property
    def solving(self) -> bool:
        return not self.current or any(not f.done for f in self.current)

    @property
    def finished(self) -> bool:
        """Every method stopped and the hold frames were shown."""
        return bool(self.current) and not self.solving and self._held >= self.hold_frames

    def advance(self) -> list[SolveFrame]:
        """The frames to show now (one per method); steps each running method once."""
        if not self.current:
            out = []
            for spec, problem in zip(self.specs, self._problems):
                q = problem.state(self._start)
                d = float(problem.distances(q).max())
                reason = "converged" if d <= problem.tolerance else "running"
                out.append(SolveFrame(spec.key, spec.label, problem.pose(q), 0, d, reason, (d,)))
            self.current = out
        elif self.solving:
            out = []
            for i, (spec, problem, solver) in enumerate(zip(self.specs, self._problems, self._solvers)):
                prev = self.current[i]
                if prev.done:
                    out.append(prev)
                    continue
                r = self._results[i]
                r = solver.step(problem, prev.pose, iterations=self.k, state=r.state if r is not None else None)
                self._results[i] = r
                total = int(r.state.total_iterations) if r.state is not None else prev.iterations + r.iterations
                out.append(SolveFrame(spec.key, spec.label, r.pose, total, float(r.error),
                                      getattr(r.reason, "value", str(r.reason)), tuple(r.history)))
            self.current = out
        else:
            self._held += 1
        self.frames += 1
        return self.current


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

    ``opener`` (default :func:`ikpose.record.open_recorder`) is injectable for tests.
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

    def clear_error(self) -> None:
        self.error = None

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

    def start_solve(self, path, driver: SolveDriver, fps: float = 30.0, size=None, include_panels: bool = False) -> bool:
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

    def toggle(self, path, fps: float = 30.0, size=None, include_panels: bool = False) -> bool:
        """The Record button / key: start if idle, else stop. Returns :attr:`active`."""
        if self._s is not None:
            self.stop()
        else:
            self.start(path, fps, size, include_panels)
        return self.active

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

"""Stepping solves frame by frame: one loop shared by the GUI's "solve and record" and
``ikpose render``.

:class:`SolveDriver` runs every method from one start toward the same goals, one
:meth:`Solver.step` call of ``iterations_per_frame`` iterations per :meth:`~SolveDriver.advance`
(continuing the same solve through ``state=``), so each frame shows the incremental movement
toward the target. The GUI advances it once per recorded frame; :func:`plan_solve` advances
it to the end before any frame is drawn (it is cheap), so a renderer can fix the camera to
frame everything the clip shows.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from ikpose.core.skeleton import Pose, Skeleton
from ikpose.errors import IkposeError
from ikpose.solvers.methods import Method
from ikpose.solvers.problem import MAX_ITERATIONS
from ikpose.video.recorder import MAX_VIDEO_FRAMES


@dataclass
class SolveTrack:
    """One method's solve, frame by frame: ``poses[k]`` is shown at frame k (0 = start);
    ``iterations[k]`` total iterations done by then, ``errors[k]`` max goal distance,
    ``reasons[k]`` the stop reason (``running`` while it goes on). ``final`` is the last
    :class:`~ikpose.solvers.SolveResult`."""

    method: Method
    poses: list
    iterations: list
    errors: list
    reasons: list
    final: object
    step_ms: float = 0.0

    def at(self, k: int) -> int:
        """Index into the lists for video frame k (a stopped method holds its last pose)."""
        return min(int(k), len(self.poses) - 1)


@dataclass
class SolvePlan:
    """Everything a solve video shows, computed before any frame is drawn."""

    skeleton: Skeleton
    effector: str
    target: np.ndarray
    tracks: list
    problem: object  # the first method's IKProblem (goals and chain are the same for all)
    iterations_per_frame: int
    solve_frames: int  # frames 0..solve_frames-1 show the movement
    hold_frames: int
    fps: float
    pins: tuple = ()

    @property
    def n_frames(self) -> int:
        return self.solve_frames + self.hold_frames

    def chain_bones(self) -> list[int]:
        """Bones whose dofs the solve moves (for colouring), the effector excluded."""
        skel = self.skeleton
        active = set(int(skel.layout.bone[d]) for d in np.asarray(self.problem.active))
        e = skel.index(self.effector)
        return [int(b) for b in skel.chain(e) if int(b) in active and int(b) != e]


def _goals(skel: Skeleton, pose: Pose, effector: str, target, pins: Sequence[str]):
    from ikpose.solvers import Goal, pin

    goals = [Goal(effector, tuple(float(v) for v in np.asarray(target, float).reshape(3)))]
    goals += [pin(skel, pose, b) for b in pins]
    return goals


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
    ``effector`` + ``target``, or a ``task`` (:class:`ikpose.posing.Task`: handles, solved
    with the posing aids unless ``aids=False``; each method then starts from its seeded
    start pose). ``methods``: keys of :func:`ikpose.solvers.methods.get_method` (``ccd``,
    ``jacobian-analytic``, ``jacobian-numeric``, ``dls``, ...) or Methods.
    """

    def __init__(self, skel, start, methods: Sequence, *, goals=None, effector: str | None = None, target=None,
                 settings=None, iterations_per_frame: int = 1, hold_frames: int = 0, task=None, aids: bool = True):
        from ikpose.errors import IKInputError
        from ikpose.solvers import Goal, IKProblem, get_solver
        from ikpose.solvers.methods import get_method

        if goals is None and task is None:
            if effector is None or target is None:
                raise IKInputError("SolveDriver needs goals, or an effector and a target")
            goals = [Goal(effector, tuple(float(v) for v in np.asarray(target, float).reshape(3)))]
        if not 1 <= int(iterations_per_frame) <= MAX_ITERATIONS:
            raise IKInputError(f"iterations per frame must be in 1..{MAX_ITERATIONS}, not {iterations_per_frame}")
        if not methods:
            raise IKInputError("SolveDriver needs at least one method")
        self.skeleton = skel
        self.k = int(iterations_per_frame)
        self.hold_frames = max(0, int(hold_frames))
        self.methods = [m if isinstance(m, Method) else get_method(str(m)) for m in methods]
        if task is not None:
            from ikpose.posing import build_task

            built = [build_task(skel, start, task, m.key, aids=aids, base=settings) for m in self.methods]
            self.problems = [b.problem for b in built]
            self._starts = [b.start for b in built]
            self.notes = tuple(dict.fromkeys(n for b in built for n in b.notes))
        else:
            self.problems = [IKProblem.build(skel, goals, m.settings(settings)) for m in self.methods]
            self._starts = [start] * len(self.methods)
            self.notes = ()
        self._solvers = [get_solver(m.solver) for m in self.methods]
        self.results: list = [None] * len(self.methods)  # the last SolveResult of each method
        self.step_ms = [0.0] * len(self.methods)  # solver time of each method so far
        self.frames = 0  # advance() calls so far
        self._held = 0
        self.current: list[SolveFrame] = []

    @property
    def problem(self):
        """The first method's problem (goals and chain are the same for all)."""
        return self.problems[0]

    @property
    def solving(self) -> bool:
        return not self.current or any(not f.done for f in self.current)

    @property
    def finished(self) -> bool:
        """Every method stopped and the hold frames were shown."""
        return bool(self.current) and not self.solving and self._held >= self.hold_frames

    def advance(self) -> list[SolveFrame]:
        """The frames to show now (one per method); steps each running method once. A
        method that has stopped keeps its last frame (the same object)."""
        if not self.current:
            out = []
            for m, problem, start in zip(self.methods, self.problems, self._starts, strict=False):
                q = problem.state(start)
                d = float(problem.distances(q).max()) if problem.n_goals else 0.0
                reason = "converged" if d <= problem.tolerance else "running"
                out.append(SolveFrame(m.key, m.short, problem.pose(q), 0, d, reason, (d,)))
            self.current = out
        elif self.solving:
            out = []
            for i, (m, problem, solver) in enumerate(zip(self.methods, self.problems, self._solvers, strict=False)):
                prev = self.current[i]
                if prev.done:
                    out.append(prev)
                    continue
                r = self.results[i]
                r = solver.step(problem, prev.pose, iterations=self.k, state=r.state if r is not None else None)
                self.results[i] = r
                self.step_ms[i] += r.time_ms
                total = int(r.state.total_iterations) if r.state is not None else prev.iterations + r.iterations
                out.append(SolveFrame(m.key, m.short, r.pose, total, float(r.error),
                                      getattr(r.reason, "value", str(r.reason)), tuple(r.history)))
            self.current = out
        else:
            self._held += 1
        self.frames += 1
        return self.current


def plan_solve(skel: Skeleton, start: Pose, effector: str | None, target, methods: Sequence[Method], *,
               settings=None, iterations_per_frame: int = 1, hold: float = 1.0, fps: float = 30.0,
               pins: Sequence[str] = (), max_frames: int | None = None, task=None, aids: bool = True) -> SolvePlan:
    """Run every method from ``start`` toward ``target`` with ``step(iterations=K)`` per frame
    until each has stopped (a :class:`SolveDriver` advanced to the end); return the
    frame-by-frame plan. With a ``task`` (handles; the posing aids unless ``aids=False``) the
    effector and target shown are its first moving handle's, and ``effector``/``target``/
    ``pins`` are ignored. ``max_frames`` caps the solve part (then the clip ends mid-solve).
    Bad input raises IkposeError (IKInputError)."""
    k = int(iterations_per_frame)
    if not 1 <= k <= MAX_ITERATIONS:
        raise IkposeError(f"iterations per frame must be in 1..{MAX_ITERATIONS}, not {iterations_per_frame}")
    if not (math.isfinite(hold) and hold >= 0):
        raise IkposeError(f"hold must be >= 0 seconds, not {hold}")
    if not (math.isfinite(fps) and fps > 0) or hold * fps > MAX_VIDEO_FRAMES:
        raise IkposeError(f"a hold of {hold:g} s at {fps:g} fps is more than {MAX_VIDEO_FRAMES} video frames")
    if not methods:
        raise IkposeError("no solver to render")
    if task is not None:
        first = next((h for h in task.handles if h.target is not None and not h.pinned), None)
        if first is None:
            raise IkposeError("nothing to render: the handles have no target to move to")
        effector, target = first.bone, first.target
        pins = tuple(h.bone for h in task.handles if h.pinned)
        driver = SolveDriver(skel, start, methods, task=task, aids=aids, settings=settings, iterations_per_frame=k)
    else:
        skel.index(effector)
        for b in pins:
            skel.index(b)
        driver = SolveDriver(skel, start, methods, goals=_goals(skel, start, effector, target, pins),
                             settings=settings, iterations_per_frame=k)
    tracks = [SolveTrack(m, [], [], [], [], None) for m in driver.methods]
    last: list = [None] * len(tracks)
    while driver.solving and (max_frames is None or driver.frames < max_frames):
        for i, (t, f) in enumerate(zip(tracks, driver.advance(), strict=False)):
            if f is not last[i]:  # a new frame of a method still moving
                last[i] = f
                t.poses.append(f.pose)
                t.iterations.append(f.iterations)
                t.errors.append(f.error)
                t.reasons.append(f.reason)
    for t, r, ms in zip(tracks, driver.results, driver.step_ms, strict=False):
        t.final, t.step_ms = r, ms
    solve_frames = max(len(t.poses) for t in tracks)
    return SolvePlan(skel, effector, np.asarray(target, float).reshape(3), tracks, driver.problem, k,
                     solve_frames, int(round(hold * fps)), float(fps), tuple(pins))

"""The one ``AppState`` of the GUI (pure: numpy and the core only, no GL / glfw / imgui).

Widgets own no data: panels read and write this object through
:mod:`ikpose.app.commands`; the main loop runs the solver on it
(:mod:`ikpose.app.solving`) and draws it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from ikpose.app.undo import Snapshot, UndoStack
from ikpose.core.fk import FKResult, forward_kinematics
from ikpose.core.limbs import chain_bones
from ikpose.core.skeleton import Pose, Skeleton
from ikpose.posing.handles import Handle, RootMotion, Task
from ikpose.render.camera import OrbitCamera


class Mode(str, Enum):
    """How the solver runs each frame."""

    CONVERGE = "converge"  # solve (up to max_iterations) every frame
    INCREMENTAL = "incremental"  # one step per frame: the movement toward the target is visible


@dataclass
class Drag:
    """An active drag of a handle's target (``kind`` "target") or of its pole marker
    (``kind`` "pole": ``bone`` is the handle's bone)."""

    bone: str
    viewport: tuple[int, int, int, int]  # window rect (x, y-from-top, w, h) the drag started in
    offset: np.ndarray  # target - point under the cursor on the drag plane
    last: tuple[float, float]  # last cursor position (window pixels)
    moved: bool = False
    kind: str = "target"  # target | pole


@dataclass
class SolveStats:
    """Figures of the last solver call (shown in the Stats panel and the state file)."""

    solver: str = ""
    iterations: int = 0
    total_iterations: int = 0
    error: float = math.nan
    reason: str = ""
    time_ms: float = 0.0
    converged: bool = False
    history: tuple = ()


@dataclass
class CompareRun:
    """One copy of the character in compare mode."""

    method: str  # ikpose.solvers.methods.Method key
    pose: Pose
    stats: SolveStats = field(default_factory=SolveStats)
    state: object = None  # SolveState for incremental continuation
    done: bool = False
    aids: bool = True  # solved with the posing aids (False: the bare method)


@dataclass
class CompareState:
    enabled: bool = False
    overlay: bool = False  # ghost overlay in one viewport instead of side by side
    runs: list = field(default_factory=list)  # [CompareRun]
    start_pose: Pose | None = None  # common start of the current chase


@dataclass
class Message:
    """An error or notice for the banner / popup."""

    text: str
    kind: str = "error"  # error | info
    time: float = 0.0
    kept: bool = False  # an error that left the skeleton and pose as they were (a bad load)


@dataclass
class AppState:
    skeleton: Skeleton
    skeleton_path: str
    pose: Pose
    start_pose: Pose  # the loaded AMC frame or the rest pose ("reset to frame")
    motion: object = None
    motion_path: str | None = None
    frame: int | None = None
    handles: list = field(default_factory=list)  # [ikpose.posing.Handle]; at most one unpinned (the effector's)
    effector: str | None = None
    hover: str | None = None
    click_memory: object = None  # ikpose.app.clicks.ClickMemory: the last press in the view (repeat clicks cycle)
    method: str = "dls"
    settings: object = None  # ikpose.solvers.IKSettings
    mode: Mode = Mode.CONVERGE
    iterations_per_frame: int = 1  # incremental mode: steps per frame
    camera: OrbitCamera = field(default_factory=OrbitCamera)
    history: UndoStack = field(default_factory=UndoStack)
    drag: Drag | None = None
    stats: SolveStats = field(default_factory=SolveStats)
    solve_pending: bool = False  # handles changed since the last finished solve
    solver_state: object = None  # SolveState carried between incremental steps
    solve_start: Pose | None = None  # the pose the handles' solve started from (a drag's first pose)
    # Snapshot before a solver / settings change, kept as an undo step if the re-solve moves the pose
    resolve_before: object = None
    incremental_best: object = None  # (error, Pose): incremental mode's best pose of this solve, shown through a jump
    held: bool = False  # a widget (a slider) is held: its whole drag is one undo step
    held_before: object = None  # Snapshot from the grab of the held widget
    held_pushed: bool = False  # the held widget's undo step is on the stack already
    compare: CompareState = field(default_factory=CompareState)
    aids: bool = True  # the posing aids (preferred angles, automatic poles, posture); off: the bare method
    posture: float = 1.0  # weight of the pull toward the pose at the drag's start (0: off)
    prior: bool = False  # "natural body (learned)": the whole-body mode with the learned prior (CMU skeletons)
    stiffness: dict = field(default_factory=dict)  # {bone: stiffness} over the defaults
    preferred: dict = field(default_factory=dict)  # {dof name: radians} over the default preferred pose
    symmetric: bool = False  # a drag is mirrored live onto the other side's handle
    poles: dict = field(default_factory=dict)  # {handle bone: pole point (3,)} the last solve used (drawn, draggable)
    notes: tuple = ()  # what the method could not use (the last solve's Built.notes)
    pole_moved: bool = False  # a pole was moved: the next solve swings its limb round to it
    messages: list = field(default_factory=list)  # [Message] newest last
    window: tuple[int, int] = (1280, 720)
    viewport: tuple[int, int, int, int] = (0, 0, 1280, 720)  # window rect (x, y-top, w, h) of the 3D view
    fps: float = 0.0
    version: int = 0  # bumped on every change the state file reports
    units: str = "raw"  # raw | metres (display only)
    status: str = ""
    timeline: object = None  # ikpose.app.timeline.Timeline: the animation, its baked frames, the current frame
    _fk: tuple = field(default=(None, None), repr=False)

    # -- derived ---------------------------------------------------------------------------
    def fk(self) -> FKResult:
        """FK of the current pose (cached on the pose arrays' contents)."""
        key = (id(self.skeleton), self.pose.root_translation.tobytes(), self.pose.dofs.tobytes())
        if self._fk[0] != key:
            self._fk = (key, forward_kinematics(self.skeleton, self.pose))
        return self._fk[1]

    def handle_for(self, bone: str) -> Handle | None:
        return next((g for g in self.handles if g.bone == bone), None)

    def put(self, handle: Handle) -> None:
        """Add ``handle``, or replace the handle on its bone (one handle per bone)."""
        g = self.handle_for(handle.bone)
        if g is None:
            self.handles.append(handle)
        else:
            self.handles[self.handles.index(g)] = handle

    @property
    def root_motion(self) -> RootMotion:
        s = self.settings
        return RootMotion.of(getattr(s, "root_translation", False), getattr(s, "root_rotation", False))

    @property
    def chain_spec(self):
        """The handles' default chain: "limb", "root" or a count of bones with dofs."""
        spec = getattr(self.settings, "chain_length", "limb")
        return "root" if spec is None else spec

    def task(self) -> Task:
        """The handles and posing options as a :class:`~ikpose.posing.Task` (what is solved
        and what "Save handles" writes)."""
        return Task(tuple(self.handles), self.root_motion, "root" if self.prior else self.chain_spec,
                    dict(self.stiffness), dict(self.preferred), float(self.posture), 1.0 if self.prior else 0.0)

    @property
    def pinned(self) -> list[str]:
        return [g.bone for g in self.handles if g.pinned]

    @property
    def effector_handle(self) -> Handle | None:
        if self.effector is None:
            return None
        g = self.handle_for(self.effector)
        return g

    def chain_bones(self, bone: str | None = None) -> list[int]:
        """Bones (indices) whose dofs the solver moves for ``bone`` (default the effector),
        the bone itself included, honouring the chain length."""
        bone = self.effector if bone is None else bone
        if bone is None:
            return []
        skel = self.skeleton
        h = self.handle_for(bone)
        spec = h.chain if h is not None and h.chain is not None else self.chain_spec
        return sorted(set(int(b) for b in chain_bones(skel, skel.index(bone), spec)) | {skel.index(bone)})

    def snapshot(self, label: str = "") -> Snapshot:
        tl = self.timeline
        return Snapshot(self.skeleton, self.skeleton_path, self.motion, self.motion_path, self.frame,
                        self.start_pose.copy(), self.pose.copy(), tuple(self.handles), self.effector, label,
                        (dict(self.preferred), dict(self.stiffness), float(self.posture)),
                        None if tl is None else (tl.anim, tl.frame, tl.path))

    def push_undo(self, label: str) -> None:
        """Record the state as it is now as one undo step (before a change)."""
        self.resolve_before = None  # a new undo step of its own supersedes a pending re-solve one
        self.history.push(self.snapshot(label))

    def restore(self, snap: Snapshot) -> None:
        self.skeleton, self.skeleton_path = snap.skeleton, snap.skeleton_path
        self.motion, self.motion_path, self.frame = snap.motion, snap.motion_path, snap.frame
        self.start_pose = snap.start_pose.copy()
        self.pose = snap.pose.copy()
        self.handles = list(snap.handles)
        self.effector = snap.effector
        if snap.posing:
            self.preferred, self.stiffness, self.posture = dict(snap.posing[0]), dict(snap.posing[1]), snap.posing[2]
        self.poles = {}
        self.drag = None
        self.solve_pending = False
        self.solver_state = None
        self.resolve_before = None
        self.hover = None
        self.touch()

    def touch(self) -> None:
        self.version += 1

    def error(self, text: str, now: float = 0.0, *, kept: bool = False) -> None:
        self.messages.append(Message(text, "error", now, kept))
        del self.messages[:-20]
        self.touch()

    def info(self, text: str, now: float = 0.0) -> None:
        self.messages.append(Message(text, "info", now))
        del self.messages[:-20]

"""The GUI's own small state: widget buffers (typed paths, record options), which panels are
shown, and the few app services the panels use (the recording controller, the bold font).

Everything the user edits lives in :class:`~ikpose.app.state.AppState` and changes through
:mod:`ikpose.app.commands`; this holds only what a widget needs between frames.
"""

from __future__ import annotations

import collections
import os
from dataclasses import dataclass, field

import numpy as np

from ikpose.app.recording import RecordingController, default_record_path
from ikpose.app.state import AppState

#: frame times kept for the Stats panel (a bounded buffer: the app may run for hours)
FRAME_TIMES_KEPT = 240


def default_save_path(state: AppState, skeleton_path: str | None = None) -> str:
    """``<skeleton name>_pose.amc`` in the working directory (the state's skeleton, or
    ``skeleton_path``)."""
    path = state.skeleton_path if skeleton_path is None else skeleton_path
    base = os.path.splitext(os.path.basename(path or "pose"))[0]
    return os.path.join(os.getcwd(), f"{base}_pose.amc")


def default_task_path(state: AppState, skeleton_path: str | None = None) -> str:
    """``<skeleton name>_handles.json`` in the working directory."""
    return default_save_path(state, skeleton_path).rsplit("_pose.amc", 1)[0] + "_handles.json"


@dataclass
class UiState:
    rec: RecordingController
    asf_path: str = ""
    amc_path: str = ""
    amc_frame: int = 1
    save_path: str = ""
    show_left: bool = True
    show_right: bool = True
    show_help: bool = False
    open_save: bool = False  # open the "save pose" popup next frame
    dialog: object = None  # (kind, portable_file_dialogs object) while a file dialog is open
    menu_h: float = 0.0
    bone_order: tuple | None = None  # (skeleton, [(bone, depth)]) cache of the bone tree listing
    dismissed: object = None  # the error message the user dismissed (the banner shows newer ones)
    last_history: np.ndarray = field(default_factory=lambda: np.zeros(0))
    status: tuple = ("", 0.0)  # (status text, when it first showed)
    rec_path: str = ""
    rec_fps: int = 30
    rec_size: str = ""
    rec_panels: bool = False
    rec_ipf: int = 1
    rec_hold: float = 1.0
    font_bold: object = None
    frame_ms: collections.deque = field(default_factory=lambda: collections.deque(maxlen=FRAME_TIMES_KEPT))
    quit_requested: bool = False
    save_run: int = 0  # compare mode: whose pose "save" writes (index of the compare run)
    task_path: str = ""  # the handles file the Posing panel saves and loads
    paths_for: str = ""  # the skeleton the default save and handles paths were made for
    show_gizmo: bool = False  # the rotate gizmo on the selected bone (G)
    gizmo_busy: bool = False  # the mouse is on the gizmo (the view does not pick bones)
    gizmo_dragging: bool = False
    reveal: set = field(default_factory=set)  # Inspector sections to open next frame ("Record", ...)
    anim_path: str = ""  # the animation file Save / Open use
    export_path: str = ""  # where Export baked AMC / BVH write (the suffix is theirs)
    plant_until: int = 1  # the Constraints list: plant the selected foot from here to this frame
    plant_blend: int = 6
    drag_key: int | None = None  # the key marker being dragged (its frame), and where to
    drag_key_to: int | None = None
    menu_key: int | None = None  # the key whose context menu is open
    record_anim_pending: bool = False  # Record the animation: starts at the next frame's beginning
    track: tuple = ()  # the timeline track as drawn: (x of the first frame, x of the last, y of the key markers)
    key_menu: dict = field(default_factory=dict)  # the open key menu's items: {label: (x, y) of the centre}
    motion_for: object = ""  # the motion file the motion field and frame were last filled from

    def fields(self, state: AppState) -> dict:
        """The values of the panels' number and text fields that are not solver settings
        (the ``ui`` part of the ``--state-out`` file: a test sees that no hotkey typed into one)."""
        return {"iterations_per_frame": int(state.iterations_per_frame), "amc_frame": int(self.amc_frame),
                "record_fps": int(self.rec_fps), "record_iterations_per_frame": int(self.rec_ipf),
                "record_hold": float(self.rec_hold), "record_size": self.rec_size, "record_path": self.rec_path,
                "save_path": self.save_path, "asf_path": self.asf_path, "amc_path": self.amc_path,
                "task_path": self.task_path, "anim_path": self.anim_path, "export_path": self.export_path,
                "plant_until": int(self.plant_until), "track": [float(v) for v in self.track],
                "key_menu": {k: [float(v) for v in xy] for k, xy in self.key_menu.items()}}

    def follow_skeleton(self, state: AppState) -> None:
        """After another skeleton was opened: the default paths made for the old one (not
        paths the user typed) name the new one."""
        old = self.paths_for
        if self.save_path == default_save_path(state, old):
            self.save_path = default_save_path(state)
        if self.task_path == default_task_path(state, old):
            self.task_path = default_task_path(state)
        self.paths_for = state.skeleton_path

    def follow_motion(self, state: AppState) -> None:
        """After a motion was loaded (an AMC, or a BVH skeleton's own frames): the motion
        field shows its file and the frame field its frame."""
        if state.motion_path != self.motion_for:
            self.amc_path = state.motion_path or self.amc_path
            if state.frame is not None:
                self.amc_frame = int(state.frame)
            self.motion_for = state.motion_path

    @classmethod
    def for_state(cls, state: AppState, rec: RecordingController) -> UiState:
        base = default_save_path(state).rsplit("_pose.amc", 1)[0]
        tl = state.timeline
        return cls(rec=rec, asf_path=state.skeleton_path, amc_path=state.motion_path or "",
                   amc_frame=int(state.frame or 1), save_path=default_save_path(state), rec_path=default_record_path(),
                   task_path=default_task_path(state), paths_for=state.skeleton_path,
                   anim_path=(tl.path if tl is not None and tl.path else base + "_animation.json"),
                   export_path=base + "_baked.bvh", plant_until=int(tl.anim.last if tl is not None else 1),
                   motion_for=state.motion_path)

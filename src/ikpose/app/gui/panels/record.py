"""The Record panel, and the record actions the menu and Ctrl+R share: record the view, or
"solve and record" (one solver step per video frame, every compared method side by side)."""

from __future__ import annotations

import os
import time
from dataclasses import replace

from imgui_bundle import imgui

from ikpose.app import commands as C
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import button_width, flow, hint, label_room, v4
from ikpose.app.recording import default_record_path
from ikpose.app.state import AppState
from ikpose.errors import IkposeError
from ikpose.formats.textio import parse_size
from ikpose.jobs.solve_plan import SolveDriver


def record_size(ui: UiState):
    """The typed output size (None: as shown); UsageError for bad text."""
    text = ui.rec_size.strip()
    return parse_size(text, what="size", low=2, high=8192) if text else None


def next_record_path(ui: UiState, saved: str | None) -> None:
    """After a recording, offer a fresh file name so the next one does not overwrite it."""
    if saved and os.path.abspath(saved) == os.path.abspath(ui.rec_path):
        d, name = os.path.split(saved.rstrip("/"))
        suffix = os.path.splitext(name)[1] or "/"
        ui.rec_path = default_record_path(d or None, suffix if suffix != "/" else "")


def toggle_record(ui: UiState, st: AppState) -> None:
    """The Record button, menu item and Ctrl+R: start recording the view, or stop."""
    rec = ui.rec
    if rec.active:
        saved = rec.stop()
        if saved:
            st.info(f"saved {saved} ({rec.last_frames} frames)", time.time())
        next_record_path(ui, saved)
        return
    try:
        size = record_size(ui)
    except IkposeError as exc:
        st.error(f"recording: {exc}", time.time())
        return
    if rec.start(ui.rec_path, float(ui.rec_fps), size, ui.rec_panels):
        ui.reveal.add("Record")
        st.info(f"recording to {ui.rec_path}", time.time())


def can_solve_and_record(ui: UiState, st: AppState) -> bool:
    return bool(C.handles_to_solve(st)) and not ui.rec.active


def solve_start(st: AppState):
    """Where "solve and record" starts: the pose the current solve started from (the first
    pose of the drag; in compare mode the race's common start), else the current pose."""
    c = st.compare
    if c.enabled and c.start_pose is not None:
        return c.start_pose
    s = st.solve_start
    return s if s is not None and len(s.dofs) == st.skeleton.n_dofs else st.pose


def solve_and_record(ui: UiState, st: AppState) -> None:
    """Record the solve from where it started (:func:`solve_start`) to the current target,
    one solver step (``rec_ipf`` iterations) per video frame; in compare mode every method
    side by side."""
    handles = C.handles_to_solve(st)
    if not handles or ui.rec.active:
        st.error("solve and record: select a bone and drag its target first", time.time())
        return
    c = st.compare
    methods = [r.method for r in c.runs] if c.enabled and c.runs else [st.method]
    start = solve_start(st)
    try:
        size = record_size(ui)
        task = replace(st.task(), handles=tuple(handles))
        driver = SolveDriver(st.skeleton, start.copy(), methods, task=task, aids=st.aids, settings=st.settings,
                             iterations_per_frame=int(ui.rec_ipf),
                             hold_frames=int(round(float(ui.rec_hold) * ui.rec_fps)))
    except IkposeError as exc:  # bad settings or size: report, keep running
        st.error(f"solve and record: {exc}", time.time())
        return
    C.begin_edit(st, "solve and record")
    if ui.rec.start_solve(ui.rec_path, driver, float(ui.rec_fps), size, ui.rec_panels):
        ui.reveal.add("Record")
        st.info(f"recording the solve to {ui.rec_path}", time.time())


def record_panel(ui: UiState, st: AppState) -> None:
    rec = ui.rec
    imgui.set_next_item_width(-1)
    _, ui.rec_path = imgui.input_text("##recpath", ui.rec_path)
    hint(".mp4 (H.264), .gif, or a folder/ for PNG frames")
    imgui.set_next_item_width(110)
    _, ui.rec_fps = imgui.slider_int("fps", int(ui.rec_fps), 5, 60)
    flow(100 + label_room("size"))
    imgui.set_next_item_width(100)
    _, ui.rec_size = imgui.input_text_with_hint("size", "as shown", ui.rec_size)
    _, ui.rec_panels = imgui.checkbox("include the panels", ui.rec_panels)
    if rec.active:
        imgui.push_style_color(imgui.Col_.button, v4((0.75, 0.16, 0.16, 1.0)))
        if imgui.button("Stop recording  (Ctrl+R)"):
            toggle_record(ui, st)
        imgui.pop_style_color()
    else:
        if imgui.button("Record  (Ctrl+R)"):
            toggle_record(ui, st)
        flow(button_width("Solve and record"))
        imgui.begin_disabled(not can_solve_and_record(ui, st))
        if imgui.button("Solve and record"):
            solve_and_record(ui, st)
        imgui.end_disabled()
    imgui.set_next_item_width(110)
    _, ui.rec_ipf = imgui.slider_int("iterations / frame", int(ui.rec_ipf), 1, 20)
    imgui.set_next_item_width(110)
    _, ui.rec_hold = imgui.slider_float("hold at end (s)", float(ui.rec_hold), 0.0, 5.0, "%.1f")
    status = rec.status
    if status:
        col = (1.0, 0.45, 0.45, 1.0) if rec.active or rec.error else (0.6, 0.85, 0.6, 1.0)
        imgui.push_text_wrap_pos(0.0)
        imgui.text_colored(v4(col), status)
        imgui.pop_text_wrap_pos()

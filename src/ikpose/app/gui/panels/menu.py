"""The main menu bar, with the recording indicator, the method and the frame rate at its right."""

from __future__ import annotations

import time

from imgui_bundle import imgui

from ikpose.app import commands as C
from ikpose.app import timeline_files as TF
from ikpose.app.gui.panels.dialogs import browse
from ikpose.app.gui.panels.record import can_solve_and_record, solve_and_record, toggle_record
from ikpose.app.gui.panels.timeline import record_animation, with_suffix
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import method_label, run_command, u32, v4
from ikpose.app.state import AppState, Mode
from ikpose.solvers.methods import methods

VIEWS = (("Front", "1", "front"), ("Back", "Ctrl+1", "back"), ("Left side", "3", "left"),
         ("Right side", "Ctrl+3", "right"), ("Top", "7", "top"), ("Bottom", "Ctrl+7", "bottom"))


def menu_bar(ui: UiState, st: AppState) -> None:
    if not imgui.begin_main_menu_bar():
        return
    ui.menu_h = imgui.get_frame_height()
    if imgui.begin_menu("File"):
        if imgui.menu_item("Open skeleton (ASF or BVH)...", "Ctrl+O", False)[0]:
            browse(ui, st, "asf")
        if imgui.menu_item("Open motion frame (AMC)...", "", False)[0]:
            browse(ui, st, "amc")
        if imgui.menu_item("Save pose as AMC...", "Ctrl+S", False)[0]:
            ui.open_save = True
        if imgui.begin_menu("Export BVH"):
            if imgui.menu_item("Current pose", "", False)[0]:
                run_command(st, C.export_bvh, now=time.time())
            if imgui.menu_item("Loaded motion (every frame)", "", False, st.motion is not None)[0]:
                run_command(st, C.export_bvh, motion=True, now=time.time())
            imgui.end_menu()
        imgui.separator()
        if imgui.menu_item("New animation", "", False)[0]:
            run_command(st, TF.new_animation, now=time.time())
        if imgui.menu_item("Open animation", "", False)[0]:
            run_command(st, TF.open_animation, ui.anim_path, now=time.time(), kept=True)
        tl = st.timeline is not None
        if imgui.menu_item("Save animation", "", False, tl)[0]:
            run_command(st, TF.save_animation, ui.anim_path, now=time.time())
        if imgui.begin_menu("Export baked animation", tl):
            if imgui.menu_item("AMC", "", False)[0]:
                run_command(st, TF.export_baked, with_suffix(ui.export_path, ".amc"), now=time.time())
            if imgui.menu_item("BVH", "", False)[0]:
                run_command(st, TF.export_baked, with_suffix(ui.export_path, ".bvh"), now=time.time())
            imgui.end_menu()
        if imgui.menu_item("Record animation", "", False, tl and not ui.rec.active)[0]:
            record_animation(ui, st)
        imgui.separator()
        rec = ui.rec
        if imgui.menu_item("Stop recording" if rec.active else "Record view to video", "Ctrl+R", rec.active)[0]:
            toggle_record(ui, st)
        if imgui.menu_item("Solve and record", "", False, can_solve_and_record(ui, st))[0]:
            solve_and_record(ui, st)
        imgui.separator()
        if imgui.menu_item("Quit", "", False)[0]:
            ui.quit_requested = True
        imgui.end_menu()
    if imgui.begin_menu("Edit"):
        if imgui.menu_item("Undo", "Ctrl+Z", False, st.history.can_undo)[0]:
            C.undo(st)
        if imgui.menu_item("Redo", "Ctrl+Shift+Z", False, st.history.can_redo)[0]:
            C.redo(st)
        imgui.separator()
        if imgui.menu_item("Reset to rest pose", "R", False)[0]:
            C.reset_rest(st)
        if imgui.menu_item("Reset to AMC frame", "Shift+R", False)[0]:
            C.reset_frame(st)
        if imgui.menu_item("Clear handles", "", False, bool(st.handles))[0]:
            run_command(st, C.clear_handles)
        imgui.end_menu()
    if imgui.begin_menu("View"):
        for label, key, name in VIEWS:
            if imgui.menu_item(label, key, False)[0]:
                C.set_view(st, name)
        if imgui.menu_item("Frame all", "F", False)[0]:
            C.frame_all(st)
        imgui.separator()
        ui.show_left = imgui.menu_item("Skeleton panel", "", ui.show_left)[1]
        ui.show_right = imgui.menu_item("Inspector panel", "", ui.show_right)[1]
        imgui.end_menu()
    if imgui.begin_menu("Solver"):
        for m in methods():
            if imgui.menu_item(m.label, "", st.method == m.key)[0]:
                run_command(st, C.set_method, m.key)
        imgui.separator()
        if imgui.menu_item("Converge every frame", "M", st.mode is Mode.CONVERGE)[0]:
            C.set_mode(st, Mode.CONVERGE)
        if imgui.menu_item("Incremental (one step per frame)", "M", st.mode is Mode.INCREMENTAL)[0]:
            C.set_mode(st, Mode.INCREMENTAL)
        imgui.end_menu()
    if imgui.begin_menu("Compare"):
        on = st.compare.enabled
        if imgui.menu_item("Compare solvers", "C", on)[0]:
            C.toggle_compare(st)
        clicked, overlay = imgui.menu_item("Ghost overlay (one view)", "", st.compare.overlay)
        if clicked:
            C.set_overlay(st, overlay)
        if imgui.menu_item("Restart race from the start pose", "", False, on)[0]:
            C.compare_restart(st)
        imgui.end_menu()
    if imgui.begin_menu("Help"):
        if imgui.menu_item("Mouse and keys", "F1", ui.show_help)[0]:
            ui.show_help = not ui.show_help
        imgui.end_menu()
    _status_right(ui, st)
    imgui.end_main_menu_bar()


def _status_right(ui: UiState, st: AppState) -> None:
    """Right side of the bar: recording indicator, method and fps."""
    txt = f"{method_label(st.method)}   |   {st.fps:5.0f} fps"
    rec = ui.rec.status if ui.rec.active else ""
    tw = imgui.calc_text_size(txt).x + (imgui.calc_text_size(rec).x + 40 if rec else 0)
    imgui.set_cursor_pos_x(max(imgui.get_cursor_pos_x() + 20, st.window[0] - tw - 16))
    if rec:
        blink = (ui.rec.frames // 15) % 2 == 0
        p = imgui.get_cursor_screen_pos()
        hgt = imgui.get_text_line_height()
        imgui.get_window_draw_list().add_circle_filled(
            imgui.ImVec2(p.x + 6, p.y + hgt * 0.5),
            5.0,
            u32((1.0, 0.25, 0.25, 1.0) if blink else (0.55, 0.12, 0.12, 1.0)),
        )
        imgui.dummy(imgui.ImVec2(14, hgt))
        imgui.same_line()
        imgui.text_colored(v4((1.0, 0.55, 0.55, 1.0)), rec)
        imgui.same_line()
    imgui.text_disabled(txt)

"""Pop-ups and file dialogs: "save pose as", the mouse-and-keys help, the native file dialog."""

from __future__ import annotations

import os
import time

from imgui_bundle import imgui

from ikpose.app import commands as C
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import button_width, method_label, run_command, v4
from ikpose.app.input import BINDINGS
from ikpose.app.state import AppState

FILTERS = {"asf": ["Skeleton (ASF, BVH)", "*.asf *.bvh", "All files", "*"],
           "amc": ["Motion (AMC, BVH)", "*.amc *.bvh", "All files", "*"]}


def save_choice(ui: UiState, st: AppState) -> int | None:
    """In compare mode: "Save the pose of [method]", a choice of the compared runs; returns
    the run whose pose a save writes (None outside compare mode: the app's pose)."""
    runs = st.compare.runs if st.compare.enabled else []
    if not runs:
        return None
    ui.save_run = min(max(ui.save_run, 0), len(runs) - 1)
    imgui.text("Save the pose of")
    imgui.same_line()
    imgui.set_next_item_width(-1)
    if imgui.begin_combo("##saverun", f"{method_label(runs[ui.save_run].method)} (view {ui.save_run + 1})"):
        for i, r in enumerate(runs):
            if imgui.selectable(f"{method_label(r.method)} (view {i + 1})##saverun{i}", i == ui.save_run)[0]:
                ui.save_run = i
        imgui.end_combo()
    return ui.save_run


def save_popup(ui: UiState, st: AppState) -> None:
    if ui.open_save:
        imgui.open_popup("Save pose as AMC")
        ui.open_save = False
    if imgui.begin_popup_modal("Save pose as AMC", None, imgui.WindowFlags_.always_auto_resize)[0]:
        imgui.dummy(imgui.ImVec2(420, 0))
        run = save_choice(ui, st)
        imgui.text("File:")
        imgui.set_next_item_width(420)
        _, ui.save_path = imgui.input_text("##savepath", ui.save_path)
        label = "Save" if run is None else f"Save the {method_label(st.compare.runs[run].method, short=True)} pose"
        enter = imgui.is_key_pressed(imgui.Key.enter) or imgui.is_key_pressed(imgui.Key.keypad_enter)
        if imgui.button(label, imgui.ImVec2(max(100, button_width(label)), 0)) or enter:  # Enter confirms
            run_command(st, C.save_pose, ui.save_path, now=time.time(), run=run)
            imgui.close_current_popup()
        imgui.same_line()
        if imgui.button("Cancel", imgui.ImVec2(100, 0)) or imgui.is_key_pressed(imgui.Key.escape):  # Esc cancels
            imgui.close_current_popup()
        imgui.end_popup()


def help_window(ui: UiState, st: AppState) -> None:
    if not ui.show_help:
        return
    w, h = st.window
    imgui.set_next_window_pos(imgui.ImVec2(w / 2, h / 2), imgui.Cond_.appearing, imgui.ImVec2(0.5, 0.5))
    # over the whole window, wide enough for a binding a line, as tall as its rows (a small window scrolls)
    width = min(960, max(w - 40, 360))
    imgui.set_next_window_size(imgui.ImVec2(width, 0), imgui.Cond_.appearing)
    imgui.set_next_window_size_constraints(imgui.ImVec2(width, 0), imgui.ImVec2(width, max(h - 30, 200)))
    flags = (imgui.WindowFlags_.no_saved_settings | imgui.WindowFlags_.no_collapse
             | imgui.WindowFlags_.always_auto_resize)
    ok, opened = imgui.begin("Mouse and keys", True, flags)
    pairs = 2 if width >= 940 else 1  # a wide window shows two bindings a row: the list stays short
    table_flags = imgui.TableFlags_.row_bg | imgui.TableFlags_.sizing_stretch_prop
    if ok and imgui.begin_table("bindings", 2 * pairs, table_flags):
        rows = (len(BINDINGS) + pairs - 1) // pairs
        for r in range(rows):
            imgui.table_next_row()
            for k, v in BINDINGS[r::rows][:pairs] if pairs > 1 else [BINDINGS[r]]:
                imgui.table_next_column()
                imgui.push_style_color(imgui.Col_.text, v4((0.55, 0.78, 1.0, 1.0)))
                imgui.text_wrapped(k)
                imgui.pop_style_color()
                imgui.table_next_column()
                imgui.text_wrapped(v)
        imgui.end_table()
    imgui.end()
    if opened is False:
        ui.show_help = False


def browse(ui: UiState, st: AppState, kind: str) -> None:
    """Open the system's file dialog for an ``asf`` or ``amc`` (polled by :func:`poll_dialog`)."""
    try:
        from imgui_bundle import portable_file_dialogs as pfd

        start = os.path.dirname(ui.asf_path if kind == "asf" else (ui.amc_path or ui.asf_path)) or os.getcwd()
        ui.dialog = (kind, pfd.open_file("Open " + ("skeleton" if kind == "asf" else "motion"), start, FILTERS[kind]))
    except Exception as exc:  # no dialog program (zenity, kdialog) on this system
        st.info(f"no file dialog on this system ({exc}); type a path instead")


def poll_dialog(ui: UiState, st: AppState) -> None:
    if ui.dialog is None:
        return
    kind, dlg = ui.dialog
    try:
        if not dlg.ready(0):
            return
        res = dlg.result()
    except Exception:  # the dialog process died
        res = []
    ui.dialog = None
    if not res:
        return
    if kind == "asf":
        ui.asf_path = res[0]
        run_command(st, C.load_skeleton_file, res[0], now=time.time(), kept=True)
    else:
        ui.amc_path = res[0]
        run_command(st, C.load_amc_file, res[0], None, now=time.time(), kept=True)

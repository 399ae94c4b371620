"""Pop-ups and file dialogs: "save pose as", the mouse-and-keys help, the native file dialog."""

from __future__ import annotations

import os
import time

from imgui_bundle import imgui

from ikpose.app import commands as C
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import v4
from ikpose.app.input import BINDINGS
from ikpose.app.state import AppState

FILTERS = {"asf": ["Acclaim skeleton", "*.asf", "All files", "*"], "amc": ["Acclaim motion", "*.amc", "All files", "*"]}


def save_popup(ui: UiState, st: AppState) -> None:
    if ui.open_save:
        imgui.open_popup("Save pose as AMC")
        ui.open_save = False
    if imgui.begin_popup_modal("Save pose as AMC", None, imgui.WindowFlags_.always_auto_resize)[0]:
        imgui.text("File:")
        imgui.set_next_item_width(420)
        _, ui.save_path = imgui.input_text("##savepath", ui.save_path)
        if imgui.button("Save", imgui.ImVec2(100, 0)):
            C.save_pose(st, ui.save_path, now=time.time())
            imgui.close_current_popup()
        imgui.same_line()
        if imgui.button("Cancel", imgui.ImVec2(100, 0)):
            imgui.close_current_popup()
        imgui.end_popup()


def help_window(ui: UiState, st: AppState) -> None:
    if not ui.show_help:
        return
    x, y, w, h = st.viewport
    imgui.set_next_window_pos(imgui.ImVec2(x + w / 2, y + h / 2), imgui.Cond_.appearing, imgui.ImVec2(0.5, 0.5))
    imgui.set_next_window_size(imgui.ImVec2(min(620, w - 20), 0), imgui.Cond_.appearing)
    ok, opened = imgui.begin("Mouse and keys", True, imgui.WindowFlags_.no_saved_settings | imgui.WindowFlags_.no_collapse)
    if ok and imgui.begin_table("bindings", 2, imgui.TableFlags_.row_bg | imgui.TableFlags_.sizing_stretch_prop):
        for k, v in BINDINGS:
            imgui.table_next_row()
            imgui.table_next_column()
            imgui.text_colored(v4((0.55, 0.78, 1.0, 1.0)), k)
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
        C.load_skeleton_file(st, res[0], now=time.time())
    else:
        ui.amc_path = res[0]
        C.load_amc_file(st, res[0], None, now=time.time())

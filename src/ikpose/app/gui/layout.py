"""The fixed layout of the window, so nothing floats over the 3D view: a menu bar; the
Skeleton panel on the left (files, units, the bone tree); the Inspector on the right
(Solver, Handles, Bone / FK, Stats, Compare, Animation, Record); the 3D view in between, with an error
banner at its top and a status line at its bottom; with an animation, the timeline strip
under it. Panels are toggled from the View menu; the view grows to fill.
"""

from __future__ import annotations

import math

from imgui_bundle import imgui

from ikpose.app.gui.panels.dialogs import browse, help_window, poll_dialog, save_popup
from ikpose.app.gui.panels.inspector import inspector
from ikpose.app.gui.panels.menu import menu_bar
from ikpose.app.gui.panels.overlays import error_banner, view_overlays
from ikpose.app.gui.panels.record import toggle_record
from ikpose.app.gui.panels.skeleton import skeleton_panel
from ikpose.app.gui.panels.timeline import HEIGHT as TIMELINE_H
from ikpose.app.gui.panels.timeline import timeline_strip
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import panel_widths
from ikpose.app.state import AppState

_FIXED = (imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize | imgui.WindowFlags_.no_collapse
          | imgui.WindowFlags_.no_title_bar | imgui.WindowFlags_.no_saved_settings)


def view_rect(ui: UiState, w: int, h: int, timeline: bool = False) -> tuple[int, int, int, int]:
    """Window rect (x, y-top, w, h) of the 3D view for this frame (with a ``timeline``, the
    strip's height below it is not the view's)."""
    ui.menu_h = imgui.get_frame_height()
    lw, rw = panel_widths(w)
    x0 = lw if ui.show_left else 0
    x1 = w - (rw if ui.show_right else 0)
    y0 = int(math.ceil(ui.menu_h))
    y1 = h - (TIMELINE_H if timeline else 0)
    return (int(x0), y0, max(int(x1 - x0), 1), max(int(y1 - y0), 1))


def draw_ui(ui: UiState, st: AppState) -> None:
    """Every panel, overlay and pop-up of this frame."""
    if st.skeleton_path != ui.paths_for:  # another skeleton: the default file names follow it
        ui.follow_skeleton(st)
    menu_bar(ui, st)
    w, h = st.window
    top = int(math.ceil(ui.menu_h))
    lw, rw = panel_widths(w)
    if ui.show_left:
        imgui.set_next_window_pos(imgui.ImVec2(0, top))
        imgui.set_next_window_size(imgui.ImVec2(lw, h - top))
        imgui.begin("Skeleton##panel", None, _FIXED)
        skeleton_panel(ui, st)
        imgui.end()
    if ui.show_right:
        imgui.set_next_window_pos(imgui.ImVec2(w - rw, top))
        imgui.set_next_window_size(imgui.ImVec2(rw, h - top))
        # a scrollbar always there: opening a section never narrows the panel under the cursor
        imgui.begin("Inspector##panel", None, _FIXED | imgui.WindowFlags_.always_vertical_scrollbar)
        inspector(ui, st)
        imgui.end()
    if st.timeline is not None:
        x, y, vw, vh = st.viewport
        timeline_strip(ui, st, (x, y + vh, vw, TIMELINE_H))
    view_overlays(ui, st)
    error_banner(ui, st)
    save_popup(ui, st)
    help_window(ui, st)
    poll_dialog(ui, st)


def run_action(ui: UiState, st: AppState, name: str) -> None:
    """A GUI action a key asked for (see :data:`ikpose.app.input.BINDINGS`)."""
    if name == "save":
        ui.open_save = True
    elif name == "help":
        ui.show_help = not ui.show_help
    elif name == "gizmo":
        ui.show_gizmo = not ui.show_gizmo
    elif name == "open":
        browse(ui, st, "asf")
    elif name == "record":
        toggle_record(ui, st)

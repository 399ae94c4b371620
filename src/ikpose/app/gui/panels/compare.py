"""The Compare panel: the racing methods, their iterations, time and error, and the error
curves side by side."""

from __future__ import annotations

import numpy as np
from imgui_bundle import imgui, implot

from ikpose.app import commands as C
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import (
    button_width,
    combo_label,
    flow,
    fmt_err,
    fmt_ms,
    hint,
    label_room,
    method_label,
    run_command,
    setup_error_plot,
    v4,
)
from ikpose.app.state import AppState
from ikpose.solvers.methods import methods


def compare_panel(ui: UiState, st: AppState) -> None:
    c = st.compare
    ch, v = imgui.checkbox("ghost overlay", c.overlay)
    if ch:
        C.set_overlay(st, v)
    flow(button_width("Restart race"))
    if imgui.button("Restart race"):
        C.compare_restart(st)
    flow(button_width("Exit"))
    if imgui.button("Exit"):
        C.compare_stop(st)
        return
    for i, r in enumerate(c.runs):  # each view's method: a colour swatch and a combo
        imgui.color_button(f"##swatch{i}", v4(C.run_colour(st, i)), imgui.ColorEditFlags_.no_tooltip,
                           imgui.ImVec2(imgui.get_frame_height(), imgui.get_frame_height()))
        imgui.same_line()
        # room for the "aids" checkbox after the combo: its box, its label, the gap before it
        imgui.set_next_item_width(-(imgui.get_frame_height() + label_room("aids") + imgui.get_style().item_spacing.x))
        if imgui.begin_combo(f"##run{i}", combo_label(r.method)):
            for m in methods():
                if imgui.selectable(m.label, m.key == r.method)[0]:
                    run_command(st, C.set_run_method, i, m.key)
            imgui.end_combo()
        imgui.same_line()
        ch, v = imgui.checkbox(f"aids##run{i}", r.aids)
        if imgui.is_item_hovered():
            imgui.set_tooltip("the posing aids for this view (off: the bare method)")
        if ch:
            C.set_run_aids(st, i, v)
    if imgui.begin_table("runs", 4, imgui.TableFlags_.row_bg | imgui.TableFlags_.sizing_stretch_prop):
        for name, wgt in (("view", 0.8), ("iterations", 1.4), ("ms", 1.0), ("error", 1.3)):
            imgui.table_setup_column(name, 0, wgt)
        imgui.table_headers_row()
        for i, r in enumerate(c.runs):  # the view's number in its method's colour (the swatches above)
            imgui.table_next_row()
            imgui.table_next_column()
            imgui.text_colored(v4(C.run_colour(st, i)), f"{i + 1}")
            imgui.table_next_column()
            imgui.text(f"{r.stats.total_iterations}")
            imgui.table_next_column()
            imgui.text(fmt_ms(r.stats.time_ms))
            imgui.table_next_column()
            imgui.text(fmt_err(r.stats.error))
        imgui.end_table()
    if imgui.button("+ add solver"):
        C.add_run(st)
    if len(c.runs) > 2:
        flow(button_width("- remove last"))
        if imgui.button("- remove last"):
            C.remove_run(st)
    longest = max((len(r.stats.history) for r in c.runs), default=0)
    if longest < 2:
        hint("error against iteration: drag a target to start the race")
    elif implot.begin_plot("error vs iteration##cmp", imgui.ImVec2(-1, 190), implot.Flags_.no_legend):
        # no legend: the curves have the colours of the swatches above (a legend of long method
        # names covers a narrow plot)
        setup_error_plot(longest)
        for i, r in enumerate(c.runs):
            hist = np.maximum(np.asarray(r.stats.history, dtype=float), 1e-12)
            if len(hist):
                implot.plot_line(f"{method_label(r.method, short=True)}##{i}", np.arange(len(hist), dtype=float), hist,
                                 implot.Spec(line_color=v4(C.run_colour(st, i)), line_weight=2.0))
        implot.end_plot()

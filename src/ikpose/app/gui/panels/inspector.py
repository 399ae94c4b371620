"""The Inspector (right): Solver, Handles, Stats, Bone (FK), Pose, Record, and Compare when on;
plus the Handles, Stats, Bone and Pose panels themselves (each a few lines)."""

from __future__ import annotations

import math
import time

import numpy as np
from imgui_bundle import imgui, implot

from ikpose.app import commands as C
from ikpose.app.gui.panels.compare import compare_panel
from ikpose.app.gui.panels.dialogs import save_choice
from ikpose.app.gui.panels.posing import posing_panel
from ikpose.app.gui.panels.record import record_panel
from ikpose.app.gui.panels.solver import solver_panel
from ikpose.app.gui.panels.timeline import animation_panel
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import (
    button_width,
    flow,
    fmt_err,
    fmt_ms,
    heading,
    hint,
    label_room,
    method_label,
    run_command,
    setup_error_plot,
    shown_value,
    v4,
)
from ikpose.app.state import AppState
from ikpose.core.skeleton import DofKind
from ikpose.render.scene import DEFAULT_STYLE


def section(ui: UiState, name: str, default_open: bool = True) -> bool:
    """A collapsing header; one named in ``ui.reveal`` opens (once)."""
    if name in ui.reveal:
        ui.reveal.discard(name)
        imgui.set_next_item_open(True)
    return imgui.collapsing_header(name, imgui.TreeNodeFlags_.default_open if default_open else 0)


def inspector(ui: UiState, st: AppState) -> None:
    if st.compare.enabled and section(ui, "Compare"):
        compare_panel(ui, st)
    if section(ui, "Solver"):
        solver_panel(ui, st)
    if section(ui, "Handles"):
        handles_panel(ui, st)
    if section(ui, "Posing"):
        posing_panel(ui, st)
    if section(ui, "Stats"):
        stats_panel(ui, st)
    if section(ui, "Bone (FK)"):
        bone_panel(ui, st)
    if section(ui, "Pose", default_open=False):
        pose_panel(ui, st)
    if section(ui, "Animation", default_open=st.timeline is not None):
        animation_panel(ui, st)
    if section(ui, "Record", default_open=ui.rec.active):
        record_panel(ui, st)


def handles_panel(ui: UiState, st: AppState) -> None:
    if not st.handles:
        hint("No handles. Click and drag a bone; P pins one.")
    remove = None
    if st.handles and imgui.begin_table("handles", 4, imgui.TableFlags_.sizing_stretch_prop | imgui.TableFlags_.row_bg):
        imgui.table_setup_column("bone", 0, 2.0)
        imgui.table_setup_column("kind", 0, 1.2)
        imgui.table_setup_column("weight", 0, 1.8)
        imgui.table_setup_column("", 0, 0.6)
        imgui.table_headers_row()  # the labels of the columns: the weight sliders' label
        for i, g in enumerate(st.handles):
            imgui.table_next_row()
            imgui.table_next_column()
            col = DEFAULT_STYLE.pinned if g.pinned else DEFAULT_STYLE.effector
            imgui.text_colored(v4(col), g.bone)
            imgui.table_next_column()
            imgui.text(("pinned" if g.pinned else "target") if g.target is not None else "turn")
            imgui.table_next_column()
            imgui.set_next_item_width(-1)
            ch, v = imgui.slider_float(f"##w{i}", g.effective_weight, 0.01, 1000.0, "%.3g",
                                       imgui.SliderFlags_.logarithmic)
            if ch:
                C.set_handle_weight(st, g.bone, v)
            imgui.table_next_column()
            if imgui.small_button(f"x##g{i}"):
                remove = g.bone
        imgui.end_table()
    if remove:
        C.remove_handle(st, remove)
    if st.handles and imgui.button("Clear all handles"):
        C.clear_handles(st)
    if st.effector:
        g = st.handle_for(st.effector)
        label = "Unpin selected (P)" if (g and g.pinned) else "Pin selected (P)"
        if st.handles:
            flow(button_width(label))
        if imgui.button(label):
            C.toggle_pin(st, st.effector)


def plotted_history(ui: UiState, stats) -> np.ndarray:
    """The error curve the Stats panel plots: the solve's, or while a new solve has only its
    first error, the last complete one; nothing once the stats were cleared (reset, undo)."""
    hist = np.asarray(stats.history, dtype=float)
    if not stats.reason:
        ui.last_history = np.zeros(0)
    elif len(hist) >= 2:
        ui.last_history = hist
    return hist if len(hist) >= 2 else ui.last_history


def stats_panel(ui: UiState, st: AppState) -> None:
    s = st.stats
    recent = list(ui.frame_ms)[-60:]
    fms = float(np.median(recent)) if recent else 0.0
    imgui.text(f"{st.fps:5.1f} fps   frame {fms:5.2f} ms")
    flow(imgui.calc_text_size(f"solver {fmt_ms(s.time_ms)} ms").x)
    imgui.text(f"solver {fmt_ms(s.time_ms)} ms")
    status = s.reason or "idle"
    col = (0.45, 0.85, 0.45, 1) if s.converged else (0.95, 0.75, 0.30, 1) if s.reason else (0.6, 0.6, 0.6, 1)
    imgui.text_colored(v4(col), f"{status}")
    imgui.same_line()
    imgui.push_text_wrap_pos(0.0)
    imgui.text(f"{s.iterations} it this frame, {s.total_iterations} in solve, error {fmt_err(s.error)}")
    imgui.pop_text_wrap_pos()
    hist = plotted_history(ui, s)
    if len(hist) < 2:
        hint("Drag a bone: the error of each iteration is plotted here.")
    elif implot.begin_plot("##err", imgui.ImVec2(-1, 150)):
        setup_error_plot(len(hist))
        y = np.maximum(hist, 1e-12)
        implot.plot_line(method_label(st.method, short=True), np.arange(len(y), dtype=float), y,
                         implot.Spec(line_color=v4(DEFAULT_STYLE.effector), line_weight=2.0))
        implot.end_plot()


def bone_panel(ui: UiState, st: AppState) -> None:
    """The selected bone's dofs as sliders within their limits (forward kinematics)."""
    skel = st.skeleton
    if st.effector is None:
        hint("Select a bone to edit its dofs.")
        return
    b = skel.index(st.effector)
    sl = skel.dof_slice(b)
    heading(ui, st.effector)
    if sl.stop == sl.start:
        imgui.text_disabled("this bone has no dofs")
    for d in range(sl.start, sl.stop):
        kind = DofKind(int(skel.layout.kind[d]))
        lo, hi = skel.limits[d]
        v = float(st.pose.dofs[d])
        imgui.set_next_item_width(-label_room("rx", "tx", "l"))
        if kind.is_rotation:
            lo_d = math.degrees(lo) if math.isfinite(lo) else -180.0
            hi_d = math.degrees(hi) if math.isfinite(hi) else 180.0
            ch, nv = imgui.slider_float(f"{kind.token}##dof{d}", shown_value(math.degrees(v)), lo_d, hi_d, "%.1f deg")
            nv = math.radians(nv)
        else:
            span = 10.0 * max(1.0, abs(v))
            ch, nv = imgui.slider_float(f"{kind.token}##dof{d}", v, lo if math.isfinite(lo) else -span,
                                        hi if math.isfinite(hi) else span, "%.3f")
        if imgui.is_item_activated():
            C.begin_edit(st, f"edit {skel.dof_names()[d]}")
        if ch:
            C.set_dof(st, d, nv)
    if sl.stop > sl.start:
        stiff = C.stiffness_of(st, st.effector)
        imgui.set_next_item_width(-label_room("stiffness"))
        ch, nv = imgui.slider_float("stiffness", stiff, 0.0, 10.0, "%.2f")
        if imgui.is_item_hovered():
            imgui.set_tooltip("how much the posture pull holds this bone (spine stiffer than limbs by default)")
        if ch:
            C.set_stiffness(st, st.effector, nv)
    e = st.fk().ends[b]
    hint(f"end  {e[0]:.3f}  {e[1]:.3f}  {e[2]:.3f}")


def pose_panel(ui: UiState, st: AppState) -> None:
    if imgui.button("Reset to rest"):
        C.reset_rest(st)
    flow(button_width("Reset to AMC frame"))
    if imgui.button("Reset to AMC frame"):
        C.reset_frame(st)
    saved_run = save_choice(ui, st)
    imgui.set_next_item_width(-(button_width("Save AMC") + imgui.get_style().item_spacing.x))
    _, ui.save_path = imgui.input_text("##save", ui.save_path)
    imgui.same_line()
    if imgui.button("Save AMC"):
        run_command(st, C.save_pose, ui.save_path, now=time.time(), run=saved_run)
    hint(f"undo steps: {len(st.history)}   redo: {st.history.redo_count}")

"""What is drawn over the 3D view: compare labels, the status line, the role legend, and the
error banner."""

from __future__ import annotations

import time

from imgui_bundle import imgui

from ikpose.app import commands as C
from ikpose.app.gui.panels.gizmo import draw_gizmo
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import STATUS_SECONDS, fmt_err, fmt_ms, heading, method_label, u32
from ikpose.app.state import AppState, Mode
from ikpose.render.scene import DEFAULT_STYLE
from ikpose.solvers import warmup

_BOX = (0.06, 0.065, 0.075)


def view_overlays(ui: UiState, st: AppState) -> None:
    draw_gizmo(ui, st)
    dl = imgui.get_background_draw_list()
    c = st.compare
    if c.enabled and c.runs:
        _compare_labels(st, dl)
    _status_line(ui, st, dl)
    if not c.enabled:
        _legend(st, dl)


def _compare_labels(st: AppState, dl) -> None:
    c = st.compare
    rects = C.view_rects(st)
    yy = rects[0][1] + 10
    for i, r in enumerate(c.runs):
        x, y, w, h = rects[0] if c.overlay else rects[i]
        yy = yy if c.overlay else y + 10
        head = C.run_label(st, i)
        s = r.stats
        ms = fmt_ms(s.time_ms)
        parts = [f"{s.total_iterations} it", *([f"{ms} ms"] if ms != "-" else []), f"err {fmt_err(s.error)}", s.reason]
        if c.overlay:
            lines = wrap_parts([f"{head}:", *parts], "   ", w - 46)
        else:  # the method on top, the figures under it, wrapped to the view's width
            lines = [head] + wrap_parts(parts, "   ", w - 46)
        tw = max(imgui.calc_text_size(t).x for t in lines)
        box_h = 18 * len(lines) + 4
        dl.push_clip_rect(imgui.ImVec2(x, y), imgui.ImVec2(x + w, y + h), True)
        dl.add_rect_filled(
            imgui.ImVec2(x + 8, yy - 4), imgui.ImVec2(x + 26 + tw + 10, yy + box_h), u32(_BOX, 0.78), 5.0
        )
        dl.add_rect_filled(imgui.ImVec2(x + 14, yy + 3), imgui.ImVec2(x + 22, yy + 11), u32(C.run_colour(st, i)), 2.0)
        for k, t in enumerate(lines):
            col = (0.95, 0.95, 0.97, 1) if k == 0 else (0.75, 0.77, 0.80, 1)
            dl.add_text(imgui.ImVec2(x + 28, yy - 1 + 18 * k), u32(col), t)
        dl.pop_clip_rect()
        yy += box_h + 6
    for x, y, _w, h in rects[1:]:
        dl.add_line(imgui.ImVec2(x - 1, y), imgui.ImVec2(x - 1, y + h), u32((0.05, 0.05, 0.06, 1)), 2.0)


def _status_line(ui: UiState, st: AppState, dl) -> None:
    """The line at the bottom of the view: effector and chain, pins, method, hover, notices."""
    x, y, w, h = st.viewport
    parts = [] if warmup.ready() else ["compiling solvers (first run, about half a minute)..."]
    if st.effector:
        cl = st.settings.chain_length
        parts.append(f"effector {st.effector}  |  chain {'to root' if cl is None else cl}"
                     + ("" if st.aids else "  |  bare method (no posing aids)"))
    else:
        parts.append("click a bone to select it, drag to move its target")
    if st.pinned:
        parts.append(f"pins: {', '.join(st.pinned)}")
    if st.notes and st.handles:  # in short (the Posing panel has the full notes)
        missing = [w for w, key in (("poles", "poles"), ("posture pull", "posture")) if any(key in n for n in st.notes)]
        parts.append(f"{method_label(st.method, short=True)}: no {' or '.join(missing) or 'aids'}")
    parts.append(method_label(st.method) + (" (incremental)" if st.mode is Mode.INCREMENTAL else ""))
    if st.hover and st.hover != st.effector:
        parts.append(f"hover {st.hover}")
    if st.status != ui.status[0]:
        ui.status = (st.status, time.time())
    if st.status and time.time() - ui.status[1] < STATUS_SECONDS:  # a notice fades out
        parts.append(st.status)
    lines = wrap_parts(parts, "   \u2022   ", w - 28)
    ty = y + h - 26 - 20 * (len(lines) - 1)
    tw = max(imgui.calc_text_size(t).x for t in lines)
    dl.add_rect_filled(imgui.ImVec2(x + 8, ty - 3), imgui.ImVec2(x + 20 + tw, y + h - 7), u32(_BOX, 0.72), 5.0)
    dl.push_clip_rect(imgui.ImVec2(x, y), imgui.ImVec2(x + w, y + h), True)
    for k, t in enumerate(lines):
        dl.add_text(imgui.ImVec2(x + 14, ty + 20 * k), u32((0.86, 0.88, 0.92, 1)), t)
    dl.pop_clip_rect()


def wrap_parts(parts, sep: str, width: float) -> list[str]:
    """``parts`` joined by ``sep`` into as few lines as fit ``width`` pixels (a part wider
    than that gets a line of its own)."""
    lines: list[str] = []
    for p in parts:
        if lines and imgui.calc_text_size(lines[-1] + sep + p).x <= width:
            lines[-1] += sep + p
        else:
            lines.append(p)
    return lines or [""]


def _legend(st: AppState, dl) -> None:
    """The role colours, top right of the view."""
    x, y, w, h = st.viewport
    items = [("effector", DEFAULT_STYLE.effector), ("chain", DEFAULT_STYLE.chain),
             ("pinned", DEFAULT_STYLE.pinned), ("target", DEFAULT_STYLE.target_marker)]
    lx = x + w - 92
    ly = y + 10
    dl.add_rect_filled(imgui.ImVec2(lx - 8, ly - 5), imgui.ImVec2(x + w - 8, ly + 4 * 19 + 2), u32(_BOX, 0.60), 5.0)
    for k, (name, col) in enumerate(items):
        yy = ly + 19 * k
        dl.add_circle_filled(imgui.ImVec2(lx + 5, yy + 8), 5.0, u32(col))
        dl.add_text(imgui.ImVec2(lx + 16, yy), u32((0.85, 0.86, 0.9, 1)), name)


def error_banner(ui: UiState, st: AppState) -> None:
    """The newest error in a red box at the top of the view, until dismissed."""
    errs = [m for m in st.messages if m.kind == "error"]
    if not errs or errs[-1] is ui.dismissed:
        return
    msg = errs[-1]
    x, y, w, h = st.viewport
    w = max(w - 110, 200)  # leave the legend in the top-right corner visible
    imgui.set_next_window_pos(imgui.ImVec2(x + 12, y + 12))
    imgui.set_next_window_size(imgui.ImVec2(max(w - 24, 100), 0))
    imgui.push_style_color(imgui.Col_.window_bg, u32((0.55, 0.12, 0.14, 0.96)))
    flags = imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_saved_settings
    imgui.begin("##error_banner", None, flags)
    heading(ui, "Could not complete that")
    imgui.push_text_wrap_pos(max(w - 110, 100))
    imgui.text_wrapped(msg.text)
    imgui.pop_text_wrap_pos()
    if msg.kept:
        imgui.text_disabled("The skeleton and pose were left as they were.")
    imgui.same_line(max(w - 110, 100))
    if imgui.button("Dismiss"):
        ui.dismissed = msg
    imgui.end()
    imgui.pop_style_color()

"""Small imgui helpers shared by the panels: colours, headings, number formats, the error plot."""

from __future__ import annotations

import math

from imgui_bundle import imgui, implot

from ikpose.app.commands import attempt
from ikpose.app.gui.ui import UiState

STATUS_SECONDS = 4.0  # how long a status notice ("undid drag lhand") stays in the status line
LEFT_W = 250  # side panel widths at 1280 pixels and wider; narrower windows shrink them
RIGHT_W = 350


def run_command(st, fn, *args, kept: bool = False, **kw):
    """THE way a panel, the menu or a dialog runs an app command ``fn(st, *args, **kw)``: an
    :class:`~ikpose.errors.IkposeError` it raises shows in the banner (``kept``: until
    dismissed, for a load), as for the keys (:func:`ikpose.app.commands.attempt`). Returns
    ``fn``'s result, or None after an error."""
    return attempt(st, fn, *args, kept=kept, **kw)


def panel_widths(window_w: int) -> tuple[int, int]:
    """Left and right panel widths for a window ``window_w`` wide (the 3D view keeps at
    least about half of a small window)."""
    f = min(1.0, window_w / 1280.0)
    return int(max(170, LEFT_W * f)), int(max(230, RIGHT_W * f))


def shown_value(v: float, decimals: int = 1) -> float:
    """``v`` as a widget shows it, with a value that rounds to zero shown as 0 (never "-0 deg")."""
    return 0.0 if round(float(v), decimals) == 0 else float(v)


#: the twist's drag speed, degrees per pixel (a slider over -180..180 gave 80 degrees for 60 pixels)
TWIST_DEG_PER_PX = 0.25


def v4(c, a=None):
    """An ImVec4 from an RGB(A) tuple of floats in 0..1."""
    alpha = a if a is not None else (c[3] if len(c) > 3 else 1.0)
    return imgui.ImVec4(float(c[0]), float(c[1]), float(c[2]), float(alpha))


def u32(c, a=None):
    return imgui.color_convert_float4_to_u32(v4(c, a))


def heading(ui: UiState, text: str) -> None:
    if ui.font_bold is not None:
        imgui.push_font(ui.font_bold, 15.0)
    imgui.text(text)
    if ui.font_bold is not None:
        imgui.pop_font()


def hint(text: str) -> None:
    """Greyed text wrapped at the panel's edge (never clipped)."""
    imgui.push_text_wrap_pos(0.0)
    imgui.text_disabled(text)
    imgui.pop_text_wrap_pos()


def button_width(label: str) -> float:
    """Width of a button labelled ``label`` (the part before ``##``)."""
    return imgui.calc_text_size(label.split("##")[0]).x + 2.0 * imgui.get_style().frame_padding.x


def label_room(*labels: str) -> float:
    """Room the widest of ``labels`` needs right of a widget (for ``push_item_width(-room)``)."""
    widest = max((imgui.calc_text_size(t.split("##")[0]).x for t in labels), default=0.0)
    return widest + imgui.get_style().item_inner_spacing.x + 2.0


def flow(width: float) -> None:
    """Put the next item (``width`` wide) on the line of the last one if it fits before the
    window's (or table cell's) right edge, else start a new line: rows of buttons wrap in a
    narrow panel instead of running off its edge."""
    right = imgui.internal.get_current_window().work_rect.max.x
    if imgui.get_item_rect_max().x + imgui.get_style().item_spacing.x + width <= right:
        imgui.same_line()


def combo_label(key: str) -> str:
    """Method ``key``'s label for a combo box filling the rest of the line: the full label if
    it fits, else the short one."""
    room = imgui.get_content_region_avail().x - imgui.get_frame_height() - 2.0 * imgui.get_style().frame_padding.x
    full = method_label(key)
    return full if imgui.calc_text_size(full).x <= room else method_label(key, short=True)


def setup_error_plot(n: int) -> None:
    """Axes of an error-against-iteration plot of ``n`` points: whole-number iteration
    ticks, log error, legend in the top-right corner (the curves fall away from it)."""
    implot.setup_axes("iteration", "error", 0, implot.AxisFlags_.auto_fit)
    last = max(n - 1, 1)
    implot.setup_axis_limits(implot.ImAxis_.x1, 0.0, float(last), implot.Cond_.always)
    step = max(1, int(math.ceil(last / 8)))
    implot.setup_axis_ticks(implot.ImAxis_.x1, [float(v) for v in range(0, last + 1, step)])
    implot.setup_axis_scale(implot.ImAxis_.y1, implot.Scale_.log10)
    implot.setup_legend(implot.Location_.north_east)


def fmt_ms(ms: float) -> str:
    """Milliseconds, or "-" when not measured (a recorded solve shows iterations, not time)."""
    return f"{ms:.2f}" if math.isfinite(ms) else "-"


def fmt_err(e: float) -> str:
    if e is None or not math.isfinite(e):
        return "-"
    return f"{e:.2e}" if e < 0.01 else f"{e:.3f}"


def method_label(key: str, *, short: bool = False) -> str:
    """The catalogue label of method ``key`` (the key itself if unknown)."""
    from ikpose.solvers.methods import methods

    for m in methods():
        if m.key == key:
            return m.short if short else m.label
    return key

"""The Solver panel: the method, the mode, the settings every method shares, then the options
the method catalogue declares for the chosen method (no per-method code here)."""

from __future__ import annotations

import time

from imgui_bundle import imgui

from ikpose.app import commands as C
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import combo_label, flow, label_room
from ikpose.app.state import AppState, Mode
from ikpose.errors import IkposeError
from ikpose.solvers.methods import Option, get_method, methods


def _set(st: AppState, **kw) -> None:
    try:
        C.set_settings(st, **kw)
    except IkposeError as exc:  # from IKSettings.validated()
        st.error(str(exc), time.time())


def option_widget(st: AppState, opt: Option) -> None:
    """One catalogue option as a slider (and an "automatic" checkbox where it has one)."""
    value = getattr(st.settings, opt.field)
    if opt.auto:
        ch, auto = imgui.checkbox(opt.auto, value is None)
        if ch:
            _set(st, **{opt.field: None if auto else opt.manual})
        if value is None:
            return
    shown = opt.shown(value)
    if opt.integer:
        ch, v = imgui.slider_int(opt.label, int(shown), int(opt.low), int(opt.high))
    else:
        flags = imgui.SliderFlags_.logarithmic if opt.log else 0
        ch, v = imgui.slider_float(opt.label, float(shown), float(opt.low), float(opt.high), opt.fmt, flags)
    if opt.tooltip and imgui.is_item_hovered():
        imgui.set_tooltip(opt.tooltip)
    if ch:
        _set(st, **{opt.field: opt.stored(v)})


def _chain_bones_available(st: AppState) -> int:
    """Bones with dofs from the effector to the root (the longest chain there is)."""
    if not st.effector:
        return 0
    skel = st.skeleton
    return len({int(b) for b in skel.layout.bone[skel.chain_dofs(st.effector)]})


def solver_panel(ui: UiState, st: AppState) -> None:
    s = st.settings
    imgui.set_next_item_width(-1)
    if imgui.begin_combo("##method", combo_label(st.method)):
        for m in methods():
            if imgui.selectable(m.label, m.key == st.method)[0]:
                C.set_method(st, m.key)
        imgui.end_combo()
    if imgui.radio_button("Converge every frame", st.mode is Mode.CONVERGE):
        C.set_mode(st, Mode.CONVERGE)
    if imgui.radio_button("Incremental: one step / frame", st.mode is Mode.INCREMENTAL):
        C.set_mode(st, Mode.INCREMENTAL)
    try:
        options = get_method(st.method).options
    except IkposeError:
        options = ()
    # sliders fill the panel, their labels (the widest one's room) at their right
    imgui.push_item_width(-label_room("steps per frame", "max iterations", "restarts on stall", "tolerance (0=auto)",
                                      *(o.label for o in options)))
    if st.mode is Mode.INCREMENTAL:
        ch, v = imgui.slider_int("steps per frame", st.iterations_per_frame, 1, 20)
        if ch:
            C.set_iterations_per_frame(st, v)
    ch, v = imgui.slider_int("max iterations", s.max_iterations, 1, 500)
    if ch:
        _set(st, max_iterations=int(v))
    ch, v = imgui.slider_int("restarts on stall", s.restarts, 0, 5)
    if imgui.is_item_hovered():
        imgui.set_tooltip("when a solve gets stuck short of a reachable target, start again from a\n"
                          "perturbed pose (better success, but the pose can jump)")
    if ch:
        _set(st, restarts=int(v))
    n_chain = _chain_bones_available(st)
    to_root = s.chain_length is None
    ch, to_root_new = imgui.checkbox("chain to root", to_root)
    if ch:
        C.set_chain_length(st, None if to_root_new else max(1, n_chain or 3))
    if not to_root:
        flow(90 + label_room("bones"))
        imgui.set_next_item_width(90)
        ch, v = imgui.slider_int("bones##chain", s.chain_length, 1, max(n_chain, s.chain_length, 2))
        if ch:
            C.set_chain_length(st, v)
    tol = 0.0 if s.tolerance is None else s.tolerance
    ch, v = imgui.input_float("tolerance (0=auto)", tol, 0.0, 0.0, "%.5f")
    if ch:
        _set(st, tolerance=None if v <= 0 else float(v))
    ch, v = imgui.checkbox("joint limits", s.limits)
    if ch:
        _set(st, limits=v)
    flow(imgui.get_frame_height() + label_room("move root"))
    ch, v = imgui.checkbox("move root", s.root_translation or s.root_rotation)
    if imgui.is_item_hovered():
        imgui.set_tooltip("let the solver turn and move the root (the hips) too;\n"
                          "off: the character stays where it stands")
    if ch:
        _set(st, root_translation=v, root_rotation=v)
    for opt in options:
        option_widget(st, opt)
    imgui.pop_item_width()

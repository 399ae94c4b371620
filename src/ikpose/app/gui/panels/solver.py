"""The Solver panel: the method, the mode, the settings every method shares, then the options
the method catalogue declares for the chosen method (no per-method code here)."""

from __future__ import annotations

from imgui_bundle import imgui

from ikpose.app import commands as C
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import combo_label, label_room, run_command, shown_value
from ikpose.app.state import AppState, Mode
from ikpose.errors import IkposeError
from ikpose.solvers.methods import Option, get_method, methods


def option_widget(st: AppState, opt: Option) -> None:
    """One catalogue option as a slider (and an "automatic" checkbox where it has one)."""
    value = getattr(st.settings, opt.field)
    if opt.auto:
        ch, auto = imgui.checkbox(opt.auto, value is None)
        if ch:
            run_command(st, C.set_settings, **{opt.field: None if auto else opt.manual})
        if value is None:
            return
    shown = opt.shown(value)
    if opt.integer:
        ch, v = imgui.slider_int(opt.label, int(shown), int(opt.low), int(opt.high))
    else:
        flags = imgui.SliderFlags_.logarithmic if opt.log else 0
        value = shown_value(float(shown)) if opt.degrees else float(shown)  # no "-0.0 deg"
        ch, v = imgui.slider_float(opt.label, value, float(opt.low), float(opt.high),
                                   opt.widget_format(float(shown)), flags)
    if opt.tooltip and imgui.is_item_hovered():
        imgui.set_tooltip(opt.tooltip)
    if ch:
        run_command(st, C.set_settings, **{opt.field: opt.stored(v)})


def _chain_bones_available(st: AppState) -> int:
    """Bones with dofs from the effector to the root (the longest chain there is)."""
    if not st.effector:
        return 0
    skel = st.skeleton
    return len({int(b) for b in skel.layout.bone[skel.chain_dofs(st.effector)]})


CHAIN_LABELS = {"limb": "limb (up to the trunk)", None: "to the root"}


def chain_widget(st: AppState) -> None:
    """The handles' default chain: a limb, to the root, or a count of bones with dofs."""
    cur = st.settings.chain_length
    label = CHAIN_LABELS.get(cur, f"{cur} bones") if not isinstance(cur, int) else f"{cur} bones"
    imgui.set_next_item_width(-label_room("chain"))
    if imgui.begin_combo("chain", label):
        for spec, text in CHAIN_LABELS.items():
            if imgui.selectable(text, spec == cur)[0]:
                run_command(st, C.set_chain_length, spec)
        if imgui.selectable("count bones", isinstance(cur, int))[0] and not isinstance(cur, int):
            run_command(st, C.set_chain_length, max(1, C.chain_count(st) if st.effector else 3))
        imgui.end_combo()
    if imgui.is_item_hovered():
        imgui.set_tooltip("the bones a handle moves: a limb (hand -> clavicle, foot -> hip: the spine stays put),\n"
                          "every bone to the root, or a count ([ and ] change it, \\ toggles to the root)")
    if isinstance(cur, int):
        n_chain = _chain_bones_available(st)
        imgui.set_next_item_width(-label_room("bones"))
        ch, v = imgui.slider_int("bones##chain", cur, 1, max(n_chain, cur, 2))
        if ch:
            run_command(st, C.set_chain_length, v)


def solver_panel(ui: UiState, st: AppState) -> None:
    s = st.settings
    imgui.set_next_item_width(-1)
    if imgui.begin_combo("##method", combo_label(st.method)):
        for m in methods():
            if imgui.selectable(m.label, m.key == st.method)[0]:
                run_command(st, C.set_method, m.key)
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
            run_command(st, C.set_iterations_per_frame, v)
    ch, v = imgui.slider_int("max iterations", s.max_iterations, 1, 500)
    if ch:
        run_command(st, C.set_settings, max_iterations=int(v))
    ch, v = imgui.slider_int("restarts on stall", s.restarts, 0, 5)
    if imgui.is_item_hovered():
        imgui.set_tooltip("when a solve gets stuck short of a reachable target, start again from a\n"
                          "perturbed pose (better success, but the pose can jump)")
    if ch:
        run_command(st, C.set_settings, restarts=int(v))
    chain_widget(st)
    tol = 0.0 if s.tolerance is None else s.tolerance
    ch, v = imgui.input_float("tolerance (0=auto)", tol, 0.0, 0.0, "%.5f")
    if ch:
        run_command(st, C.set_settings, tolerance=None if v <= 0 else float(v))
    ch, v = imgui.checkbox("joint limits", s.limits)
    if ch:
        run_command(st, C.set_settings, limits=v)
    for opt in options:
        option_widget(st, opt)
    imgui.pop_item_width()

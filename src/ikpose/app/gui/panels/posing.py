"""The Posing panel: the aids, root motion, symmetric mode and mirror, preferred angles, the
selected handle's pole, twist and orientation hold, and the handles file (each widget one
command of :mod:`ikpose.app.commands`)."""

from __future__ import annotations

from imgui_bundle import imgui

from ikpose.app import commands as C
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import TWIST_DEG_PER_PX, button_width, flow, hint, label_room, run_command, shown_value
from ikpose.app.state import AppState
from ikpose.posing import RootMotion

ROOT_LABELS = {RootMotion.NONE: "hips stay", RootMotion.TRANSLATE: "hips move", RootMotion.ROTATE: "hips turn",
               RootMotion.BOTH: "hips move and turn"}


def posing_panel(ui: UiState, st: AppState) -> None:
    ch, v = imgui.checkbox("posing aids", st.aids)
    if imgui.is_item_hovered():
        imgui.set_tooltip("preferred angles (knees and elbows bend their natural way), automatic poles,\n"
                          "a posture pull toward the pose at the drag's start (nothing drifts);\n"
                          "off: the bare method, as in the solver comparison")
    if ch:
        C.set_aids(st, v)
    flow(imgui.get_frame_height() + label_room("natural body (learned)"))
    ch, v = imgui.checkbox("natural body (learned)", st.prior)
    if imgui.is_item_hovered():
        imgui.set_tooltip("whole-body mode: every handle moves the body down to the hips, and the spine,\n"
                          "legs and free arm respond as a person would (a pose prior learned from CMU mocap;\n"
                          "CMU-named skeletons only); pins, limits and the handles stay exact;\n"
                          "with the feet pinned, set root to 'hips move and turn' so the knees can bend")
    if ch:
        C.set_prior(st, v)
    flow(imgui.get_frame_height() + label_room("symmetric"))
    ch, v = imgui.checkbox("symmetric", st.symmetric)
    if imgui.is_item_hovered():
        imgui.set_tooltip("dragging a hand or foot moves the other side's mirrored, live")
    if ch:
        C.set_symmetric(st, v)
    imgui.set_next_item_width(-label_room("root"))
    if imgui.begin_combo("root", ROOT_LABELS[st.root_motion]):
        for m, label in ROOT_LABELS.items():
            if imgui.selectable(label, m is st.root_motion)[0]:
                run_command(st, C.set_root_motion, m)
        imgui.end_combo()
    if imgui.is_item_hovered():
        imgui.set_tooltip("how the root (the hips) may move when the handles pull;\n"
                          "drag the root bone itself to place the hips (pinned hands and feet stay)")
    if st.aids:
        imgui.set_next_item_width(-label_room("posture"))
        ch, v = imgui.slider_float("posture", st.posture, 0.0, 10.0, "%.2f")
        if imgui.is_item_hovered():
            imgui.set_tooltip("how strongly what need not move stays where it was (0: off)")
        if ch:
            C.set_posture(st, v)
    if imgui.button("Mirror pose"):
        run_command(st, C.mirror)
    flow(button_width("Set preferred"))
    if imgui.button("Set preferred"):
        run_command(st, C.set_preferred_angle)
    if imgui.is_item_hovered():
        imgui.set_tooltip("the knees' and elbows' bends in this pose become their preferred angles")
    flow(button_width("Assume preferred"))
    if imgui.button("Assume preferred"):
        run_command(st, C.assume_preferred_angle)
    for note in st.notes if st.handles else ():
        hint(note)
    handle_panel(st)
    imgui.set_next_item_width(-(button_width("Save") + button_width("Load") + 2 * imgui.get_style().item_spacing.x))
    _, ui.task_path = imgui.input_text("##taskpath", ui.task_path)
    imgui.same_line()
    if imgui.button("Save"):
        run_command(st, C.save_handles, ui.task_path)
    imgui.same_line()
    if imgui.button("Load"):
        run_command(st, C.load_handles, ui.task_path)
    hint("handles file (JSON): ikpose solve --task reads it")


def handle_panel(st: AppState) -> None:
    """The selected bone's handle: pole (automatic or placed), twist, orientation hold."""
    bone = st.effector
    g = st.handle_for(bone) if bone else None
    if g is None:
        hint("Drag or pin a hand or foot: its pole (violet) shows; drag the pole to turn the knee or elbow.")
        return
    imgui.text(f"handle {bone}")
    if C.has_bend(st, bone):
        imgui.same_line()
        imgui.text_disabled("pole placed" if g.pole is not None else "pole automatic")
        if g.pole is not None:
            flow(button_width("Auto pole"))
            if imgui.button("Auto pole"):
                run_command(st, C.set_pole, bone, None)
        imgui.set_next_item_width(-label_room("twist"))
        ch, v = imgui.drag_float("twist", shown_value(float(g.twist)), TWIST_DEG_PER_PX, -180.0, 180.0, "%.1f deg",
                                 imgui.SliderFlags_.always_clamp)
        if imgui.is_item_hovered():
            imgui.set_tooltip("drag sideways (a quarter degree a pixel); Ctrl+click to type a value")
        if ch:
            C.set_twist(st, bone, v)
    ch, v = imgui.checkbox("hold orientation", g.orientation is not None)
    if imgui.is_item_hovered():
        imgui.set_tooltip("the bone keeps its world orientation (a pinned foot does: it stays flat);\n"
                          "G shows a rotate gizmo to turn it")
    if ch:
        C.hold_orientation(st, bone, v)
    flow(button_width("Delete handle"))
    if imgui.button("Delete handle"):
        run_command(st, C.delete_handle, bone)
    if imgui.is_item_hovered():
        imgui.set_tooltip("Delete / X; a handle stays (pinned) when another bone is selected")

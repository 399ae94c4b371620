"""The Skeleton panel (left): open a skeleton (ASF or BVH) and a motion frame, the units, the
bone tree."""

from __future__ import annotations

import os
import time

from imgui_bundle import imgui

from ikpose.app import commands as C
from ikpose.app.gui.panels.dialogs import browse
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import button_width, flow, heading, hint, run_command, u32
from ikpose.app.state import AppState
from ikpose.render.scene import DEFAULT_STYLE


def bone_tree(ui: UiState, skel) -> list[tuple[int, int]]:
    """(bone, depth) in depth-first order, without recursion (cached per skeleton)."""
    if ui.bone_order is not None and ui.bone_order[0] is skel:
        return ui.bone_order[1]
    kids: dict[int, list[int]] = {}
    for i in range(1, skel.n_bones):
        kids.setdefault(int(skel.parents[i]), []).append(i)
    out, stack = [], [(0, 0)]
    while stack:
        b, d = stack.pop()
        out.append((b, d))
        for c in reversed(kids.get(b, [])):
            stack.append((c, d + 1))
    ui.bone_order = (skel, out)
    return out


def units_text(skel) -> str:
    """One line on the skeleton's units (the file's unit values where it has them)."""
    u = getattr(skel.source, "units", None)
    scale = f"{skel.metres_per_unit:.4f} m per unit"
    if u is None:
        return f"units: {scale}"
    return f"units: length x{u.length:g} ({scale}), angles in {u.angle}"


def motion_frame_row(ui: UiState, st: AppState, enter: bool) -> None:
    """The frame number (its - / + step through the loaded motion) and Load AMC."""
    imgui.set_next_item_width(90)
    changed, ui.amc_frame = imgui.input_int("frame", ui.amc_frame)
    same_file = st.motion is not None and st.motion_path and ui.amc_path.strip() == st.motion_path
    if changed and same_file and ui.amc_frame != st.frame:
        run_command(st, C.show_motion_frame, ui.amc_frame, now=time.time(), kept=True)
    flow(button_width("Load AMC"))
    if imgui.button("Load AMC") or enter:
        typed = ui.amc_frame != (st.frame if st.frame is not None else 1)
        run_command(st, C.load_motion_field, ui.amc_path, ui.amc_frame, now=time.time(), typed=typed, kept=True)


#: the open button's label: it opens an ASF or a BVH
OPEN_LABEL = "Open skeleton"


def skeleton_panel(ui: UiState, st: AppState) -> None:
    skel = st.skeleton
    ui.follow_motion(st)
    heading(ui, "Skeleton")
    hint(f"{skel.name or os.path.basename(st.skeleton_path)}: {skel.n_bones} bones, {skel.n_dofs} dofs")
    imgui.set_next_item_width(-1)
    enter, ui.asf_path = imgui.input_text("##asf", ui.asf_path, imgui.InputTextFlags_.enter_returns_true)
    if imgui.button(OPEN_LABEL) or enter:
        run_command(st, C.load_skeleton_file, ui.asf_path, now=time.time(), kept=True)
    flow(button_width("Browse..."))
    if imgui.button("Browse...##asf"):
        browse(ui, st, "asf")
    imgui.spacing()
    heading(ui, "Motion (start pose)")
    imgui.set_next_item_width(-(button_width("...") + imgui.get_style().item_spacing.x))
    enter, ui.amc_path = imgui.input_text("##amc", ui.amc_path, imgui.InputTextFlags_.enter_returns_true)
    imgui.same_line()
    if imgui.button("...##amc"):
        browse(ui, st, "amc")
    motion_frame_row(ui, st, enter)
    if st.motion is not None and len(st.motion):
        hint(f"frames {int(st.motion.frame_numbers[0])}..{int(st.motion.frame_numbers[-1])}; "
             "- / + step through them")
    hint(units_text(skel))
    imgui.separator()
    heading(ui, "Bones")
    imgui.same_line()
    imgui.text_disabled("(click: select)")
    imgui.begin_child("bones", imgui.ImVec2(0, 0), 0, imgui.WindowFlags_.horizontal_scrollbar)
    pinned = set(st.pinned)
    chain = {skel.names[b] for b in st.chain_bones()}
    for b, depth in bone_tree(ui, skel):
        name = skel.names[b]
        imgui.set_cursor_pos_x(8 + 10 * depth)
        if name == st.effector:
            col = DEFAULT_STYLE.effector
        elif name in pinned:
            col = DEFAULT_STYLE.pinned
        elif name in chain:
            col = DEFAULT_STYLE.chain
        else:
            col = None
        if col is not None:
            imgui.push_style_color(imgui.Col_.text, u32(col))
        label = name + ("  [pin]" if name in pinned else "")
        clicked, _ = imgui.selectable(f"{label}##b{b}", name == st.effector)
        if col is not None:
            imgui.pop_style_color()
        if imgui.is_item_hovered():
            C.hover_bone(st, name)
        if clicked:
            C.select(st, name)
    imgui.end_child()

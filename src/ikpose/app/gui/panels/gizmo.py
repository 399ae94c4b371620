"""The rotate gizmo (ImGuizmo, in imgui-bundle) on the selected bone, at its joint: with a
handle it turns the handle's orientation target about the joint (the IK solves to it);
without one it rotates the bone itself (FK). G shows or hides it."""

from __future__ import annotations

import numpy as np
from imgui_bundle import imgui, imguizmo

from ikpose.app import commands as C
from ikpose.app.gui.ui import UiState
from ikpose.app.state import AppState

gizmo = imguizmo.im_guizmo


def _m16(m: np.ndarray):
    return gizmo.Matrix16(np.asarray(m, float).T.flatten().tolist())  # ImGuizmo: column-major


def draw_gizmo(ui: UiState, st: AppState) -> None:
    """Draw the gizmo over the 3D view and apply a turn; ``ui.gizmo_busy`` says whether the
    mouse is on it (the view's own clicks then leave the bones alone)."""
    ui.gizmo_busy = False
    if not ui.show_gizmo or st.effector is None or st.compare.enabled:
        return
    skel = st.skeleton
    b = skel.index(st.effector)
    fk = st.fk()
    g = st.handle_for(st.effector)
    rot = np.asarray(g.orientation, float) if g is not None and g.orientation is not None else fk.R_world[b]
    where = fk.starts[b]  # the bone turns about its joint (a hand about the wrist)
    obj = np.eye(4)
    obj[:3, :3], obj[:3, 3] = rot, where
    x, y, w, h = st.viewport
    gizmo.set_drawlist(imgui.get_background_draw_list())
    gizmo.set_rect(float(x), float(y), float(w), float(h))
    m = _m16(obj)
    changed = gizmo.manipulate(_m16(st.camera.view_matrix()), _m16(st.camera.projection_matrix(w / max(h, 1))),
                               gizmo.OPERATION.rotate, gizmo.MODE.world, m)
    ui.gizmo_busy = bool(gizmo.is_over() or gizmo.is_using())
    if changed:
        new = np.array(m.values, float).reshape(4, 4).T[:3, :3]
        u, _, vt = np.linalg.svd(new)  # keep it a rotation (the gizmo's floats drift)
        new = u @ vt
        if gizmo.is_using() and not ui.gizmo_dragging:
            C.begin_turn(st, st.effector)
        ui.gizmo_dragging = True
        if g is not None:
            C.turn_handle(st, st.effector, new)
        else:
            C.rotate_bone(st, st.effector, new)
    if not gizmo.is_using():
        ui.gizmo_dragging = False

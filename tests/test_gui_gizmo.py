"""The rotate gizmo (ImGuizmo) in the real app (glfw null platform + EGL): imgui mouse events
on its ring turn a held hand's orientation target (the IK follows), or, on a bone without a
handle, the bone itself (FK); one undo step per turn."""

from __future__ import annotations

import pytest

from test_gui_recording import run_app_script

SCRIPT = """
import numpy as np
import glfw
from imgui_bundle import imgui
HANDLE = {handle!r}
def at(app, px, py):
    glfw.set_cursor_pos(app.window, px, py)
    imgui.get_io().add_mouse_pos_event(px, py)
def hook(app, frame):
    st, ui = app.state, app.ui
    if frame < 1:
        return
    b = st.skeleton.index({bone!r})
    if frame == 1:
        if HANDLE:
            C.select(st, {bone!r})
            C.set_target(st, {bone!r}, C.end_position(st, {bone!r}))
            C.hold_orientation(st, {bone!r}, True)
        else:
            C.select(st, {bone!r})
        where = st.fk().starts[b]  # the gizmo sits at the bone's joint, its pivot
        ui.show_gizmo = True
        x, y, w, h = st.viewport
        p, _ = st.camera.project(where[None], w, h)
        app._c, app._r, app._found, app._k = (p[0, 0] + x, p[0, 1] + y), 4.0, None, 0
        app._R0, app._undo0 = st.fk().R_world[b].copy(), None
        return
    cx, cy = app._c
    if app._found is None:  # walk out from the centre until the mouse is over a ring
        if ui.gizmo_busy and app._r > 6:
            app._found = app._r - 2.0
        else:
            app._r += 2.0
            at(app, cx + app._r, cy)
        return
    k, app._k = app._k, app._k + 1
    if k == 0:
        at(app, cx + app._found, cy)
        app._undo0 = len(st.history)
    elif k == 1:
        imgui.get_io().add_mouse_button_event(0, True)
    elif 2 <= k < 12:
        at(app, cx + app._found, cy - 2 * (k - 1))
    elif k == 12:
        imgui.get_io().add_mouse_button_event(0, False)
    elif k == 20:
        R = st.fk().R_world[b]
        turned = float(np.degrees(np.arccos(np.clip((np.trace(app._R0.T @ R) - 1) / 2, -1, 1))))
        goal = st.handle_for({bone!r})
        follow = -1.0
        if goal is not None and goal.orientation is not None:
            G = np.asarray(goal.orientation)
            follow = float(np.degrees(np.arccos(np.clip((np.trace(G.T @ R) - 1) / 2, -1, 1))))
        print("RESULT", turned, follow, len(st.history) - app._undo0, st.stats.reason, st.stats.error, flush=True)
"""


@pytest.mark.parametrize("bone, handle", [("lhand", True), ("lhumerus", False)], ids=["handle", "fk"])
def test_the_gizmo_turns_a_handle_or_a_bone(tmp_path, bone, handle):
    r = run_app_script(tmp_path, SCRIPT.format(bone=bone, handle=handle), 160)
    assert r.returncode == 0, r.stderr[-2000:]
    line = next((ln for ln in r.stdout.splitlines() if ln.startswith("RESULT")), None)
    assert line is not None, "the mouse never got over the gizmo: " + r.stdout[-1000:]
    turned, follow, undo_steps = (float(v) for v in line.split()[1:4])
    assert turned > 5.0  # the bone turned with the ring
    assert undo_steps == 1
    if handle:
        # the IK turns the hand with its target (within the wrist's limits, while its
        # position holds: a few degrees short of a large turn at most)
        assert 0 <= follow < 0.1 * turned, (turned, follow)

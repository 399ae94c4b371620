"""Input -> commands (pure, no GL): keyboard shortcuts carry the modifiers of their own
event, mouse gestures select, drag and move the camera."""

from __future__ import annotations

import numpy as np

from ikpose.app import commands as C
from ikpose.app import input as I
from ikpose.app import solving


def press(st, *keys, ist=None):
    ist = ist or I.InputState()
    I.handle(st, I.InputFrame(keys=tuple(keys)), ist)
    return ist


def hand_pixel(st, bone="lhand"):
    px, _ = C.bone_pixels(st)
    return px[st.skeleton.index(bone)]


def mouse_drag(st, start, end, steps=6):
    ist = I.InputState()
    x0, y0 = start
    frames = [I.InputFrame(pos=(x0, y0), down=(True, False, False), clicked=(True, False, False))]
    last = (x0, y0)
    for k in range(1, steps + 1):
        x, y = x0 + (end[0] - x0) * k / steps, y0 + (end[1] - y0) * k / steps
        frames.append(I.InputFrame(pos=(x, y), delta=(x - last[0], y - last[1]), down=(True, False, False)))
        last = (x, y)
    frames.append(I.InputFrame(pos=end, released=(True, False, False)))
    for f in frames:
        I.handle(st, f, ist)
        for _ in range(5):
            solving.advance(st)
    for _ in range(100):
        if not solving.advance(st):
            break


def test_mouse_drag_selects_and_moves_then_shortcuts_undo_redo(st):
    rest = st.pose.copy()
    x, y = hand_pixel(st)
    mouse_drag(st, (x, y), (x - 40, y - 60))
    assert st.effector == "lhand"
    moved = st.pose.copy()
    assert not np.allclose(moved.dofs, rest.dofs)
    press(st, I.KeyPress("z", ctrl=True))
    np.testing.assert_allclose(st.pose.dofs, rest.dofs)
    press(st, I.KeyPress("z", ctrl=True, shift=True))
    np.testing.assert_allclose(st.pose.dofs, moved.dofs)
    press(st, I.KeyPress("z", ctrl=True))
    press(st, I.KeyPress("y", ctrl=True))
    np.testing.assert_allclose(st.pose.dofs, moved.dofs)
    # a plain "z" (no Ctrl) is not undo
    press(st, I.KeyPress("z"))
    np.testing.assert_allclose(st.pose.dofs, moved.dofs)


def test_several_presses_in_one_frame_are_all_handled(st):
    x, y = hand_pixel(st)
    mouse_drag(st, (x, y), (x + 30, y - 30))
    rest_like = st.history.can_undo
    assert rest_like
    press(st, I.KeyPress("z", ctrl=True), I.KeyPress("z", ctrl=True, shift=True), I.KeyPress("z", ctrl=True))
    assert not st.history.can_undo and st.history.can_redo


def test_a_key_whose_command_is_refused_says_why_in_the_banner_and_the_next_keys_still_run(st):
    """A command raises a typed error; the keys show it (app.commands.attempt), never raise it."""
    assert st.timeline is None
    C.select(st, "lhand")
    press(st, I.KeyPress("i"), I.KeyPress("p"))  # I: no animation to key (refused); then P pins lhand
    err = [m for m in st.messages if m.kind == "error"]
    assert len(err) == 1 and err[0].text.startswith("no animation") and not err[0].kept
    assert st.pinned == ["lhand"]


def test_solver_cycle_pin_views_and_chain_keys(st):
    first = st.method
    press(st, I.KeyPress("tab"))
    assert st.method != first
    press(st, I.KeyPress("tab", shift=True))
    assert st.method == first
    C.select(st, "rfoot")
    press(st, I.KeyPress("p"))
    assert any(g.bone == "rfoot" and g.pinned for g in st.handles)
    press(st, I.KeyPress("p"))
    assert not any(g.bone == "rfoot" and g.pinned for g in st.handles)
    press(st, I.KeyPress("1"))
    front = st.camera.forward().copy()
    np.testing.assert_allclose(front, [0, 0, -1], atol=1e-6)  # looking at the face, along -z
    press(st, I.KeyPress("kp7"))
    assert st.camera.forward()[1] < -0.99  # top view looks down
    C.select(st, "lhand")
    press(st, I.KeyPress("["))
    n = st.settings.chain_length
    assert n is not None and n >= 1
    press(st, I.KeyPress("]"))
    assert st.settings.chain_length == n + 1
    press(st, I.KeyPress("\\"))
    assert st.settings.chain_length is None


def test_keys_ignored_while_typing(st):
    first = st.method
    I.handle(st, I.InputFrame(keys=(I.KeyPress("tab"),), ui_keyboard=True), I.InputState())
    assert st.method == first


def test_changing_the_chain_or_solver_after_a_drag_is_one_undo_step(st):
    C.select(st, "lhand")
    C.set_target(st, "lhand", C.end_position(st, "lhand") + np.array([25.0, -10.0, 0.0]), record=True)
    for _ in range(100):  # out of reach: the arm stretches toward it
        if not solving.advance(st):
            break
    dragged = st.pose.copy()
    n = len(st.history)
    for _ in range(6):  # a much shorter chain cannot hold that pose: solved again, it changes
        press(st, I.KeyPress("["))
    press(st, I.KeyPress("tab"))
    for _ in range(100):
        if not solving.advance(st):
            break
    assert not np.allclose(st.pose.dofs, dragged.dofs)
    assert len(st.history) == n + 1  # one step for the run of changes
    press(st, I.KeyPress("z", ctrl=True))
    np.testing.assert_allclose(st.pose.dofs, dragged.dofs)

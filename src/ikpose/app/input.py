"""Mouse and keys -> commands (pure: takes a plain :class:`InputFrame`, no GL or imgui).

The main loop fills an :class:`InputFrame` from imgui's IO each frame (imgui sees events
first: when it wants the mouse or the keyboard, the flags say so and the viewport ignores
them) and calls :func:`handle`.

Bindings (also shown by the Help panel, :data:`BINDINGS`):
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from ikpose.app import commands as C
from ikpose.app import timeline as T
from ikpose.app.state import AppState

BINDINGS = (
    ("Left click a bone", "select it as the end effector and drag its target (camera-facing plane)"),
    ("Ctrl + drag (or wheel while dragging)", "move the target in depth (toward / away from the camera)"),
    ("Hover + P", "pin / unpin the bone under the cursor (or the selected one)"),
    ("Delete / X", "delete the handle under the cursor (or the selected one's); selecting another bone keeps it"),
    ("Alt + LMB / Alt + MMB / Alt + RMB", "orbit / pan / dolly (Maya)"),
    ("MMB / Shift + MMB / wheel", "orbit / pan / zoom (Blender)"),
    ("RMB drag", "orbit (trackpad friendly)"),
    ("F", "frame the whole skeleton"),
    ("1 / 3 / 7 (keypad or top row)", "front / side (left) / top view; Ctrl: back / right / bottom"),
    ("[ / ]", "shorter / longer chain; \\ chain to the root and back to limb handles"),
    ("Drag a violet pole marker", "turn the knee or elbow of that leg or arm (Posing panel: twist, auto pole)"),
    ("Drag the root", "place the hips; pinned hands and feet stay (Posing panel: how the root may move)"),
    ("G", "rotate gizmo on the selected bone: turns its handle's orientation, or the bone itself (FK)"),
    ("N", "symmetric mode: a drag moves the other side's handle mirrored"),
    ("Ctrl+M", "mirror the pose left <-> right"),
    ("Tab / Shift + Tab", "next / previous solver"),
    ("M", "converge every frame / incremental (one step per frame)"),
    ("C", "compare mode on / off"),
    ("Ctrl+Z, Ctrl+Shift+Z or Ctrl+Y", "undo, redo"),
    ("Ctrl+S", "save the pose as AMC"),
    ("Ctrl+R", "start / stop recording the view to a video (Record panel: path, fps, size, panels)"),
    ("R / Shift+R", "reset to rest / to the loaded AMC frame: deletes every handle (one undo step)"),
    ("Esc", "deselect; cancel a drag"),
    ("I / Shift+I / Alt+I", "key the pose at the current frame / key the selected bone / delete the key"),
    ("Space", "play / pause the animation (loops at its fps)"),
    ("Left / Right, Shift+Left / Shift+Right", "previous / next frame, first / last frame"),
    ("Up / Down", "next / previous key"),
    ("F1", "this help"),
)


@dataclass
class InputFrame:
    """One frame of input, window pixels (origin top-left)."""

    pos: tuple[float, float] | None = None  # cursor, None if outside the window
    delta: tuple[float, float] = (0.0, 0.0)
    down: tuple[bool, bool, bool] = (False, False, False)  # left, right, middle
    clicked: tuple[bool, bool, bool] = (False, False, False)
    released: tuple[bool, bool, bool] = (False, False, False)
    wheel: float = 0.0
    ctrl: bool = False
    shift: bool = False
    alt: bool = False
    keys: tuple = ()  # KeyPress events this frame, in order

    ui_mouse: bool = False  # imgui wants the mouse
    ui_keyboard: bool = False  # imgui wants the keyboard (a text field is active)


@dataclass(frozen=True)
class KeyPress:
    """One key press with the modifiers held at that moment (from the window system's
    event, not from the per-frame key state, so a fast Ctrl+Z is never split)."""

    name: str  # "z", "f", "1", "kp1", "tab", "escape", "f1", "[", ...
    ctrl: bool = False
    shift: bool = False
    alt: bool = False


@dataclass
class InputState:
    """What persists between frames: the camera gesture in progress."""

    camera_drag: str | None = None  # orbit | pan | dolly
    actions: list = field(default_factory=list)  # UI requests for the main loop: "save", "help", ...


LEFT, RIGHT, MIDDLE = 0, 1, 2
ORBIT_SPEED = 0.008  # radians per pixel


def _in_view(state: AppState, pos) -> bool:
    return pos is not None and C.rect_at(state, *pos) is not None


def handle(state: AppState, inp: InputFrame, ist: InputState) -> None:
    """Turn one frame of input into commands on ``state`` (a command's
    :class:`~ikpose.errors.IkposeError` shows in the banner: :func:`~ikpose.app.commands.attempt`)."""
    C.attempt(state, _mouse, inp, ist)
    if not inp.ui_keyboard:
        _keys(state, inp, ist)


def _mouse(state: AppState, inp: InputFrame, ist: InputState) -> None:
    cam = state.camera
    pos = inp.pos
    # --- an active target drag owns the mouse until release
    if state.drag is not None:
        # this frame's motion first: the button may have been released after it (a fast
        # drag can move and release within one frame)
        if pos is not None and (inp.delta[0] or inp.delta[1]):
            C.move_drag(state, pos[0], pos[1], depth=inp.ctrl)
        if inp.wheel:
            C.drag_depth(state, -inp.wheel * 25.0)
        if inp.released[LEFT] or not inp.down[LEFT]:
            C.release_click(state)
        return
    # --- an active camera gesture owns it until its buttons are up
    if ist.camera_drag is not None:
        if not any(inp.down):
            ist.camera_drag = None
        else:
            _camera_motion(state, inp, ist.camera_drag)
            return
    if inp.ui_mouse or not _in_view(state, pos):
        if state.hover is not None:
            state.hover = None
        return
    C.hover(state, *pos)
    # --- start a gesture
    if inp.alt and inp.clicked[LEFT]:
        ist.camera_drag = "orbit"
    elif inp.alt and inp.clicked[MIDDLE]:
        ist.camera_drag = "pan"
    elif inp.alt and inp.clicked[RIGHT]:
        ist.camera_drag = "dolly"
    elif inp.clicked[MIDDLE]:
        ist.camera_drag = "pan" if inp.shift else "orbit"
    elif inp.clicked[RIGHT]:
        ist.camera_drag = "orbit"
    elif inp.clicked[LEFT]:
        C.click(state, *pos)
    if inp.wheel and state.drag is None:
        cam.zoom(math.pow(0.88, inp.wheel))
        state.touch()


def _camera_motion(state: AppState, inp: InputFrame, kind: str) -> None:
    dx, dy = inp.delta
    if not (dx or dy):
        return
    cam = state.camera
    h = state.viewport[3]
    if kind == "orbit":
        cam.orbit(-dx * ORBIT_SPEED, dy * ORBIT_SPEED)
    elif kind == "pan":
        cam.pan(dx, dy, h)
    elif kind == "dolly":
        cam.zoom(math.exp((dy - dx) * 0.006))
    state.touch()


def _keys(state: AppState, inp: InputFrame, ist: InputState) -> None:
    for press in inp.keys:  # a command's typed error goes to the banner, not up the main loop
        C.attempt(state, _key, press, ist)


def _timeline_key(state: AppState, press: KeyPress) -> bool:
    """Blender's timeline keys; True if ``press`` was one."""
    k = press.name
    if press.ctrl:
        return False
    if k == "i":
        if press.alt:
            T.delete_key(state)
        else:
            T.insert_key(state, bone_only=press.shift)
        return True
    if state.timeline is None or k not in ("space", "left", "right", "up", "down"):
        return False
    if k == "space":
        T.toggle_play(state)
    elif k in ("left", "right"):
        if press.shift:
            T.to_end(state, k == "right")
        else:
            T.step(state, 1 if k == "right" else -1)
    else:
        T.jump_key(state, 1 if k == "up" else -1)
    return True


def _key(state: AppState, press: KeyPress, ist: InputState) -> None:
    k, ctrl, shift = press.name, press.ctrl, press.shift
    if _timeline_key(state, press):
        return
    if ctrl:
        if k == "z":
            C.redo(state) if shift else C.undo(state)
        elif k == "y":
            C.redo(state)
        elif k == "s":
            ist.actions.append("save")
        elif k == "o":
            ist.actions.append("open")
        elif k == "r":
            ist.actions.append("record")
        elif k == "m":
            C.mirror(state)
    views = {"1": ("front", "back"), "3": ("left", "right"), "7": ("top", "bottom")}
    for key, (a, b) in views.items():
        if k in (key, f"kp{key}"):
            C.set_view(state, b if ctrl else a)
    if ctrl:
        return
    if k == "f":
        C.frame_all(state)
    elif k == "p":
        C.toggle_pin(state)
    elif k in ("delete", "x"):
        C.delete_handle(state)
    elif k == "escape":
        if state.drag is not None:
            C.cancel_drag(state)
        else:
            C.select(state, None)
    elif k == "tab":
        C.cycle_method(state, -1 if shift else 1)
    elif k == "m":
        from ikpose.app.state import Mode

        C.set_mode(state, Mode.INCREMENTAL if state.mode is Mode.CONVERGE else Mode.CONVERGE)
    elif k == "c":
        C.toggle_compare(state)
    elif k == "r":
        C.reset_frame(state) if shift else C.reset_rest(state)
    elif k in ("[", "]", "\\"):
        cur = state.settings.chain_length
        if k == "\\":  # to the root, and back to limb handles
            C.set_chain_length(state, "limb" if cur is None else None)
        else:
            n = cur if isinstance(cur, int) else C.chain_count(state)
            if k == "[":
                C.set_chain_length(state, max(1, n - 1))
            elif cur is not None:
                C.set_chain_length(state, n + 1)
    elif k == "g":
        ist.actions.append("gizmo")
    elif k == "n":
        C.set_symmetric(state, not state.symmetric)
    elif k == "f1":
        ist.actions.append("help")

"""The timeline strip under the 3D view (play controls, the frame, the track with its key
markers and constraint bars) and the Inspector's Animation panel (files, export, the
Constraints list, Record of the animation's frames).

The track: press and drag to scrub; press on a key marker and drag to move the key;
right-click a marker for its interpolation, blend and delete. Every change goes through
:mod:`ikpose.app.timeline`.
"""

from __future__ import annotations

import time

from imgui_bundle import imgui

from ikpose.app import timeline as T
from ikpose.app import timeline_files as TF
from ikpose.app.gui.ui import UiState
from ikpose.app.gui.widgets import button_width, flow, hint, run_command, u32
from ikpose.app.state import AppState

#: the strip's height (pixels): controls and the track
HEIGHT = 86
_KEY = (0.98, 0.80, 0.25)
_KEY_SEL = (1.0, 1.0, 1.0)
_NOW = (0.30, 0.62, 0.98)
_PLANT = (0.40, 0.80, 0.50)
_GOAL = (0.90, 0.45, 0.85)
_FLAGS = (imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize | imgui.WindowFlags_.no_collapse
          | imgui.WindowFlags_.no_title_bar | imgui.WindowFlags_.no_saved_settings
          | imgui.WindowFlags_.no_scrollbar | imgui.WindowFlags_.no_scroll_with_mouse)


def timeline_strip(ui: UiState, st: AppState, rect: tuple[int, int, int, int]) -> None:
    """The strip in window rect ``rect`` (x, y-top, w, h)."""
    tl = st.timeline
    if tl is None:
        return
    x, y, w, h = rect
    imgui.set_next_window_pos(imgui.ImVec2(x, y))
    imgui.set_next_window_size(imgui.ImVec2(w, h))
    imgui.begin("Timeline##strip", None, _FLAGS)
    _controls(st)
    _track(ui, st)
    imgui.end()


def _controls(st: AppState) -> None:
    tl = st.timeline
    a = tl.anim
    if imgui.button("|<"):
        T.to_end(st, False)
    imgui.same_line()
    if imgui.button("<"):
        T.step(st, -1)
    imgui.same_line()
    if imgui.button("Pause" if tl.playing else "Play ", imgui.ImVec2(56, 0)):
        T.toggle_play(st)
    imgui.same_line()
    if imgui.button(">"):
        T.step(st, 1)
    imgui.same_line()
    if imgui.button(">|"):
        T.to_end(st, True)
    imgui.same_line()
    imgui.set_next_item_width(90)
    changed, f = imgui.input_int("##frame", int(tl.frame), 1, 10)
    if changed:
        T.show(st, f)
    imgui.same_line()
    imgui.text(f"{a.first}..{a.last}  {a.fps:g} fps")
    imgui.same_line()
    c, v = imgui.checkbox("loop", tl.loop)
    if c:
        T.set_option(st, loop=v)
    imgui.same_line()
    c, v = imgui.checkbox("onion skin", tl.onion)
    if c:
        T.set_option(st, onion=v)
    imgui.same_line()
    c, v = imgui.checkbox("auto-key", tl.auto_key)
    if c:
        T.set_option(st, auto_key=v)
    key = a.key_at(tl.frame)
    imgui.same_line()
    imgui.text_disabled(f"key: {key.interpolation.value}, blend {key.blend}" if key is not None else
                        "I: key   Alt+I: delete   Space: play")


def frame_x(tl, x0: float, x1: float, frame: float) -> float:
    """The track's x (pixels) of ``frame``."""
    a = tl.anim
    return x0 + (x1 - x0) * (frame - a.first) / max(a.last - a.first, 1)


def x_frame(tl, x0: float, x1: float, x: float) -> int:
    a = tl.anim
    return int(round(a.first + (x - x0) / max(x1 - x0, 1.0) * (a.last - a.first)))


def _track(ui: UiState, st: AppState) -> None:
    tl = st.timeline
    a = tl.anim
    avail = imgui.get_content_region_avail()
    p0 = imgui.get_cursor_screen_pos()
    width, height = max(avail.x, 10.0), max(avail.y, 20.0)
    imgui.invisible_button("##track", imgui.ImVec2(width, height),
                           imgui.ButtonFlags_.mouse_button_left | imgui.ButtonFlags_.mouse_button_right)
    x0, x1 = p0.x + 8, p0.x + width - 8
    y0, y1 = p0.y, p0.y + height
    dl = imgui.get_window_draw_list()
    dl.add_rect_filled(imgui.ImVec2(p0.x, y0), imgui.ImVec2(p0.x + width, y1), u32((0.08, 0.085, 0.095), 1.0), 4.0)
    # ticks: every 10th frame labelled by the range's size
    span = max(a.last - a.first, 1)
    step = next(s for s in (1, 2, 5, 10, 20, 50, 100, 200, 500, 1000, 2000, 5000, 10000, 10 ** 9)
                if span / s <= max(width / 60.0, 1))
    f = (a.first // step) * step
    while f <= a.last:
        if f >= a.first:
            fx = frame_x(tl, x0, x1, f)
            dl.add_line(imgui.ImVec2(fx, y0), imgui.ImVec2(fx, y0 + 6), u32((0.5, 0.5, 0.55), 1.0), 1.0)
            dl.add_text(imgui.ImVec2(fx + 2, y0 + 2), u32((0.55, 0.56, 0.6), 1.0), str(f))
        f += step
    # constraint bars (fades lighter)
    for i, c in enumerate(a.constraints):
        col = _PLANT if c.kind.value == "plant" else _GOAL
        row = y1 - 7 - 5 * (i % 3)
        lo, hi = frame_x(tl, x0, x1, max(c.reach[0], a.first)), frame_x(tl, x0, x1, min(c.reach[1], a.last))
        dl.add_rect_filled(imgui.ImVec2(lo, row - 2), imgui.ImVec2(hi, row + 2), u32(col, 0.35))
        dl.add_rect_filled(imgui.ImVec2(frame_x(tl, x0, x1, c.frames[0]), row - 2),
                           imgui.ImVec2(frame_x(tl, x0, x1, c.frames[1]), row + 2), u32(col, 0.9))
    # key markers: diamonds
    ky = y0 + height * 0.5
    for k in a.keys:
        kx = frame_x(tl, x0, x1, k.frame if ui.drag_key != k.frame else ui.drag_key_to)
        col = _KEY_SEL if k.frame == tl.frame else _KEY
        r = 6.0 if k.bones is None else 4.5
        if k.interpolation.value == "step":
            dl.add_rect_filled(imgui.ImVec2(kx - r + 1, ky - r + 1), imgui.ImVec2(kx + r - 1, ky + r - 1),
                               u32(col, 1.0))
        else:
            dl.add_quad_filled(imgui.ImVec2(kx, ky - r), imgui.ImVec2(kx + r, ky), imgui.ImVec2(kx, ky + r),
                               imgui.ImVec2(kx - r, ky), u32(col, 1.0 if k.interpolation.value == "smooth" else 0.7))
    # the current frame
    ui.track = (x0, x1, ky)
    nx = frame_x(tl, x0, x1, tl.frame)
    dl.add_line(imgui.ImVec2(nx, y0), imgui.ImVec2(nx, y1), u32(_NOW, 1.0), 2.0)
    _track_mouse(ui, st, x0, x1, ky)


def _marker_at(tl, x0: float, x1: float, mx: float, my: float, ky: float) -> int | None:
    best, frame = 7.0, None
    if abs(my - ky) > 9:
        return None
    for k in tl.anim.keys:
        d = abs(frame_x(tl, x0, x1, k.frame) - mx)
        if d <= best:
            best, frame = d, k.frame
    return frame


def _track_mouse(ui: UiState, st: AppState, x0: float, x1: float, ky: float) -> None:
    tl = st.timeline
    m = imgui.get_mouse_pos()
    if imgui.is_item_clicked(imgui.MouseButton_.right):
        f = _marker_at(tl, x0, x1, m.x, m.y, ky)
        if f is not None:
            ui.menu_key = f
            imgui.open_popup("##keymenu")
    if imgui.is_item_activated() and imgui.is_mouse_down(imgui.MouseButton_.left):
        ui.drag_key = _marker_at(tl, x0, x1, m.x, m.y, ky)
        ui.drag_key_to = ui.drag_key
        tl.playing = False
    if imgui.is_item_active() and imgui.is_mouse_down(imgui.MouseButton_.left):
        f = x_frame(tl, x0, x1, m.x)
        if ui.drag_key is not None:
            ui.drag_key_to = int(min(max(f, tl.anim.first), tl.anim.last))
        elif f != tl.frame:
            T.show(st, f)
    if ui.drag_key is not None and not imgui.is_mouse_down(imgui.MouseButton_.left):
        src, dst = ui.drag_key, ui.drag_key_to
        ui.drag_key = None
        if dst is not None and dst != src:
            run_command(st, T.move_key, src, dst, now=time.time())
        else:
            T.show(st, src)
    _key_menu(ui, st)


def _item_centre() -> tuple[float, float]:
    lo, hi = imgui.get_item_rect_min(), imgui.get_item_rect_max()
    return (0.5 * (lo.x + hi.x), 0.5 * (lo.y + hi.y))


def _key_menu(ui: UiState, st: AppState) -> None:
    if not imgui.begin_popup("##keymenu"):
        ui.key_menu = {}
        return
    ui.key_menu = {}
    tl = st.timeline
    key = tl.anim.key_at(ui.menu_key) if ui.menu_key is not None else None
    if key is None:
        imgui.close_current_popup()
        imgui.end_popup()
        return
    which = "" if key.bones is None else f" ({', '.join(sorted(key.bones))})"
    imgui.text_disabled(f"key on frame {key.frame}{which}")
    for name in ("step", "linear", "smooth"):
        if imgui.menu_item(name, "", key.interpolation.value == name)[0]:
            run_command(st, T.set_key, key.frame, interpolation=name, now=time.time())
        ui.key_menu[name] = _item_centre()
    imgui.set_next_item_width(120)
    changed, b = imgui.slider_int("blend", int(key.blend), 0, min(120, tl.anim.n_frames))
    if changed:
        run_command(st, T.set_key, key.frame, blend=b, now=time.time())
    if imgui.menu_item("Delete key", "Alt+I", False)[0]:
        T.delete_key(st, key.frame, time.time())
    ui.key_menu["Delete key"] = _item_centre()
    imgui.end_popup()


# ------------------------------------------------------------------------------ the Animation panel


def animation_panel(ui: UiState, st: AppState) -> None:
    tl = st.timeline
    now = time.time()
    if tl is None:
        hint("No animation. Open a motion (it becomes the base clip of a new animation), open an animation "
             "file, or start one from the pose on screen.")
        if imgui.button("New animation"):
            run_command(st, TF.new_animation, now=now)
    imgui.set_next_item_width(-1)
    _, ui.anim_path = imgui.input_text("##animpath", ui.anim_path)
    if imgui.button("Open animation"):
        run_command(st, TF.open_animation, ui.anim_path, now=now, kept=True)
    flow(button_width("Save animation"))
    imgui.begin_disabled(tl is None)
    if imgui.button("Save animation"):
        run_command(st, TF.save_animation, ui.anim_path, now=now)
    imgui.end_disabled()
    if tl is None:
        return
    a = tl.anim
    hint(f"{len(a.keys)} keys, frames {a.first}..{a.last} at {a.fps:g} fps"
         + (f", over {a.base_path}" if a.base_path else ""))
    imgui.set_next_item_width(-1)
    _, ui.export_path = imgui.input_text("##exportpath", ui.export_path)
    if imgui.button("Export baked AMC"):
        run_command(st, TF.export_baked, with_suffix(ui.export_path, ".amc"), now=now)
    flow(button_width("Export baked BVH"))
    if imgui.button("Export baked BVH"):
        run_command(st, TF.export_baked, with_suffix(ui.export_path, ".bvh"), now=now)
    if imgui.button("Record the animation" if not tl.recording else "Recording..."):
        record_animation(ui, st)
    hint(f"plays every frame once at {a.fps:g} fps into the Record panel's file")
    imgui.separator()
    imgui.text("Constraints")
    bone = st.effector
    imgui.set_next_item_width(90)
    _, ui.plant_until = imgui.input_int("to frame", int(ui.plant_until), 1, 10)
    imgui.set_next_item_width(90)
    _, ui.plant_blend = imgui.slider_int("blend##plant", int(ui.plant_blend), 0, 30)
    imgui.begin_disabled(bone is None)
    if imgui.button(f"Plant {bone or 'the selected foot'} from here to frame {ui.plant_until}"):
        run_command(st, T.add_plant, bone, ui.plant_until, ui.plant_blend, now=now)
    if imgui.button(f"Hold {bone or 'the selected bone'} at its target from here to frame {ui.plant_until}"):
        run_command(st, T.add_goal, bone, ui.plant_until, ui.plant_blend, now=now)
    hint("a plant keeps the bone where it is on the first frame; a hold keeps it at its handle's target")
    imgui.end_disabled()
    remove = None
    for i, c in enumerate(a.constraints):
        imgui.push_id(f"con{i}")
        imgui.text(f"{c.kind.value} {c.bone} {c.frames[0]}..{c.frames[1]}")
        imgui.same_line()
        imgui.set_next_item_width(70)
        changed, b = imgui.slider_int("##blend", int(c.blend), 0, 30)
        if changed:
            run_command(st, T.set_constraint_blend, i, b, now=now)
        imgui.same_line()
        if imgui.small_button("x"):
            remove = i
        imgui.pop_id()
    if remove is not None:
        T.remove_constraint(st, remove)
    if not a.constraints:
        hint("Select a foot, go to the first frame of its contact, give the last one and plant it.")


def with_suffix(path: str, suffix: str) -> str:
    p = path.strip()
    for s in (".amc", ".bvh"):
        if p.lower().endswith(s):
            p = p[: -len(s)]
    return p + suffix


def record_animation(ui: UiState, st: AppState) -> None:
    """Ask for a Record of every frame of the animation once, at its fps (it starts at the
    next frame's beginning, :func:`begin_recording`, so the first frame recorded is the first
    frame of the animation)."""
    if st.timeline is not None and not ui.rec.active:
        ui.record_anim_pending = True


def begin_recording(ui: UiState, st: AppState) -> None:
    """Start a requested Record of the animation: one video frame per animation frame (the
    recorder's clock steps 1/fps, so it does not depend on how fast the machine draws)."""
    from ikpose.app.gui.panels.record import record_size
    from ikpose.errors import IkposeError

    tl = st.timeline
    if not ui.record_anim_pending:
        return
    ui.record_anim_pending = False
    if tl is None or ui.rec.active:
        return
    try:
        size = record_size(ui)
    except IkposeError as exc:
        st.error(f"recording: {exc}", time.time())
        return
    if ui.rec.start(ui.rec_path, float(tl.anim.fps), size, ui.rec_panels):
        T.show(st, tl.anim.first)
        tl.playing, tl.recording, tl.clock = True, True, 0.0
        ui.reveal.add("Record")
        st.info(f"recording the animation to {ui.rec_path} at {tl.anim.fps:g} fps", time.time())


def finish_recording(ui: UiState, st: AppState) -> None:
    """After the last frame of a Record of the animation: stop and save."""
    tl = st.timeline
    if tl is None or not tl.recording or tl.playing:
        return
    tl.recording = False
    if ui.rec.active:
        saved = ui.rec.stop()
        if saved:
            st.info(f"saved {saved} ({ui.rec.last_frames} frames)", time.time())

"""The glfw + moderngl + imgui main loop of the posing app.

Per frame: poll events (imgui's glfw backend sees them first) -> :mod:`ikpose.app.input`
turns the mouse / keys into commands on the one :class:`AppState` -> the solver runs
(:func:`ikpose.app.solving.advance`: converge mode solves up to ``max_iterations``,
incremental mode does one step) -> FK -> :func:`ikpose.render.scene.draw_skeleton` into the
3D view(s) -> imgui panels -> the ``--state-out`` file if anything changed -> swap.

Vsync is off by default (``vsync=True`` to turn it on): on the software renderers these
machines use it only adds latency, and frame pacing is measured by the benchmark.
A recorder can hook in through :attr:`App.frame_hooks` (called with the app after drawing,
before swap, where ``ctx.screen.read()`` returns the frame). (A little over 400 lines: the
window set-up, the imgui style and the frame loop belong together.)
"""

from __future__ import annotations

import collections
import ctypes
import math
import signal
import sys
import time
from dataclasses import dataclass

import glfw  # after imgui_bundle (imported by ikpose.app.gui)
import imgui_bundle
import moderngl
import numpy as np
from imgui_bundle import imgui, imguizmo, implot

from ikpose.app import commands as C
from ikpose.app import input as I
from ikpose.app import solving
from ikpose.app import timeline as T
from ikpose.app.gui.glfw_calls import glfw_key_names, glfw_reason, quiet_glfw
from ikpose.app.gui.layout import draw_ui, run_action, view_rect
from ikpose.app.gui.outputs import StateFileWriter, save_picture
from ikpose.app.gui.panels.record import next_record_path
from ikpose.app.gui.panels.timeline import begin_recording, finish_recording
from ikpose.app.gui.ui import FRAME_TIMES_KEPT, UiState
from ikpose.app.recording import RecordingController
from ikpose.app.state import AppState
from ikpose.core.fk import forward_kinematics
from ikpose.errors import IkposeError, WindowError, WriteError
from ikpose.render import SkeletonRenderer, scene
from ikpose.solvers import warmup


@dataclass
class AppOptions:
    size: tuple[int, int] = (1280, 720)
    state_out: str | None = None
    frames: int | None = None  # quit after this many frames
    headless: bool = False  # glfw null platform + EGL: no X server needed
    msaa: int | None = None  # None: 4x on a GPU, off on software GL (llvmpipe halves the frame rate)
    vsync: bool = False
    title: str = "ikpose"
    script: object = None  # callable(app, frame_index) run each frame before input (bench/tests)
    screenshot: str | None = None  # save the last frame (before swap) as PNG


class App:
    def __init__(self, state: AppState, options: AppOptions):
        self.state = state
        self.opt = options
        self.frame_hooks: list = []  # callables(app) after drawing, before swap (recording hook)
        self.frame_count = 0
        self.frame_times = collections.deque(maxlen=FRAME_TIMES_KEPT)  # ms per frame, newest last
        self.solver_ms = collections.deque(maxlen=FRAME_TIMES_KEPT)
        self.first_frame_s: float | None = None
        self.t_start = time.perf_counter()
        self._quit = False
        self.state_file = StateFileWriter(options.state_out)
        self.screenshot_error: str | None = None
        self.istate = I.InputState()
        self.rec = RecordingController()
        self._rec_reported = None
        self._last_t = time.perf_counter()
        self._init_window()
        # the solver kernels load from numba's cache in a fraction of a second, or compile
        # (about half a minute, first run only) in a child process while the window shows a notice
        warmup.start_in_background().join(timeout=3.0)
        self.ui = UiState.for_state(state, self.rec)
        self.ui.font_bold = self.font_bold
        self.ui.frame_ms = self.frame_times

    # ------------------------------------------------------------------ setup
    def _init_window(self) -> None:
        opt = self.opt
        if opt.headless:
            glfw.init_hint(glfw.PLATFORM, glfw.PLATFORM_NULL)
        if not quiet_glfw(glfw.init):
            raise WindowError(f"cannot open a window: {glfw_reason('glfw could not initialise')} "
                              "(no display? set DISPLAY, or use --headless)")
        glfw.window_hint(glfw.CONTEXT_VERSION_MAJOR, 3)
        glfw.window_hint(glfw.CONTEXT_VERSION_MINOR, 3)
        glfw.window_hint(glfw.OPENGL_PROFILE, glfw.OPENGL_CORE_PROFILE)
        glfw.window_hint(glfw.OPENGL_FORWARD_COMPAT, True)
        glfw.window_hint(glfw.SAMPLES, 0)  # MSAA goes through an offscreen target (see _target)
        glfw.window_hint(glfw.SCALE_TO_MONITOR, True)
        if opt.headless:
            glfw.window_hint(glfw.CONTEXT_CREATION_API, glfw.EGL_CONTEXT_API)
        w, h = opt.size
        win = quiet_glfw(glfw.create_window, int(w), int(h), opt.title, None, None)
        if not win:
            reason = glfw_reason("no OpenGL 3.3 context")
            glfw.terminate()
            raise WindowError(f"could not open an OpenGL 3.3 window: {reason}")
        self.window = win
        glfw.make_context_current(win)
        glfw.swap_interval(1 if opt.vsync else 0)
        self.ctx = moderngl.create_context()
        self.renderer = SkeletonRenderer(self.ctx)
        renderer_name = str(self.ctx.info.get("GL_RENDERER", "")).lower()
        self.software_gl = any(k in renderer_name for k in ("llvmpipe", "softpipe", "swrast", "software"))
        self.msaa = (0 if self.software_gl else 4) if opt.msaa is None else max(0, int(opt.msaa))
        self.target = None  # OffscreenTarget with MSAA textures for the 3D views, when msaa > 0
        imgui.create_context()
        implot.create_context()
        io = imgui.get_io()
        io.set_ini_filename("")
        # keys are the app's hotkeys: no keyboard navigation between widgets (see on_key for Tab)
        io.config_flags &= ~imgui.ConfigFlags_.nav_enable_keyboard.value
        self._fonts(io)
        self._style()
        addr = ctypes.cast(win, ctypes.c_void_p).value
        imgui.backends.glfw_init_for_opengl(addr, True)
        # our key callback (forwarding to imgui's) records each press with the modifiers of
        # that event: imgui's per-frame key state can split a fast Ctrl+Z across frames
        self._key_names = glfw_key_names()
        self._presses: list[I.KeyPress] = []

        def on_key(window, key, scancode, action, mods):
            # Tab is the next-solver hotkey and never reaches imgui: imgui tabs between input
            # widgets even without keyboard navigation, and tabbing onto a slider turns it into
            # a text field that the next hotkey ("3") would type into
            if key != glfw.KEY_TAB:
                imgui.backends.glfw_key_callback(addr, key, scancode, action, mods)
            name = self._key_names.get(key)
            if name is not None and action in (glfw.PRESS, glfw.REPEAT):
                self._presses.append(I.KeyPress(name, bool(mods & glfw.MOD_CONTROL), bool(mods & glfw.MOD_SHIFT),
                                                bool(mods & glfw.MOD_ALT)))

        self._on_key = on_key  # keep a reference: pyGLFW holds only the C trampoline
        glfw.set_key_callback(win, on_key)
        imgui.backends.opengl3_init("#version 330")
        glfw.set_window_close_callback(win, lambda *_: None)

    def _fonts(self, io) -> None:
        import os

        base = os.path.join(os.path.dirname(imgui_bundle.__file__), "assets", "fonts")
        path = os.path.join(base, "Roboto", "Roboto-Regular.ttf")
        self.font = self.font_bold = None
        try:
            if os.path.isfile(path):
                self.font = io.fonts.add_font_from_file_ttf(path, 15.0)
                bold = os.path.join(base, "Roboto", "Roboto-Bold.ttf")
                if os.path.isfile(bold):
                    self.font_bold = io.fonts.add_font_from_file_ttf(bold, 15.0)
        except Exception:
            self.font = None

    def _style(self) -> None:
        imgui.style_colors_dark()
        st = imgui.get_style()
        st.window_rounding = 6.0
        st.frame_rounding = 4.0
        st.grab_rounding = 4.0
        st.popup_rounding = 4.0
        st.scrollbar_rounding = 6.0
        st.tab_rounding = 4.0
        st.window_border_size = 0.0
        st.frame_padding = imgui.ImVec2(7, 4)
        st.item_spacing = imgui.ImVec2(8, 5)
        st.window_padding = imgui.ImVec2(10, 8)
        col = imgui.Col_
        c = st.set_color_
        accent = imgui.ImVec4(0.30, 0.62, 0.98, 1.0)
        c(col.window_bg, imgui.ImVec4(0.115, 0.120, 0.135, 0.97))
        c(col.child_bg, imgui.ImVec4(0.0, 0.0, 0.0, 0.0))
        c(col.popup_bg, imgui.ImVec4(0.13, 0.135, 0.15, 0.98))
        c(col.menu_bar_bg, imgui.ImVec4(0.09, 0.095, 0.105, 1.0))
        c(col.header, imgui.ImVec4(0.20, 0.24, 0.31, 1.0))
        c(col.header_hovered, imgui.ImVec4(0.25, 0.33, 0.45, 1.0))
        c(col.header_active, imgui.ImVec4(0.28, 0.40, 0.58, 1.0))
        c(col.frame_bg, imgui.ImVec4(0.17, 0.18, 0.20, 1.0))
        c(col.frame_bg_hovered, imgui.ImVec4(0.22, 0.24, 0.28, 1.0))
        c(col.frame_bg_active, imgui.ImVec4(0.25, 0.29, 0.35, 1.0))
        c(col.button, imgui.ImVec4(0.20, 0.22, 0.26, 1.0))
        c(col.button_hovered, imgui.ImVec4(0.27, 0.36, 0.50, 1.0))
        c(col.button_active, accent)
        # a narrow, half-clear grab: the slider's value stays readable under it
        st.grab_min_size = 6.0
        c(col.slider_grab, imgui.ImVec4(0.30, 0.62, 0.98, 0.45))
        c(col.slider_grab_active, imgui.ImVec4(0.45, 0.72, 1.0, 0.6))
        c(col.check_mark, accent)
        c(col.title_bg, imgui.ImVec4(0.09, 0.095, 0.105, 1.0))
        c(col.title_bg_active, imgui.ImVec4(0.12, 0.13, 0.15, 1.0))
        c(col.separator, imgui.ImVec4(0.22, 0.23, 0.26, 1.0))
        c(col.tab, imgui.ImVec4(0.16, 0.17, 0.19, 1.0))

    # ------------------------------------------------------------------ geometry
    def sizes(self):
        w, h = glfw.get_window_size(self.window)
        fw, fh = glfw.get_framebuffer_size(self.window)
        return max(w, 1), max(h, 1), max(fw, 1), max(fh, 1)

    def gl_rect(self, rect):
        """Window rect (x, y-top, w, h) -> framebuffer GL viewport (bottom-left origin)."""
        w, h, fw, fh = self.sizes()
        sx, sy = fw / w, fh / h
        x, y, rw, rh = rect
        return (int(round(x * sx)), int(round((h - y - rh) * sy)), max(int(round(rw * sx)), 1),
                max(int(round(rh * sy)), 1))

    # ------------------------------------------------------------------ per frame
    def _input_frame(self) -> I.InputFrame:
        io = imgui.get_io()
        mp = io.mouse_pos
        w, h, _, _ = self.sizes()
        pos = (
            (float(mp.x), float(mp.y))
            if (math.isfinite(mp.x) and -1e6 < mp.x < 1e6 and 0 <= mp.x < w and 0 <= mp.y < h)
            else None
        )
        md = io.mouse_delta
        delta = (float(md.x), float(md.y)) if math.isfinite(md.x) and abs(md.x) < 1e6 else (0.0, 0.0)
        keys, self._presses = tuple(self._presses), []
        return I.InputFrame(
            pos=pos, delta=delta,
            down=tuple(imgui.is_mouse_down(b) for b in (0, 1, 2)),
            clicked=tuple(imgui.is_mouse_clicked(b) for b in (0, 1, 2)),
            released=tuple(imgui.is_mouse_released(b) for b in (0, 1, 2)),
            wheel=float(io.mouse_wheel), ctrl=io.key_ctrl, shift=io.key_shift, alt=io.key_alt, keys=keys,
            ui_mouse=io.want_capture_mouse or self.ui.gizmo_busy, ui_keyboard=io.want_text_input,
        )

    def request_quit(self) -> None:
        self._quit = True

    def step(self) -> None:
        """One frame."""
        t0 = time.perf_counter()
        st = self.state
        glfw.poll_events()
        w, h, fw, fh = self.sizes()
        st.window = (w, h)
        imgui.backends.opengl3_new_frame()
        imgui.backends.glfw_new_frame()
        imgui.new_frame()
        imguizmo.im_guizmo.begin_frame()
        if self.font is not None:
            imgui.push_font(self.font, 15.0)
        # the panels decide where the 3D view is (between the side panels)
        st.viewport = view_rect(self.ui, w, h, st.timeline is not None)
        if self.opt.script is not None:
            self.opt.script(self, self.frame_count)
        if self.opt.script is None:
            I.handle(st, self._input_frame(), self.istate)
        for a in self.istate.actions:
            run_action(self.ui, st, a)
        self.istate.actions.clear()
        # the timeline: playback at the animation's fps (1/fps a frame while recording), auto-key
        wall_dt, self._last_t = t0 - self._last_t, t0
        finish_recording(self.ui, st)
        T.tick(st, self.rec.frame_dt(min(wall_dt, 0.25)))
        begin_recording(self.ui, st)
        ts = time.perf_counter()
        shown = self.rec.begin_frame()  # "solve and record": the poses of this video frame
        if shown is not None:
            solving.show_frames(st, shown)
        else:  # while recording, each frame's solving is set by iterations, not by machine speed
            solving.advance(st, now=time.time())
        self.solver_ms.append((time.perf_counter() - ts) * 1e3)
        # ---- 3D
        self.ctx.screen.use()
        self.ctx.viewport = (0, 0, fw, fh)
        self.ctx.clear(0.09, 0.095, 0.105, 1.0)
        fbo = self._target(fw, fh)
        self._draw_views(fbo)
        if fbo is not None:  # resolve the multisampled views straight into the window
            self.ctx.copy_framebuffer(self.ctx.screen, fbo)
            self.ctx.screen.use()
            self.ctx.viewport = (0, 0, fw, fh)
        # ---- UI
        draw_ui(self.ui, st)
        C.hold_widget(st, imgui.is_any_item_active())  # one slider drag, one undo step
        if self.ui.quit_requested:
            self.request_quit()
        if self.font is not None:
            imgui.pop_font()
        imgui.render()
        imgui.backends.opengl3_render_draw_data(imgui.get_draw_data())
        if self.rec.active:
            self.rec.on_frame(self._record_frame)
            if not self.rec.active and self.rec.last_saved and shown is not None:
                st.info(f"saved {self.rec.last_saved} ({self.rec.last_frames} frames)", time.time())
                next_record_path(self.ui, self.rec.last_saved)
        if self.rec.error and self.rec.error != self._rec_reported:
            st.error(f"recording: {self.rec.error}", time.time())
        self._rec_reported = self.rec.error
        for hook in self.frame_hooks:
            hook(self)
        last = self._quit or (self.opt.frames is not None and self.frame_count + 1 >= self.opt.frames)
        if self.opt.screenshot and last:
            try:
                self.save_screenshot(self.opt.screenshot)
            except IkposeError as exc:
                self.screenshot_error = str(exc)
                st.error(f"screenshot: {exc}", time.time())
        self._maybe_write(time.perf_counter())
        if self.opt.headless:
            # the null platform's swap does not wait for the frame: without this, Mesa keeps every
            # frame's queued commands and the buffers they read (+0.6 MB a frame, 2.5 GB in 3000)
            self.ctx.finish()
        glfw.swap_buffers(self.window)
        self.frame_count += 1
        dt = time.perf_counter() - t0
        self.frame_times.append(dt * 1e3)
        if self.first_frame_s is None:
            self.first_frame_s = time.perf_counter() - self.t_start
        st.fps = 0.9 * st.fps + 0.1 * (1.0 / max(dt, 1e-6)) if st.fps else 1.0 / max(dt, 1e-6)

    def _record_frame(self) -> np.ndarray:
        """What a recording takes this frame: the whole window with its panels, or the 3D
        view(s) with their labels (the window rect between the panels)."""
        frame = self.read_frame()
        if self.rec.include_panels:
            return frame
        w, h, fw, fh = self.sizes()
        x, y, vw, vh = self.state.viewport
        sx, sy = fw / max(w, 1), fh / max(h, 1)
        return frame[int(round(y * sy)):int(round((y + vh) * sy)), int(round(x * sx)):int(round((x + vw) * sx))]

    def read_frame(self) -> np.ndarray:
        """The frame drawn so far (height, width, 3) uint8, row 0 at the top (call before swap)."""
        fw, fh = self.sizes()[2:]
        raw = self.ctx.screen.read(viewport=(0, 0, fw, fh), components=3, alignment=1)
        return np.frombuffer(raw, np.uint8).reshape(fh, fw, 3)[::-1].copy()

    def save_screenshot(self, path: str) -> None:
        """The frame drawn so far to ``path`` (:func:`~ikpose.app.gui.outputs.save_picture`)."""
        save_picture(self.read_frame(), path)

    def _target(self, fw: int, fh: int):
        if self.msaa <= 0:
            return None
        from ikpose.render import OffscreenTarget

        if self.target is None:
            self.target = OffscreenTarget(self.ctx, fw, fh, samples=self.msaa)
            if self.target.samples == 0:
                self.msaa = 0
                self.target.release()
                self.target = None
                return None
        self.target.resize(fw, fh)
        self.target.fbo.clear(0.09, 0.095, 0.105, 1.0)
        return self.target.fbo

    def _draw_views(self, fbo=None) -> None:
        st = self.state
        skel = st.skeleton
        rects = C.view_rects(st)
        pinned = st.pinned
        c = st.compare
        targets = [(g.target, "pin" if g.pinned else "target") for g in st.handles if g.target is not None]
        chain = [b for b in st.chain_bones() if skel.names[b] != st.effector]
        handle_markers = list(targets)
        poles, lines = C.pole_guides(st, st.fk())
        targets += poles
        if c.enabled and c.runs:
            if c.overlay:
                r = rects[0]
                vp = self.gl_rect(r)
                for i, run in enumerate(c.runs):
                    fk = forward_kinematics(skel, run.pose)
                    scene.draw_skeleton(self.renderer, st.camera, skel, fk, vp, effector=st.effector,
                                        pinned=pinned, targets=targets if i == 0 else (), clear=(i == 0),
                                        ghost=i > 0, bone_color=C.run_colour(st, i), grid=(i == 0), show_axes=(i == 0),
                                        framebuffer=fbo)
            else:
                for i, (run, r) in enumerate(zip(c.runs, rects, strict=False)):
                    fk = forward_kinematics(skel, run.pose)
                    # a bare run uses no automatic poles: its view shows none (placed ones it uses)
                    shown = C.pole_guides(st, fk, placed_only=not run.aids)
                    scene.draw_skeleton(self.renderer, st.camera, skel, fk, self.gl_rect(r), effector=st.effector,
                                        chain=chain, pinned=pinned, hover=st.hover, targets=handle_markers + shown[0],
                                        bone_color=_tint(C.run_colour(st, i)), framebuffer=fbo, lines=shown[1])
        else:
            scene.draw_skeleton(self.renderer, st.camera, skel, st.fk(), self.gl_rect(rects[0]),
                                effector=st.effector, chain=chain, pinned=pinned, hover=st.hover, targets=targets,
                                framebuffer=fbo, lines=lines)
            self._draw_onion(fbo, self.gl_rect(rects[0]))

    def _draw_onion(self, fbo, vp) -> None:
        """Onion skin: ghosts of the keys before and after the current frame (red before,
        green after)."""
        st = self.state
        tl = st.timeline
        if tl is None or not tl.onion:
            return
        for f, colour in zip(tl.neighbour_keys(), ONION_COLOURS, strict=True):
            if f is not None:
                fk = forward_kinematics(st.skeleton, tl.pose_at(f))
                scene.draw_skeleton(self.renderer, st.camera, st.skeleton, fk, vp, clear=False, ghost=True,
                                    bone_color=colour, grid=False, show_axes=False, framebuffer=fbo)

    def _signature(self, fields):
        st = self.state
        cam = st.camera
        return (st.version, st.window, st.viewport, cam.yaw, cam.pitch, cam.distance, tuple(cam.target), st.hover,
                st.drag is not None, tuple(fields.values()))

    def _maybe_write(self, now: float, force: bool = False) -> None:
        if self.opt.state_out:
            fields = self.ui.fields(self.state)
            self.state_file.maybe_write(self.state, self._signature(fields), self.frame_count, now, force, fields)

    def run(self) -> int:
        old = signal.getsignal(signal.SIGTERM)
        signal.signal(signal.SIGTERM, lambda *_: self.request_quit())
        try:
            while not self._quit and not glfw.window_should_close(self.window):
                self.step()
                if self.opt.frames is not None and self.frame_count >= self.opt.frames:
                    break
        except KeyboardInterrupt:
            pass
        finally:
            signal.signal(signal.SIGTERM, old)
            self.rec.close()  # a recording stopped by closing the window or Ctrl+C is still a valid file
            try:
                self._maybe_write(time.perf_counter(), force=True)
            finally:
                self.close()
        if self.state_file.error:
            print(f"ikpose gui: warning: {self.state_file.error}", file=sys.stderr)
        if self.screenshot_error:
            raise WriteError(self.screenshot_error)
        return 0

    def close(self) -> None:
        if getattr(self, "window", None) is None:
            return
        try:
            imgui.backends.opengl3_shutdown()
            imgui.backends.glfw_shutdown()
            implot.destroy_context()
            imgui.destroy_context()
            self.renderer.release()
        except Exception:
            pass
        glfw.destroy_window(self.window)
        self.window = None
        glfw.terminate()


#: onion skin ghosts: the key before (warm) and after (cool) the current frame
ONION_COLOURS = ((0.95, 0.45, 0.35, 1.0), (0.40, 0.85, 0.55, 1.0))


def _tint(rgba):
    """A run colour lightened toward the default bone grey (bones stay readable)."""
    c = np.asarray(rgba, float)
    base = np.asarray(scene.DEFAULT_STYLE.bone, float)
    return tuple(0.35 * base + 0.65 * c)

"""imgui panels of the posing app. Widgets own no data: each reads the :class:`AppState`
and changes it only through :mod:`ikpose.app.commands`.

Layout (fixed, so nothing floats over the 3D view): a menu bar; the Skeleton panel on the
left (files, units, the bone tree); the Inspector on the right (Solver, Goals, Bone / FK,
Stats, Compare); the 3D view in between, with an error banner at its top and a status
line at its bottom. Panels are toggled from the View menu; the view grows to fill.
"""

from __future__ import annotations

import math
import os
import time

import numpy as np
from imgui_bundle import imgui, implot

from ikpose.app import commands as C
from ikpose.app import solving
from ikpose.app.input import BINDINGS
from ikpose.app.state import Mode
from ikpose.render.scene import DEFAULT_STYLE

STATUS_SECONDS = 4.0  # how long a status notice ("undid drag lhand") stays in the status line
LEFT_W = 250  # side panel widths at 1280 pixels and wider; narrower windows shrink them
RIGHT_W = 350


def panel_widths(window_w: int) -> tuple[int, int]:
    """Left and right panel widths for a window ``window_w`` wide (the 3D view keeps at
    least about half of a small window)."""
    f = min(1.0, window_w / 1280.0)
    return int(max(170, LEFT_W * f)), int(max(230, RIGHT_W * f))

RUN_COLORS = (
    (0.30, 0.78, 0.95, 1.0),  # cyan
    (0.70, 0.52, 0.98, 1.0),  # violet
    (0.50, 0.88, 0.42, 1.0),  # green
    (0.98, 0.48, 0.68, 1.0),  # pink
    (0.95, 0.85, 0.35, 1.0),
    (0.60, 0.60, 0.60, 1.0),
)


def run_color(i: int):
    return RUN_COLORS[i % len(RUN_COLORS)]


def _v4(c, a=None):
    return imgui.ImVec4(float(c[0]), float(c[1]), float(c[2]), float(c[3] if a is None else a))


def _u32(c, a=None):
    return imgui.color_convert_float4_to_u32(_v4(c, a))


def _setup_error_plot(n: int) -> None:
    """Axes of an error-against-iteration plot of ``n`` points: whole-number iteration
    ticks, log error, legend in the top-right corner (the curves fall away from it)."""
    implot.setup_axes("iteration", "error", 0, implot.AxisFlags_.auto_fit)
    last = max(n - 1, 1)
    implot.setup_axis_limits(implot.ImAxis_.x1, 0.0, float(last), implot.Cond_.always)
    step = max(1, int(math.ceil(last / 8)))
    implot.setup_axis_ticks(implot.ImAxis_.x1, [float(v) for v in range(0, last + 1, step)])
    implot.setup_axis_scale(implot.ImAxis_.y1, implot.Scale_.log10)
    implot.setup_legend(implot.Location_.north_east)


def _fmt_ms(ms: float) -> str:
    """Milliseconds, or "-" when not measured (a recorded solve shows iterations, not time)."""
    return f"{ms:.2f}" if math.isfinite(ms) else "-"


def _fmt_err(e: float) -> str:
    if e is None or not math.isfinite(e):
        return "-"
    return f"{e:.2e}" if e < 0.01 else f"{e:.3f}"


class Panels:
    def __init__(self, app):
        self.app = app
        self.show_left = True
        self.show_right = True
        self.show_help = False
        self.show_about = False
        st = app.state
        self.asf_path = st.skeleton_path
        self.amc_path = st.motion_path or ""
        self.amc_frame = int(st.frame or 1)
        self.save_path = self._default_save_path()
        self.open_save = False
        self.dialog = None  # (kind, pfd object)
        self.menu_h = 0.0
        self._edit_active = False
        self._bone_order = None
        self._dismissed = 0
        self._last_hist = np.zeros(0)
        self._status = ("", 0.0)  # (status text, when it first showed)
        # Record panel fields (text buffers, like save_path)
        from ikpose.app.recording import default_record_path

        self.rec_path = default_record_path()
        self.rec_fps = 30
        self.rec_size = ""
        self.rec_panels = False
        self.rec_ipf = 1
        self.rec_hold = 1.0

    # ------------------------------------------------------------------ layout
    def layout(self, w: int, h: int):
        """Window rect (x, y-top, w, h) of the 3D view for this frame."""
        self.menu_h = imgui.get_frame_height()
        lw, rw = panel_widths(w)
        x0 = lw if self.show_left else 0
        x1 = w - (rw if self.show_right else 0)
        y0 = int(math.ceil(self.menu_h))
        return (int(x0), y0, max(int(x1 - x0), 1), max(int(h - y0), 1))

    def modal_open(self) -> bool:
        return False

    def _default_save_path(self) -> str:
        st = self.app.state
        base = os.path.splitext(os.path.basename(st.skeleton_path or "pose"))[0]
        return os.path.join(os.getcwd(), f"{base}_pose.amc")

    def action(self, name: str) -> None:
        if name == "save":
            self.open_save = True
        elif name == "help":
            self.show_help = not self.show_help
        elif name == "open":
            self._browse("asf")
        elif name == "record":
            self.toggle_record()

    # ------------------------------------------------------------------ draw
    def draw(self) -> None:
        st = self.app.state
        self._menu()
        w, h = st.window
        flags = (imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_resize | imgui.WindowFlags_.no_collapse
                 | imgui.WindowFlags_.no_title_bar | imgui.WindowFlags_.no_saved_settings)
        top = int(math.ceil(self.menu_h))
        if self.show_left:
            imgui.set_next_window_pos(imgui.ImVec2(0, top))
            imgui.set_next_window_size(imgui.ImVec2(panel_widths(w)[0], h - top))
            imgui.begin("Skeleton##panel", None, flags)
            self._skeleton_panel()
            imgui.end()
        if self.show_right:
            rw = panel_widths(w)[1]
            imgui.set_next_window_pos(imgui.ImVec2(w - rw, top))
            imgui.set_next_window_size(imgui.ImVec2(rw, h - top))
            imgui.begin("Inspector##panel", None, flags)
            self._inspector()
            imgui.end()
        self._overlays()
        self._banner()
        self._save_popup()
        self._help_window()
        self._poll_dialog()

    # ------------------------------------------------------------------ menu
    def _menu(self) -> None:
        st = self.app.state
        if not imgui.begin_main_menu_bar():
            return
        if imgui.begin_menu("File"):
            if imgui.menu_item("Open skeleton (ASF)...", "Ctrl+O", False)[0]:
                self._browse("asf")
            if imgui.menu_item("Open motion frame (AMC)...", "", False)[0]:
                self._browse("amc")
            if imgui.menu_item("Save pose as AMC...", "Ctrl+S", False)[0]:
                self.open_save = True
            imgui.separator()
            rec = self.app.rec
            if imgui.menu_item("Stop recording" if rec.active else "Record view to video", "Ctrl+R", rec.active)[0]:
                self.toggle_record()
            if imgui.menu_item("Solve and record", "", False, self._can_solve_record())[0]:
                self.solve_and_record()
            imgui.separator()
            if imgui.menu_item("Quit", "", False)[0]:
                self.app.request_quit()
            imgui.end_menu()
        if imgui.begin_menu("Edit"):
            if imgui.menu_item("Undo", "Ctrl+Z", False, st.history.can_undo)[0]:
                C.undo(st)
            if imgui.menu_item("Redo", "Ctrl+Shift+Z", False, st.history.can_redo)[0]:
                C.redo(st)
            imgui.separator()
            if imgui.menu_item("Reset to rest pose", "R", False)[0]:
                C.reset_rest(st)
            if imgui.menu_item("Reset to AMC frame", "Shift+R", False)[0]:
                C.reset_frame(st)
            if imgui.menu_item("Clear goals", "", False, bool(st.goals))[0]:
                C.clear_goals(st)
            imgui.end_menu()
        if imgui.begin_menu("View"):
            for label, key, name in (("Front", "1", "front"), ("Back", "Ctrl+1", "back"), ("Left side", "3", "left"),
                                     ("Right side", "Ctrl+3", "right"), ("Top", "7", "top"), ("Bottom", "Ctrl+7", "bottom")):
                if imgui.menu_item(label, key, False)[0]:
                    C.set_view(st, name)
            if imgui.menu_item("Frame all", "F", False)[0]:
                C.frame_all(st)
            imgui.separator()
            self.show_left = imgui.menu_item("Skeleton panel", "", self.show_left)[1]
            self.show_right = imgui.menu_item("Inspector panel", "", self.show_right)[1]
            imgui.end_menu()
        if imgui.begin_menu("Solver"):
            for m in solving.methods():
                if imgui.menu_item(m.label, "", st.method == m.key)[0]:
                    C.set_method(st, m.key)
            imgui.separator()
            if imgui.menu_item("Converge every frame", "M", st.mode is Mode.CONVERGE)[0]:
                C.set_mode(st, Mode.CONVERGE)
            if imgui.menu_item("Incremental (one step per frame)", "M", st.mode is Mode.INCREMENTAL)[0]:
                C.set_mode(st, Mode.INCREMENTAL)
            imgui.end_menu()
        if imgui.begin_menu("Compare"):
            on = st.compare.enabled
            if imgui.menu_item("Compare solvers", "C", on)[0]:
                solving.compare_stop(st) if on else solving.compare_start(st)
            ov = imgui.menu_item("Ghost overlay (one view)", "", st.compare.overlay)
            if ov[0]:
                st.compare.overlay = ov[1]
                st.touch()
            if imgui.menu_item("Restart race from the start pose", "", False, on)[0]:
                solving.compare_restart(st)
            imgui.end_menu()
        if imgui.begin_menu("Help"):
            if imgui.menu_item("Mouse and keys", "F1", self.show_help)[0]:
                self.show_help = not self.show_help
            imgui.end_menu()
        # right side of the bar: recording indicator, solver and fps
        txt = f"{self._method_label(st.method)}   |   {st.fps:5.0f} fps"
        rec = self.app.rec.status if self.app.rec.active else ""
        tw = imgui.calc_text_size(txt).x + (imgui.calc_text_size(rec).x + 40 if rec else 0)
        imgui.set_cursor_pos_x(max(imgui.get_cursor_pos_x() + 20, st.window[0] - tw - 16))
        if rec:
            blink = (self.app.rec.frames // 15) % 2 == 0
            p = imgui.get_cursor_screen_pos()
            hgt = imgui.get_text_line_height()
            imgui.get_window_draw_list().add_circle_filled(
                imgui.ImVec2(p.x + 6, p.y + hgt * 0.5), 5.0, _u32((1.0, 0.25, 0.25, 1.0) if blink else (0.55, 0.12, 0.12, 1.0)))
            imgui.dummy(imgui.ImVec2(14, hgt))
            imgui.same_line()
            imgui.text_colored(_v4((1.0, 0.55, 0.55, 1.0)), rec)
            imgui.same_line()
        imgui.text_disabled(txt)
        imgui.end_main_menu_bar()

    def _short_label(self, key: str) -> str:
        lab = self._method_label(key)
        return lab.replace("Jacobian pseudoinverse", "Jacobian").replace("Damped least squares (DLS)", "DLS")

    def _method_label(self, key: str) -> str:
        for m in solving.methods():
            if m.key == key:
                return m.label
        return key

    # ------------------------------------------------------------------ skeleton panel
    def _heading(self, text: str) -> None:
        if self.app.font_bold is not None:
            imgui.push_font(self.app.font_bold, 15.0)
        imgui.text(text)
        if self.app.font_bold is not None:
            imgui.pop_font()

    def _skeleton_panel(self) -> None:
        st = self.app.state
        skel = st.skeleton
        self._heading("Skeleton")
        imgui.text_disabled(f"{skel.name or os.path.basename(st.skeleton_path)}: {skel.n_bones} bones, {skel.n_dofs} dofs")
        imgui.set_next_item_width(-1)
        enter, self.asf_path = imgui.input_text("##asf", self.asf_path, imgui.InputTextFlags_.enter_returns_true)
        if imgui.button("Open ASF") or enter:
            C.load_skeleton_file(st, self.asf_path, now=time.time())
            self._bone_order = None
        imgui.same_line()
        if imgui.button("Browse...##asf"):
            self._browse("asf")
        imgui.spacing()
        self._heading("Motion (start pose)")
        imgui.set_next_item_width(-1)
        enter, self.amc_path = imgui.input_text("##amc", self.amc_path, imgui.InputTextFlags_.enter_returns_true)
        imgui.set_next_item_width(90)
        _, self.amc_frame = imgui.input_int("frame", self.amc_frame)
        imgui.same_line()
        if imgui.button("Load AMC") or enter:
            C.load_amc_file(st, self.amc_path, self.amc_frame, now=time.time())
        imgui.same_line()
        if imgui.button("...##amc"):
            self._browse("amc")
        u = st.skeleton.asf.units
        imgui.push_text_wrap_pos(panel_widths(st.window[0])[0] - 10)
        imgui.text_disabled(f"units: length x{u.length:g} ({st.skeleton.metres_per_unit:.4f} m per unit), angles in {u.angle}")
        imgui.pop_text_wrap_pos()
        imgui.separator()
        self._heading("Bones")
        imgui.same_line()
        imgui.text_disabled("(click: select)")
        imgui.begin_child("bones", imgui.ImVec2(0, 0))
        pinned = set(st.pinned)
        chain = {skel.names[b] for b in st.chain_bones()}
        for b, depth in self._tree_order():
            name = skel.names[b]
            imgui.set_cursor_pos_x(8 + 12 * depth)
            if name == st.effector:
                col = DEFAULT_STYLE.effector
            elif name in pinned:
                col = DEFAULT_STYLE.pinned
            elif name in chain:
                col = DEFAULT_STYLE.chain
            else:
                col = None
            if col is not None:
                imgui.push_style_color(imgui.Col_.text, _u32(col))
            label = name + ("  [pin]" if name in pinned else "")
            clicked, _ = imgui.selectable(f"{label}##b{b}", name == st.effector)
            if col is not None:
                imgui.pop_style_color()
            if imgui.is_item_hovered():
                st.hover = name
            if clicked:
                C.select(st, name)
        imgui.end_child()

    def _tree_order(self):
        """(bone, depth) in depth-first order, without recursion."""
        skel = self.app.state.skeleton
        if self._bone_order is not None and self._bone_order[0] is skel:
            return self._bone_order[1]
        kids = {}
        for i in range(1, skel.n_bones):
            kids.setdefault(int(skel.parents[i]), []).append(i)
        out, stack = [], [(0, 0)]
        while stack:
            b, d = stack.pop()
            out.append((b, d))
            for c in reversed(kids.get(b, [])):
                stack.append((c, d + 1))
        self._bone_order = (skel, out)
        return out

    # ------------------------------------------------------------------ inspector
    def _inspector(self) -> None:
        st = self.app.state
        open_ = imgui.TreeNodeFlags_.default_open
        if st.compare.enabled and imgui.collapsing_header("Compare", open_):
            self._compare_panel()
        if imgui.collapsing_header("Solver", open_):
            self._solver_panel()
        if imgui.collapsing_header("Goals", open_):
            self._goals_panel()
        if imgui.collapsing_header("Stats", open_):
            self._stats_panel()
        if imgui.collapsing_header("Bone (FK)", open_):
            self._fk_panel()
        if imgui.collapsing_header("Pose"):
            self._pose_panel()
        if imgui.collapsing_header("Record", imgui.TreeNodeFlags_.default_open if self.app.rec.active else 0):
            self._record_panel()

    # ------------------------------------------------------------------ recording
    def _record_size(self):
        text = self.rec_size.strip().lower()
        if not text:
            return None
        try:
            w, h = (int(v) for v in text.split("x"))
            if w < 2 or h < 2:
                raise ValueError
        except ValueError:
            raise ValueError(f"size must look like 1280x720, not {self.rec_size!r}") from None
        return (w, h)

    def _next_record_path(self, saved: str | None) -> None:
        """After a recording, offer a fresh file name so the next one does not overwrite it."""
        from ikpose.app.recording import default_record_path

        if saved and os.path.abspath(saved) == os.path.abspath(self.rec_path):
            d, name = os.path.split(saved.rstrip("/"))
            suffix = os.path.splitext(name)[1] or "/"
            self.rec_path = default_record_path(d or None, suffix if suffix != "/" else "")

    def toggle_record(self) -> None:
        """The Record button, menu item and Ctrl+R: start recording the view, or stop."""
        st, rec = self.app.state, self.app.rec
        if rec.active:
            saved = rec.stop()
            if saved:
                st.info(f"saved {saved} ({rec.last_frames} frames)", time.time())
            self._next_record_path(saved)
            return
        try:
            size = self._record_size()
        except ValueError as exc:
            st.error(f"recording: {exc}", time.time())
            return
        if rec.start(self.rec_path, float(self.rec_fps), size, self.rec_panels):
            st.info(f"recording to {self.rec_path}", time.time())

    def _can_solve_record(self) -> bool:
        st = self.app.state
        g = st.goal_for(st.effector) if st.effector else None
        return g is not None and not g.pinned and not self.app.rec.active

    def solve_and_record(self) -> None:
        """Record the solve from the current pose to the current target, one solver step
        (``rec_ipf`` iterations) per video frame; in compare mode every method side by side."""
        from ikpose.app.recording import SolveDriver
        from ikpose.solvers import Goal

        st, rec = self.app.state, self.app.rec
        if not self._can_solve_record():
            st.error("solve and record: select a bone and drag its target first", time.time())
            return
        eff = st.goal_for(st.effector)
        goals = [Goal(eff.bone, eff.target, eff.weight)]
        goals += [Goal(g.bone, g.target, g.weight, True) for g in st.goals if g.pinned]
        c = st.compare
        methods = [r.method for r in c.runs] if c.enabled and c.runs else [st.method]
        start = c.start_pose if c.enabled and c.start_pose is not None else st.pose
        try:
            size = self._record_size()
            driver = SolveDriver(st.skeleton, start.copy(), methods, goals=goals, settings=st.settings,
                                 iterations_per_frame=int(self.rec_ipf),
                                 hold_frames=int(round(float(self.rec_hold) * self.rec_fps)))
        except Exception as exc:  # bad settings or size: report, keep running
            st.error(f"solve and record: {exc}", time.time())
            return
        C.begin_edit(st, "solve and record")
        if rec.start_solve(self.rec_path, driver, float(self.rec_fps), size, self.rec_panels):
            st.info(f"recording the solve to {self.rec_path}", time.time())

    def _record_panel(self) -> None:
        rec = self.app.rec
        imgui.set_next_item_width(-1)
        _, self.rec_path = imgui.input_text("##recpath", self.rec_path)
        imgui.text_disabled(".mp4 (H.264), .gif, or a folder/ for PNG frames")
        imgui.set_next_item_width(110)
        _, self.rec_fps = imgui.slider_int("fps", int(self.rec_fps), 5, 60)
        imgui.same_line()
        imgui.set_next_item_width(100)
        _, self.rec_size = imgui.input_text_with_hint("size", "as shown", self.rec_size)
        _, self.rec_panels = imgui.checkbox("include the panels", self.rec_panels)
        if rec.active:
            imgui.push_style_color(imgui.Col_.button, _v4((0.75, 0.16, 0.16, 1.0)))
            if imgui.button("Stop recording  (Ctrl+R)"):
                self.toggle_record()
            imgui.pop_style_color()
        else:
            if imgui.button("Record  (Ctrl+R)"):
                self.toggle_record()
            imgui.same_line()
            imgui.begin_disabled(not self._can_solve_record())
            if imgui.button("Solve and record"):
                self.solve_and_record()
            imgui.end_disabled()
        imgui.set_next_item_width(110)
        _, self.rec_ipf = imgui.slider_int("iterations / frame", int(self.rec_ipf), 1, 20)
        imgui.set_next_item_width(110)
        _, self.rec_hold = imgui.slider_float("hold at end (s)", float(self.rec_hold), 0.0, 5.0, "%.1f")
        status = rec.status
        if status:
            col = (1.0, 0.45, 0.45, 1.0) if rec.active or rec.error else (0.6, 0.85, 0.6, 1.0)
            imgui.push_text_wrap_pos(0.0)
            imgui.text_colored(_v4(col), status)
            imgui.pop_text_wrap_pos()

    def _solver_panel(self) -> None:
        st = self.app.state
        s = st.settings
        imgui.set_next_item_width(-1)
        if imgui.begin_combo("##method", self._method_label(st.method)):
            for m in solving.methods():
                if imgui.selectable(m.label, m.key == st.method)[0]:
                    C.set_method(st, m.key)
            imgui.end_combo()
        if imgui.radio_button("Converge every frame", st.mode is Mode.CONVERGE):
            C.set_mode(st, Mode.CONVERGE)
        if imgui.radio_button("Incremental: one step / frame", st.mode is Mode.INCREMENTAL):
            C.set_mode(st, Mode.INCREMENTAL)
        imgui.push_item_width(150)
        if st.mode is Mode.INCREMENTAL:
            ch, v = imgui.slider_int("steps per frame", st.iterations_per_frame, 1, 20)
            if ch:
                st.iterations_per_frame = v
        ch, v = imgui.slider_int("max iterations", s.max_iterations, 1, 500)
        if ch:
            self._set(max_iterations=int(v))
        ch, v = imgui.slider_int("restarts on stall", s.restarts, 0, 5)
        if imgui.is_item_hovered():
            imgui.set_tooltip("when a solve gets stuck short of a reachable target, start again from a\n"
                              "perturbed pose (better success, but the pose can jump)")
        if ch:
            self._set(restarts=int(v))
        # chain length
        n_chain = len(st.skeleton.chain_dofs(st.effector)) and len(
            {int(b) for b in st.skeleton.layout.bone[st.skeleton.chain_dofs(st.effector)]}) if st.effector else 0
        to_root = s.chain_length is None
        ch, to_root_new = imgui.checkbox("chain to root", to_root)
        if ch:
            C.set_chain_length(st, None if to_root_new else max(1, n_chain or 3))
        if not to_root:
            imgui.same_line()
            imgui.set_next_item_width(90)
            ch, v = imgui.slider_int("bones##chain", s.chain_length, 1, max(n_chain, s.chain_length, 2))
            if ch:
                C.set_chain_length(st, v)
        tol = 0.0 if s.tolerance is None else s.tolerance
        ch, v = imgui.input_float("tolerance (0=auto)", tol, 0.0, 0.0, "%.5f")
        if ch:
            self._set(tolerance=None if v <= 0 else float(v))
        ch, v = imgui.checkbox("joint limits", s.limits)
        if ch:
            self._set(limits=v)
        imgui.same_line()
        ch, v = imgui.checkbox("move root", s.root_translation or s.root_rotation)
        if imgui.is_item_hovered():
            imgui.set_tooltip("let the solver turn and move the root (the hips) too;\n"
                              "off: the character stays where it stands")
        if ch:
            self._set(root_translation=v, root_rotation=v)
        solver = self._solver_name()
        if solver in ("jacobian", "dls"):
            ch, v = imgui.slider_float("step (alpha)", s.step, 0.05, 1.0, "%.2f")
            if ch:
                self._set(step=float(v))
            mdt = 0.0 if s.max_dtheta is None else math.degrees(s.max_dtheta)
            ch, v = imgui.slider_float("max angle/step", mdt, 0.0, 90.0, "%.1f deg")
            if ch:
                self._set(max_dtheta=None if v <= 0 else math.radians(v))
        if solver == "jacobian":
            ch, v = imgui.slider_float("SVD tolerance", s.svd_rcond, 1e-8, 1e-1, "%.1e", imgui.SliderFlags_.logarithmic)
            if ch:
                self._set(svd_rcond=float(v))
            if self._method().overrides and dict(self._method().overrides).get("jacobian") == "numeric":
                ch, v = imgui.slider_float("FD delta", s.fd_delta, 1e-9, 1e-2, "%.1e", imgui.SliderFlags_.logarithmic)
                if ch:
                    self._set(fd_delta=float(v))
        if solver == "dls":
            auto = s.damping is None
            ch, v = imgui.checkbox("adaptive damping", auto)
            if ch:
                self._set(damping=None if v else 0.01)
            if not auto:
                ch, v = imgui.slider_float("damping", s.damping, 1e-4, 1.0, "%.4f", imgui.SliderFlags_.logarithmic)
                if ch:
                    self._set(damping=float(v))
        if solver == "ccd":
            ma = 0.0 if s.max_angle is None else math.degrees(s.max_angle)
            ch, v = imgui.slider_float("max angle/hinge", ma, 0.0, 90.0, "%.1f deg")
            if ch:
                self._set(max_angle=None if v <= 0 else math.radians(v))
        imgui.pop_item_width()

    def _method(self):
        return solving.method_by_key(self.app.state.method)

    def _solver_name(self) -> str:
        try:
            return self._method().solver
        except Exception:
            return ""

    def _set(self, **kw) -> None:
        try:
            C.set_settings(self.app.state, **kw)
        except Exception as exc:  # IkposeError from validated()
            self.app.state.error(str(exc), time.time())

    def _goals_panel(self) -> None:
        st = self.app.state
        if not st.goals:
            imgui.text_disabled("No goals. Click and drag a bone; P pins one.")
        remove = None
        if st.goals and imgui.begin_table("goals", 4, imgui.TableFlags_.sizing_stretch_prop | imgui.TableFlags_.row_bg):
            imgui.table_setup_column("bone", 0, 2.0)
            imgui.table_setup_column("kind", 0, 1.2)
            imgui.table_setup_column("weight", 0, 1.8)
            imgui.table_setup_column("", 0, 0.6)
            for i, g in enumerate(st.goals):
                imgui.table_next_row()
                imgui.table_next_column()
                col = DEFAULT_STYLE.pinned if g.pinned else DEFAULT_STYLE.effector
                imgui.text_colored(_v4(col), g.bone)
                imgui.table_next_column()
                imgui.text("pinned" if g.pinned else "target")
                imgui.table_next_column()
                imgui.set_next_item_width(-1)
                ch, v = imgui.slider_float(f"##w{i}", g.weight, 0.01, 1000.0, "%.3g", imgui.SliderFlags_.logarithmic)
                if ch:
                    C.set_goal_weight(st, g.bone, v)
                imgui.table_next_column()
                if imgui.small_button(f"x##g{i}"):
                    remove = g.bone
            imgui.end_table()
        if remove:
            C.remove_goal(st, remove)
        if st.goals and imgui.button("Clear all goals"):
            C.clear_goals(st)
        if st.effector:
            imgui.same_line()
            g = st.goal_for(st.effector)
            if imgui.button("Unpin selected (P)" if (g and g.pinned) else "Pin selected (P)"):
                C.toggle_pin(st, st.effector)

    def _stats_panel(self) -> None:
        st = self.app.state
        s = st.stats
        app = self.app
        ft = app.frame_times[-60:]
        fms = float(np.median(ft)) if ft else 0.0
        imgui.text(f"{st.fps:5.1f} fps   frame {fms:5.2f} ms   solver {_fmt_ms(s.time_ms)} ms")
        status = s.reason or "idle"
        col = (0.45, 0.85, 0.45, 1) if s.converged else (0.95, 0.75, 0.30, 1) if s.reason else (0.6, 0.6, 0.6, 1)
        imgui.text_colored(_v4(col), f"{status}")
        imgui.same_line()
        imgui.text(f"  {s.iterations} it this frame, {s.total_iterations} in solve, error {_fmt_err(s.error)}")
        hist = np.asarray(s.history, dtype=float)
        if len(hist) < 2:
            hist = self._last_hist
        else:
            self._last_hist = hist
        if len(hist) < 2:
            imgui.text_disabled("Drag a bone: the error of each iteration is plotted here.")
        elif len(hist) < 2:
            imgui.text_disabled("error against iteration: drag a target to see the solve")
        elif implot.begin_plot("##err", imgui.ImVec2(-1, 150)):
            _setup_error_plot(len(hist))
            y = np.maximum(hist, 1e-12)
            implot.plot_line(self._method_label(st.method), np.arange(len(y), dtype=float), y,
                             implot.Spec(line_color=_v4(DEFAULT_STYLE.effector), line_weight=2.0))
            implot.end_plot()

    def _fk_panel(self) -> None:
        st = self.app.state
        skel = st.skeleton
        if st.effector is None:
            imgui.text_disabled("Select a bone to edit its dofs.")
            return
        b = skel.index(st.effector)
        sl = skel.dof_slice(b)
        self._heading(st.effector)
        if sl.stop == sl.start:
            imgui.text_disabled("this bone has no dofs")
        from ikpose.skeleton import DofKind

        for d in range(sl.start, sl.stop):
            kind = DofKind(int(skel.layout.kind[d]))
            lo, hi = skel.limits[d]
            v = float(st.pose.dofs[d])
            imgui.set_next_item_width(-60)
            if kind.is_rotation:
                lo_d = math.degrees(lo) if math.isfinite(lo) else -180.0
                hi_d = math.degrees(hi) if math.isfinite(hi) else 180.0
                ch, nv = imgui.slider_float(f"{kind.token}##dof{d}", math.degrees(v), lo_d, hi_d, "%.1f deg")
                nv = math.radians(nv)
            else:
                span = 10.0 * max(1.0, abs(v))
                ch, nv = imgui.slider_float(f"{kind.token}##dof{d}", v, lo if math.isfinite(lo) else -span,
                                            hi if math.isfinite(hi) else span, "%.3f")
            if imgui.is_item_activated():
                C.begin_edit(st, f"edit {skel.dof_names()[d]}")
            if ch:
                C.set_dof(st, d, nv)
        e = st.fk().ends[b]
        imgui.text_disabled(f"end  {e[0]:8.3f} {e[1]:8.3f} {e[2]:8.3f}")

    def _pose_panel(self) -> None:
        st = self.app.state
        if imgui.button("Reset to rest"):
            C.reset_rest(st)
        imgui.same_line()
        if imgui.button("Reset to AMC frame"):
            C.reset_frame(st)
        imgui.set_next_item_width(-80)
        _, self.save_path = imgui.input_text("##save", self.save_path)
        imgui.same_line()
        if imgui.button("Save AMC"):
            C.save_pose(st, self.save_path, now=time.time())
        imgui.text_disabled(f"undo steps: {len(st.history)}   redo: {len(st.history._redo)}")

    def _compare_panel(self) -> None:
        st = self.app.state
        c = st.compare
        ch, v = imgui.checkbox("ghost overlay", c.overlay)
        if ch:
            c.overlay = v
            st.touch()
        imgui.same_line()
        if imgui.button("Restart race"):
            solving.compare_restart(st)
        imgui.same_line()
        if imgui.button("Exit"):
            solving.compare_stop(st)
            return
        if imgui.begin_table("runs", 4, imgui.TableFlags_.row_bg | imgui.TableFlags_.sizing_stretch_prop):
            for name, wgt in (("solver", 3.0), ("it", 0.8), ("ms", 1.0), ("error", 1.3)):
                imgui.table_setup_column(name, 0, wgt)
            imgui.table_headers_row()
            for i, r in enumerate(c.runs):
                imgui.table_next_row()
                imgui.table_next_column()
                imgui.set_next_item_width(-1)
                if imgui.begin_combo(f"##run{i}", self._method_label(r.method)):
                    for m in solving.methods():
                        if imgui.selectable(m.label, m.key == r.method)[0]:
                            r.method = m.key
                            if i == 0:
                                st.method = m.key
                            solving.compare_restart(st)
                    imgui.end_combo()
                imgui.same_line()
                imgui.table_next_column()
                imgui.text_colored(_v4(run_color(i)), f"{r.stats.total_iterations}")
                imgui.table_next_column()
                imgui.text(_fmt_ms(r.stats.time_ms))
                imgui.table_next_column()
                imgui.text(_fmt_err(r.stats.error))
            imgui.end_table()
        if imgui.button("+ add solver") and len(c.runs) < 6:
            keys = [m.key for m in solving.methods()]
            used = {r.method for r in c.runs}
            nxt = next((k for k in keys if k not in used), keys[0])
            from ikpose.app.state import CompareRun

            c.runs.append(CompareRun(nxt, (c.start_pose or st.pose).copy()))
            solving.compare_restart(st)
            C.frame_all(st)
        if len(c.runs) > 2:
            imgui.same_line()
            if imgui.button("- remove last"):
                c.runs.pop()
                C.frame_all(st)
        longest = max((len(r.stats.history) for r in c.runs), default=0)
        if longest < 2:
            imgui.text_disabled("error against iteration: drag a target to start the race")
        elif implot.begin_plot("error vs iteration##cmp", imgui.ImVec2(-1, 190)):
            _setup_error_plot(longest)
            for i, r in enumerate(c.runs):
                hist = np.maximum(np.asarray(r.stats.history, dtype=float), 1e-12)
                if len(hist):
                    implot.plot_line(f"{self._method_label(r.method)}##{i}", np.arange(len(hist), dtype=float), hist,
                                     implot.Spec(line_color=_v4(run_color(i)), line_weight=2.0))
            implot.end_plot()

    # ------------------------------------------------------------------ view overlays
    def _overlays(self) -> None:
        st = self.app.state
        dl = imgui.get_background_draw_list()
        rects = C.view_rects(st)
        c = st.compare
        if c.enabled and c.runs:
            labels = list(enumerate(c.runs)) if not c.overlay else list(enumerate(c.runs))
            for i, r in labels:
                x, y, w, h = rects[i] if not c.overlay else rects[0]
                yy = y + 10 + (22 * i if c.overlay else 0)
                head = self._short_label(r.method)
                s = r.stats
                ms = _fmt_ms(s.time_ms)
                line = f"{s.total_iterations} it   {ms + ' ms   ' if ms != '-' else ''}err {_fmt_err(s.error)}   {s.reason}"
                tw = max(imgui.calc_text_size(head).x, imgui.calc_text_size(line).x)
                box_h = 40 if not c.overlay else 20
                dl.add_rect_filled(imgui.ImVec2(x + 8, yy - 4), imgui.ImVec2(x + 26 + tw + 10, yy + box_h),
                                   _u32((0.06, 0.065, 0.075, 0.78)), 5.0)
                dl.add_rect_filled(imgui.ImVec2(x + 14, yy + 3), imgui.ImVec2(x + 22, yy + 11), _u32(run_color(i)), 2.0)
                if c.overlay:
                    dl.add_text(imgui.ImVec2(x + 28, yy - 1), _u32((0.95, 0.95, 0.97, 1)), f"{head}:  {line}")
                else:
                    dl.add_text(imgui.ImVec2(x + 28, yy - 1), _u32((0.95, 0.95, 0.97, 1)), head)
                    dl.add_text(imgui.ImVec2(x + 28, yy + 17), _u32((0.75, 0.77, 0.80, 1)), line)
            for x, y, w, h in rects[1:]:
                dl.add_line(imgui.ImVec2(x - 1, y), imgui.ImVec2(x - 1, y + h), _u32((0.05, 0.05, 0.06, 1)), 2.0)
        # status line at the bottom of the view
        x, y, w, h = st.viewport
        parts = []
        if st.effector:
            cl = st.settings.chain_length
            parts.append(f"effector {st.effector}  |  chain {'to root' if cl is None else cl}")
        else:
            parts.append("click a bone to select it, drag to move its target")
        if st.pinned:
            parts.append(f"pins: {', '.join(st.pinned)}")
        parts.append(self._method_label(st.method) + (" (incremental)" if st.mode is Mode.INCREMENTAL else ""))
        if st.hover and st.hover != st.effector:
            parts.append(f"hover {st.hover}")
        if st.status != self._status[0]:
            self._status = (st.status, time.time())
        if st.status and time.time() - self._status[1] < STATUS_SECONDS:  # a notice fades out
            parts.append(st.status)
        text = "   \u2022   ".join(parts)
        ty = y + h - 26
        tw = imgui.calc_text_size(text).x
        dl.add_rect_filled(imgui.ImVec2(x + 8, ty - 3), imgui.ImVec2(x + 20 + tw, ty + 19),
                           _u32((0.06, 0.065, 0.075, 0.72)), 5.0)
        dl.add_text(imgui.ImVec2(x + 14, ty), _u32((0.86, 0.88, 0.92, 1)), text)
        # legend (top right of the view)
        if not c.enabled:
            items = [("effector", DEFAULT_STYLE.effector), ("chain", DEFAULT_STYLE.chain),
                     ("pinned", DEFAULT_STYLE.pinned), ("target", DEFAULT_STYLE.target_marker)]
            lx = x + w - 92
            ly = y + 10
            dl.add_rect_filled(imgui.ImVec2(lx - 8, ly - 5), imgui.ImVec2(x + w - 8, ly + 4 * 19 + 2),
                               _u32((0.06, 0.065, 0.075, 0.60)), 5.0)
            for k, (name, col) in enumerate(items):
                yy = ly + 19 * k
                dl.add_circle_filled(imgui.ImVec2(lx + 5, yy + 8), 5.0, _u32(col))
                dl.add_text(imgui.ImVec2(lx + 16, yy), _u32((0.85, 0.86, 0.9, 1)), name)

    def _banner(self) -> None:
        st = self.app.state
        errs = [m for m in st.messages if m.kind == "error"]
        if len(errs) <= self._dismissed:
            return
        msg = errs[-1]
        x, y, w, h = st.viewport
        w = max(w - 110, 200)  # leave the legend in the top-right corner visible
        imgui.set_next_window_pos(imgui.ImVec2(x + 12, y + 12))
        imgui.set_next_window_size(imgui.ImVec2(max(w - 24, 100), 0))
        imgui.push_style_color(imgui.Col_.window_bg, _u32((0.55, 0.12, 0.14, 0.96)))
        flags = (imgui.WindowFlags_.no_decoration | imgui.WindowFlags_.no_move | imgui.WindowFlags_.no_saved_settings
                 | imgui.WindowFlags_.always_auto_resize * 0)
        imgui.begin("##error_banner", None, flags)
        self._heading("Could not complete that")
        imgui.push_text_wrap_pos(max(w - 110, 100))
        imgui.text_wrapped(msg.text)
        imgui.pop_text_wrap_pos()
        if msg.kept:
            imgui.text_disabled("The skeleton and pose were left as they were.")
        imgui.same_line(max(w - 110, 100))
        if imgui.button("Dismiss"):
            self._dismissed = len(errs)
        imgui.end()
        imgui.pop_style_color()

    def _save_popup(self) -> None:
        st = self.app.state
        if self.open_save:
            imgui.open_popup("Save pose as AMC")
            self.open_save = False
        if imgui.begin_popup_modal("Save pose as AMC", None, imgui.WindowFlags_.always_auto_resize)[0]:
            imgui.text("File:")
            imgui.set_next_item_width(420)
            _, self.save_path = imgui.input_text("##savepath", self.save_path)
            if imgui.button("Save", imgui.ImVec2(100, 0)):
                C.save_pose(st, self.save_path, now=time.time())
                imgui.close_current_popup()
            imgui.same_line()
            if imgui.button("Cancel", imgui.ImVec2(100, 0)):
                imgui.close_current_popup()
            imgui.end_popup()

    def _help_window(self) -> None:
        if not self.show_help:
            return
        st = self.app.state
        x, y, w, h = st.viewport
        imgui.set_next_window_pos(imgui.ImVec2(x + w / 2, y + h / 2), imgui.Cond_.appearing, imgui.ImVec2(0.5, 0.5))
        imgui.set_next_window_size(imgui.ImVec2(min(620, w - 20), 0), imgui.Cond_.appearing)
        ok, opened = imgui.begin("Mouse and keys", True, imgui.WindowFlags_.no_saved_settings | imgui.WindowFlags_.no_collapse)
        if ok and imgui.begin_table("bindings", 2, imgui.TableFlags_.row_bg | imgui.TableFlags_.sizing_stretch_prop):
            for k, v in BINDINGS:
                imgui.table_next_row()
                imgui.table_next_column()
                imgui.text_colored(_v4((0.55, 0.78, 1.0, 1.0)), k)
                imgui.table_next_column()
                imgui.text_wrapped(v)
            imgui.end_table()
        imgui.end()
        if opened is False:
            self.show_help = False

    # ------------------------------------------------------------------ file dialogs
    def _browse(self, kind: str) -> None:
        try:
            from imgui_bundle import portable_file_dialogs as pfd

            filt = ["Acclaim skeleton", "*.asf", "All files", "*"] if kind == "asf" else ["Acclaim motion", "*.amc", "All files", "*"]
            start = os.path.dirname(self.asf_path if kind == "asf" else (self.amc_path or self.asf_path)) or os.getcwd()
            self.dialog = (kind, pfd.open_file("Open " + ("skeleton" if kind == "asf" else "motion"), start, filt))
        except Exception as exc:
            self.app.state.info(f"no file dialog on this system ({exc}); type a path instead")

    def _poll_dialog(self) -> None:
        if self.dialog is None:
            return
        kind, dlg = self.dialog
        try:
            if not dlg.ready(0):
                return
            res = dlg.result()
        except Exception:
            res = []
        self.dialog = None
        if not res:
            return
        st = self.app.state
        if kind == "asf":
            self.asf_path = res[0]
            C.load_skeleton_file(st, res[0], now=time.time())
            self._bone_order = None
        else:
            self.amc_path = res[0]
            C.load_amc_file(st, res[0], None, now=time.time())

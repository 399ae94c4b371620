"""The save dialog in the real app (glfw null platform + EGL, imgui key events): Enter saves
and closes it, Esc closes it without saving; the help window fits its rows."""

from __future__ import annotations

from test_gui_recording import run_app_script

SCRIPT = """
import os
from imgui_bundle import imgui
def key(k, down):
    imgui.get_io().add_key_event(k, down)
def hook(app, frame):
    ui = app.ui
    if frame == 2:
        ui.save_path = os.path.abspath("by_enter.amc")
        ui.open_save = True
    elif frame == 6:
        key(imgui.Key.enter, True)
    elif frame == 7:
        key(imgui.Key.enter, False)
    elif frame == 12:
        print("AFTER_ENTER", os.path.exists("by_enter.amc"), imgui.is_popup_open("Save pose as AMC"), flush=True)
        ui.save_path = os.path.abspath("by_esc.amc")
        ui.open_save = True
    elif frame == 16:
        key(imgui.Key.escape, True)
    elif frame == 17:
        key(imgui.Key.escape, False)
    elif frame == 22:
        print("AFTER_ESC", os.path.exists("by_esc.amc"), imgui.is_popup_open("Save pose as AMC"), flush=True)
        ui.show_help = True
    elif frame == 28:
        w = imgui.internal.find_window_by_name("Mouse and keys")
        print("HELP", w.content_size.y, w.size.y, w.scroll_max.y, flush=True)
"""


def _line(out: str, tag: str) -> list[str]:
    line = next((ln for ln in out.splitlines() if ln.startswith(tag)), None)
    assert line is not None, out[-2000:]
    return line.split()[1:]


def test_enter_saves_and_esc_cancels_the_save_dialog_and_the_help_fits(tmp_path):
    r = run_app_script(tmp_path, SCRIPT, 32)
    assert r.returncode == 0, r.stderr[-2000:]
    assert _line(r.stdout, "AFTER_ENTER") == ["True", "False"]  # saved, and the dialog closed
    assert _line(r.stdout, "AFTER_ESC") == ["False", "False"]  # nothing saved, closed
    content, size, scroll = (float(v) for v in _line(r.stdout, "HELP"))
    assert scroll == 0.0 and size >= content, (content, size)  # every row shows, nothing to scroll

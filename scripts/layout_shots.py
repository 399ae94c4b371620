"""Screenshots of the app's panels in several states, and how far any panel's content runs
past its right edge (imgui's ideal content width against the room it has): 0 everywhere
means nothing is clipped. Runs the real app headless (glfw null platform + EGL).

    python scripts/layout_shots.py --size 960x600 --out artifacts/layout/   # prints JSON

States: start (no handles), selected (a bone selected, no handles), handles (a dragged hand, a pinned
foot, every Inspector section open), options (incremental mode, a short chain, a method with its own options), compare
(three solvers after a drag), error (a failed load in the banner), help, save (the save
dialog of compare mode).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

STATES = ("start", "selected", "handles", "options", "compare", "error", "help", "save")
FRAMES_PER_STATE = 4


def overflow() -> dict:
    """Pixels each active imgui window's content runs past its right edge (> 0: clipped)."""
    from imgui_bundle import imgui

    out = {}
    for win in imgui.get_current_context().windows:
        if win.active and not win.hidden:
            cr = win.content_region_rect
            out[win.name.split("_")[0] if "/" in win.name else win.name] = round(
                float(win.content_size_ideal.x - (cr.max.x - cr.min.x)), 1)
    return out


def enter_state(app, name: str) -> None:
    from ikpose.app import commands as C
    from ikpose.app.state import Mode

    st, ui = app.state, app.ui
    if name == "selected":  # a bone selected, no handle yet: "Pin selected" under the hint
        C.select(st, "lhand")
    elif name == "handles":
        C.toggle_pin(st, "rfoot")
        C.select(st, "lhand")
        C.set_target(st, "lhand", C.end_position(st, "lhand") + [-3.0, 6.0, 2.0])
        ui.reveal.update({"Pose", "Record"})
    elif name == "options":
        C.set_mode(st, Mode.INCREMENTAL)
        C.set_chain_length(st, 3)
        C.set_method(st, "fabrik" if "fabrik" in [m.key for m in C.methods()] else "dls")
    elif name == "compare":
        C.set_mode(st, Mode.CONVERGE)
        C.set_method(st, "dls")
        C.compare_start(st, ["dls", "ccd", "jacobian-numeric"])
        C.begin_drag(st, "lhand", *C.bone_pixels(st)[0][st.skeleton.index("lhand")])
        C.drag_depth(st, 40.0)
        C.release_click(st)
        ui.reveal.update({"Pose"})
    elif name == "error":
        C.attempt(st, C.load_skeleton_file, "/no/such/folder/skeleton.asf", kept=True)  # the error in the banner
    elif name == "help":
        ui.show_help = True
    elif name == "save":  # the compare-mode save dialog
        ui.show_help = False
        ui.open_save = True


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", default="1280x720")
    ap.add_argument("--out", type=Path, required=True, help="folder for the PNGs")
    args = ap.parse_args()
    w, h = (int(v) for v in args.size.lower().split("x"))
    args.out.mkdir(parents=True, exist_ok=True)
    from ikpose.app import commands as C
    from ikpose.app.gui.main import App, AppOptions
    from ikpose.formats.loading import load_skeleton
    from ikpose.formats.resources import default_skeleton_path

    report: dict = {}

    def hook(app, frame):
        k, step = divmod(frame, FRAMES_PER_STATE)
        if k < len(STATES) and step == 0:
            enter_state(app, STATES[k])
        if k < len(STATES) and step == FRAMES_PER_STATE - 1:
            app._shot = STATES[k]

    def after_drawing(app):
        name = getattr(app, "_shot", None)
        if name:
            app._shot = None
            report[name] = overflow()
            app.save_screenshot(str(args.out / f"layout_{w}x{h}_{name}.png"))

    state = C.new_state(load_skeleton(default_skeleton_path()), window=(w, h))
    app = App(state, AppOptions(size=(w, h), headless=True, frames=FRAMES_PER_STATE * len(STATES) + 1, msaa=0,
                                script=hook))
    app.frame_hooks.append(after_drawing)
    C.frame_all(state)
    rc = app.run()
    json.dump(report, sys.stdout, indent=1)
    print()
    return rc


if __name__ == "__main__":
    raise SystemExit(main())

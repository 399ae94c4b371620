"""Compare mode: several methods chase the same target, each on its own copy of the
character (side by side, or as a ghost overlay in one view). Every change to the compare
runs goes through these commands (pure: no GL); :mod:`ikpose.app.solving` advances them.
"""

from __future__ import annotations

from ikpose.app.state import AppState, CompareRun, SolveStats
from ikpose.app.view import frame_all
from ikpose.solvers.methods import get_method, methods

#: most runs side by side
MAX_RUNS = 6


def compare_start(state: AppState, keys: list[str] | None = None) -> None:
    """Enter compare mode: one run per method (default: the current one and the most
    different other one), all starting from the current pose."""
    ms = [m.key for m in methods()]
    if keys is None:
        other = "ccd" if state.method != "ccd" else "dls"
        keys = [state.method] + ([other] if other in ms else [k for k in ms if k != state.method][:1])
    c = state.compare
    c.enabled = True
    state.resolve_before = None  # compare runs do not change the app's undoable pose
    c.start_pose = state.pose.copy()
    c.runs = [CompareRun(k, state.pose.copy()) for k in keys if k in ms]
    state.solve_pending = bool(state.handles)
    frame_all(state)


def compare_stop(state: AppState, adopt: int = 0) -> None:
    """Leave compare mode, keeping run ``adopt``'s pose as the app's pose."""
    c = state.compare
    if c.runs and 0 <= adopt < len(c.runs):
        state.pose = c.runs[adopt].pose.copy()
        state.method = c.runs[adopt].method
    c.enabled = False
    c.runs = []
    state.solve_pending = False
    frame_all(state)


def toggle_compare(state: AppState) -> None:
    """The C key and the Compare menu: enter or leave compare mode."""
    if state.compare.enabled:
        compare_stop(state)
    else:
        compare_start(state)


def compare_restart(state: AppState, pose=None) -> None:
    """Put every run back at the common start (or ``pose``) and chase the target again."""
    c = state.compare
    if pose is not None:
        c.start_pose = pose.copy()
    if c.start_pose is None:
        c.start_pose = state.pose.copy()
    for r in c.runs:
        r.pose = c.start_pose.copy()
        r.state = None
        r.done = False
        r.stats = SolveStats()
    state.solve_pending = bool(state.handles)
    state.touch()


def sync_compare(state: AppState) -> None:
    """After the app's pose changed by hand (a reset, undo, a loaded frame): a solve starts
    from it ("solve and record" too), the Stats panel is cleared; in compare mode every run starts over from it, and
    nothing chases until the next drag."""
    state.solve_start = state.pose.copy()
    state.stats = SolveStats()  # the last solve's figures belong to the pose that is gone
    if state.compare.enabled:
        compare_restart(state, state.pose)
        state.solve_pending = False


def set_overlay(state: AppState, overlay: bool) -> None:
    """Ghost overlay (all runs in one view) or side by side."""
    if bool(overlay) != state.compare.overlay:
        state.compare.overlay = bool(overlay)
        state.touch()


def set_run_method(state: AppState, index: int, key: str) -> None:
    """Run ``index`` uses method ``key`` (run 0 is the app's method); the race restarts."""
    get_method(key)
    c = state.compare
    if not 0 <= index < len(c.runs) or c.runs[index].method == key:
        return
    c.runs[index].method = key
    if index == 0:
        state.method = key
    compare_restart(state)


def set_run_aids(state: AppState, index: int, on: bool) -> None:
    """Run ``index`` solves with the posing aids (on) or as the bare method (off); the race
    restarts. The same method with and without the aids side by side is the solver comparison's
    honest comparison."""
    c = state.compare
    if not 0 <= index < len(c.runs) or c.runs[index].aids == bool(on):
        return
    c.runs[index].aids = bool(on)
    compare_restart(state)


def run_label(state: AppState, index: int, *, short: bool = True) -> str:
    """The label of compare run ``index``: its method, and "bare" where the aids are off."""
    from ikpose.solvers.methods import get_method

    r = state.compare.runs[index]
    m = get_method(r.method)
    return (m.short if short else m.label) + ("" if r.aids else " (bare)")


def add_run(state: AppState) -> None:
    """One more run (the first method not yet racing), up to :data:`MAX_RUNS`."""
    c = state.compare
    if not c.enabled or len(c.runs) >= MAX_RUNS:
        return
    keys = [m.key for m in methods()]
    used = {r.method for r in c.runs}
    c.runs.append(CompareRun(next((k for k in keys if k not in used), keys[0]), (c.start_pose or state.pose).copy()))
    compare_restart(state)
    frame_all(state)


def remove_run(state: AppState) -> None:
    """Drop the last run (two stay)."""
    c = state.compare
    if len(c.runs) > 2:
        c.runs.pop()
        frame_all(state)
        state.touch()


def run_colour(state: AppState, index: int) -> tuple[float, float, float, float]:
    """RGBA (0..1) of compare run ``index``: its method's colour (the one its videos and the
    report use), or a palette colour for a second run of the same method."""
    from ikpose.solvers.methods import PALETTE, method_colour

    runs = state.compare.runs
    key = runs[index].method if 0 <= index < len(runs) else ""
    repeat = sum(1 for r in runs[:index] if r.method == key)
    rgb = method_colour(key, index) if repeat == 0 else PALETTE[(index + repeat) % len(PALETTE)]
    return (rgb[0] / 255.0, rgb[1] / 255.0, rgb[2] / 255.0, 1.0)

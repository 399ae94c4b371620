"""What a left click in the 3D view grabs (pure: no GL).

A press on the selected bone's handle marker drags that handle: it never switches bone, even
where another bone's capsule is nearer the ray. Otherwise the press takes the best bone
under the cursor (:func:`ikpose.app.view.pick_candidates`). A press at (nearly) the spot
of the previous click, while the bone it selected is still under the cursor, grabs that
bone again (so press and drag moves it); if it is released without moving it was a
repeated click, and the selection steps to the next bone under the cursor
(:func:`ikpose.app.picking.cycle_next`): thumb, hand, fingers, thumb...
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ikpose.app.picking import cycle_next
from ikpose.app.state import AppState
from ikpose.app.view import marker_under, pick_candidates

#: two clicks this close (window pixels) are at the same spot
REPEAT_PIXELS = 4.0


@dataclass(frozen=True)
class ClickMemory:
    """The last press in the view: where, what was under it (best first), and whether a
    release without motion should step to the next of those bones."""

    pixel: tuple[float, float]
    candidates: tuple[str, ...]
    cycle: bool = False


def press_bone(state: AppState, px: float, py: float) -> str | None:
    """The bone a left press at window pixel (px, py) grabs (None: empty space); remembers
    the press in ``state.click_memory``."""
    eff = state.effector
    if marker_under(state, px, py, eff):
        state.click_memory = ClickMemory((px, py), (eff,), cycle=False)
        return eff
    cands = tuple(pick_candidates(state, px, py))
    last = state.click_memory
    again = (last is not None and eff is not None and eff in cands
             and math.hypot(px - last.pixel[0], py - last.pixel[1]) <= REPEAT_PIXELS)
    state.click_memory = ClickMemory((px, py), cands, cycle=again) if cands else None
    if again:
        return eff
    return cands[0] if cands else None


def bone_after_click(state: AppState) -> str | None:
    """After a press released without moving: the bone a repeated click switches to (the
    next one under the cursor), or None to keep the selection."""
    last = state.click_memory
    if last is None or not last.cycle or len(last.candidates) < 2:
        return None
    nxt = cycle_next(last.candidates, state.effector)
    return None if nxt == state.effector else nxt

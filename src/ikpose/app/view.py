"""The 3D views of the app: where they are in the window, what is under a pixel, and
framing the camera (pure: numpy and the core, no GL).

Coordinates are window pixels (origin top-left, as glfw reports the cursor).
"""

from __future__ import annotations

import math

import numpy as np

from ikpose.app.picking import pick_point, rank_capsule_hits
from ikpose.app.state import AppState
from ikpose.core.fk import forward_kinematics
from ikpose.render.camera import fit_camera
from ikpose.render.scene import marker_arrays
from ikpose.render.viewgeom import pick_radii, split_viewports


def view_rects(state: AppState) -> list[tuple[int, int, int, int]]:
    """Window rectangles (x, y-from-top, w, h) of the 3D views: one, or one per compare run
    side by side (ghost overlay: one)."""
    x, y, w, h = state.viewport
    c = state.compare
    n = len(c.runs) if (c.enabled and not c.overlay and c.runs) else 1
    if n <= 3 or w < 2 * 200:  # up to 3 side by side; 4 in a 2 x 2 grid ...
        return [(x + vx, y, vw, vh) for vx, _, vw, vh in split_viewports(w, h, n, gap=2)]
    cols = int(math.ceil(math.sqrt(n)))  # 3-4 runs: a 2 x 2 grid, 5-6: 3 x 2 ...
    rows = int(math.ceil(n / cols))
    out = []
    for k in range(n):
        r, col = divmod(k, cols)
        cx = split_viewports(w, 1, cols, gap=2)[col]
        cy = split_viewports(h, 1, rows, gap=2)[r]
        out.append((x + cx[0], y + cy[0], cx[2], cy[2]))
    return out


def rect_at(state: AppState, px: float, py: float) -> int | None:
    for i, (x, y, w, h) in enumerate(view_rects(state)):
        if x <= px < x + w and y <= py < y + h:
            return i
    return None


def fk_for_view(state: AppState, i: int):
    c = state.compare
    if c.enabled and not c.overlay and c.runs and i < len(c.runs):
        return forward_kinematics(state.skeleton, c.runs[i].pose)
    return state.fk()


def _view_ray(state: AppState, px: float, py: float):
    """(view index, ray origin (3,), direction (3,)) through window pixel (px, py), or None."""
    i = rect_at(state, px, py)
    if i is None:
        return None
    x, y, w, h = view_rects(state)[i]
    o, d = state.camera.ray_from_pixel(px - x, py - y, w, h)
    return i, o, d


def pick_candidates(state: AppState, px: float, py: float) -> list[str]:
    """Every bone under window pixel (px, py), in the order a click picks them
    (:func:`ikpose.app.picking.rank_capsule_hits`); empty off the skeleton."""
    ray = _view_ray(state, px, py)
    if ray is None:
        return []
    i, o, d = ray
    fk = fk_for_view(state, i)
    names = state.skeleton.names
    return [names[b] for b in rank_capsule_hits(o, d, fk.starts, fk.ends, pick_radii(state.skeleton))]


def pick(state: AppState, px: float, py: float) -> str | None:
    """The bone a click at window pixel (px, py) picks first (None: empty space)."""
    cands = pick_candidates(state, px, py)
    return cands[0] if cands else None


#: a handle marker is grabbed within this many times its drawn radius
MARKER_GRAB = 1.5


def marker_under(state: AppState, px: float, py: float, bone: str | None) -> bool:
    """True if ``bone``'s handle marker (its target sphere, as drawn) is under window pixel (px, py)."""
    g = state.handle_for(bone) if bone else None
    ray = _view_ray(state, px, py) if g is not None and g.target is not None else None
    if ray is None:
        return False
    _, o, d = ray
    kind = "pin" if g.pinned else "target"
    _, _, radius = marker_arrays([(g.target, kind)], state.skeleton.height)
    return pick_point(o, d, np.asarray(g.target, float)[None], MARKER_GRAB * radius) is not None


def bone_pixels(state: AppState, view: int = 0):
    """Window pixels (n_bones, 2) and depths (n_bones,) of every bone's end in view ``view``."""
    x, y, w, h = view_rects(state)[view]
    fk = fk_for_view(state, view)
    px, depth = state.camera.project(fk.ends, w, h)
    return px + np.array([x, y]), depth


def frame_all(state: AppState) -> None:
    fk = state.fk()
    x, y, w, h = view_rects(state)[0]
    fit_camera(state.camera, state.skeleton, np.r_[fk.starts, fk.ends], max(w, 1) / max(h, 1))
    state.touch()


def character_in_view(state: AppState, margin: float = 0.0) -> bool:
    """True if every bone's start and end is in front of the camera and inside the first
    3D view, ``margin`` pixels in from its edges."""
    fk = state.fk()
    x, y, w, h = view_rects(state)[0]
    px, depth = state.camera.project(np.r_[fk.starts, fk.ends], w, h)
    near, _ = state.camera.near_far()
    inside = (px[:, 0] >= margin) & (px[:, 0] <= w - margin) & (px[:, 1] >= margin) & (px[:, 1] <= h - margin)
    return bool(np.all(depth > near) and np.all(inside))


def frame_if_outside(state: AppState) -> bool:
    """Frame the skeleton (:func:`frame_all`) if part of it is out of the view; True if it did."""
    if character_in_view(state):
        return False
    frame_all(state)
    return True


def set_view(state: AppState, name: str) -> None:
    state.camera.set_view(name)
    state.touch()


def pole_under(state: AppState, px: float, py: float) -> str | None:
    """The bone whose pole marker (as drawn) is under window pixel (px, py), or None."""
    if not state.poles:
        return None
    ray = _view_ray(state, px, py)
    if ray is None:
        return None
    _, o, d = ray
    bones = list(state.poles)
    points = np.array([state.poles[b] for b in bones], float)
    _, _, radius = marker_arrays([(p, "pole") for p in points], state.skeleton.height)
    hit = pick_point(o, d, points, MARKER_GRAB * float(radius.max()))
    return None if hit is None else bones[int(hit)]

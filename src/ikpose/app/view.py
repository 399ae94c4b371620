"""The 3D views of the app: where they are in the window, what is under a pixel, and
framing the camera (pure: numpy and the core, no GL).

Coordinates are window pixels (origin top-left, as glfw reports the cursor).
"""

from __future__ import annotations

import math

import numpy as np

from ikpose.app.picking import pick_point, ray_capsule_entry
from ikpose.app.state import AppState
from ikpose.core.fk import forward_kinematics
from ikpose.render.camera import fit_camera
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


def pick(state: AppState, px: float, py: float) -> str | None:
    """Bone (name) whose capsule the ray through window pixel (px, py) enters first."""
    i = rect_at(state, px, py)
    if i is None:
        return None
    x, y, w, h = view_rects(state)[i]
    fk = fk_for_view(state, i)
    o, d = state.camera.ray_from_pixel(px - x, py - y, w, h)
    b = pick_bone(o, d, fk.starts, fk.ends, pick_radii(state.skeleton))
    return None if b is None else state.skeleton.names[b]


def pick_bone(origin, direction, starts, ends, radii) -> int | None:
    """Bone hit by the ray: its capsule is entered first; but a hit on a joint sphere at a
    bone's *end* (the tip a user grabs) picks the bone ending there, not the child that
    starts at the same point."""
    t = ray_capsule_entry(origin, direction, starts, ends, radii)
    if t.size == 0 or not np.isfinite(t).any():
        return None
    best = int(np.argmin(t))
    r = np.broadcast_to(np.asarray(radii, dtype=float), (len(t),))
    tip = pick_point(origin, direction, ends, 0.9 * r)
    if tip is not None:
        # the joint's nearest approach must be about as near as the first surface hit
        o = np.asarray(origin, float)
        dd = np.asarray(direction, float) / np.linalg.norm(direction)
        t_tip = float((ends[tip] - o) @ dd)
        if t_tip <= t[best] + 2.0 * r[tip] and np.isfinite(t[tip]):
            return int(tip)
    return best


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


def set_view(state: AppState, name: str) -> None:
    state.camera.set_view(name)
    state.touch()



"""Orbit camera and screen-space helpers, pure numpy (no GL, glfw or imgui).

Conventions: Y is up, a character faces +z and its left side is +x. Matrices are
row-major numpy arrays acting on column vectors (``clip = P @ V @ [x, y, z, 1]``);
upload them to GLSL as ``m.T`` (column-major). Window pixels have their origin at
the top-left corner and are continuous: pixel ``(i, j)`` covers ``[i, i+1) x [j, j+1)``,
so its centre is ``(i + 0.5, j + 0.5)``, matching glfw cursor positions.
"""

from __future__ import annotations

import copy as _copy
import math
from dataclasses import dataclass, field

import numpy as np

PITCH_LIMIT = math.radians(89.5)
"""|pitch| is clamped to this, just short of 90 degrees."""

VIEWS = {
    # name: (yaw, pitch). yaw=0, pitch=0 puts the eye on +z looking toward -z.
    "front": (0.0, 0.0),  # looking at the character's face
    "back": (math.pi, 0.0),
    "left": (math.pi / 2, 0.0),  # looking at the character's left side (eye on +x)
    "right": (-math.pi / 2, 0.0),  # looking at the character's right side (eye on -x)
    "top": (0.0, PITCH_LIMIT),  # from above; the character's front points down-screen
    "bottom": (0.0, -PITCH_LIMIT),
}


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v)
    return v / n if n > 0 else v


@dataclass
class OrbitCamera:
    """Camera orbiting ``target`` at ``distance``.

    ``yaw`` turns about +y (0 = eye on +z), ``pitch`` raises the eye (positive = above
    the target), both in radians; ``fov_y`` is the vertical field of view in radians.
    ``scene_radius`` (world units) sets near/far planes and zoom limits so that any
    skeleton size works; :meth:`frame` updates it.
    """

    target: np.ndarray = field(default_factory=lambda: np.zeros(3))
    distance: float = 5.0
    yaw: float = 0.5
    pitch: float = 0.25
    fov_y: float = math.radians(40.0)
    scene_radius: float = 1.0

    def __post_init__(self) -> None:
        self.target = np.asarray(self.target, dtype=float).reshape(3).copy()
        self.pitch = float(np.clip(self.pitch, -PITCH_LIMIT, PITCH_LIMIT))

    # --- copying ---------------------------------------------------------------
    def copy(self) -> OrbitCamera:
        """Independent copy (the target array is not shared)."""
        return _copy.deepcopy(self)

    def __copy__(self) -> OrbitCamera:
        return self.copy()

    # --- basis -----------------------------------------------------------------
    def forward(self) -> np.ndarray:
        """Unit view direction (3,), from the eye toward the target."""
        cp = math.cos(self.pitch)
        back = np.array([math.sin(self.yaw) * cp, math.sin(self.pitch), math.cos(self.yaw) * cp])
        return -back

    def right(self) -> np.ndarray:
        """Unit screen-right direction (3,); horizontal, so it is defined even looking straight down."""
        return np.array([math.cos(self.yaw), 0.0, -math.sin(self.yaw)])

    def up(self) -> np.ndarray:
        """Unit screen-up direction (3,)."""
        return np.cross(self.right(), self.forward())

    def eye(self) -> np.ndarray:
        """Eye position (3,)."""
        return self.target - self.distance * self.forward()

    # --- matrices --------------------------------------------------------------
    def view_matrix(self) -> np.ndarray:
        """World->camera (4, 4), right-handed, camera looks down -z."""
        r, u, f = self.right(), self.up(), self.forward()
        e = self.eye()
        m = np.eye(4)
        m[0, :3], m[1, :3], m[2, :3] = r, u, -f
        m[:3, 3] = -m[:3, :3] @ e
        return m

    def near_far(self) -> tuple[float, float]:
        """Clip planes from distance and scene radius: far covers the scene (and a
        ground grid several radii wide); near stays at >= far/5000 for depth precision."""
        r = max(float(self.scene_radius), 1e-12)
        far = self.distance + 12.0 * r
        near = max(self.distance - 4.0 * r, far / 5000.0)
        return near, far

    def projection_matrix(self, aspect: float) -> np.ndarray:
        """OpenGL perspective (4, 4) for ``aspect = width / height``."""
        near, far = self.near_far()
        f = 1.0 / math.tan(self.fov_y / 2.0)
        p = np.zeros((4, 4))
        p[0, 0] = f / aspect
        p[1, 1] = f
        p[2, 2] = (far + near) / (near - far)
        p[2, 3] = 2.0 * far * near / (near - far)
        p[3, 2] = -1.0
        return p

    # --- interaction -----------------------------------------------------------
    def orbit(self, d_yaw: float, d_pitch: float) -> None:
        """Turn the eye about the target (radians); pitch is clamped just short of +-90 deg."""
        self.yaw = float(math.remainder(self.yaw + d_yaw, 2.0 * math.pi))
        self.pitch = float(np.clip(self.pitch + d_pitch, -PITCH_LIMIT, PITCH_LIMIT))

    def units_per_pixel(self, depth: float, viewport_height: float) -> float:
        """World length covered by one pixel at view depth ``depth``."""
        return 2.0 * depth * math.tan(self.fov_y / 2.0) / max(float(viewport_height), 1.0)

    def pan(self, dx_pixels: float, dy_pixels: float, viewport_height: float) -> None:
        """Move the target so the point under the cursor (at target depth) follows a
        cursor motion of (dx, dy) window pixels (y down)."""
        s = self.units_per_pixel(self.distance, viewport_height)
        self.target = self.target - self.right() * (dx_pixels * s) + self.up() * (dy_pixels * s)

    def zoom(self, factor: float) -> None:
        """Scale the distance by ``factor`` (< 1 moves closer), clamped to
        [0.02, 200] x scene_radius."""
        r = max(float(self.scene_radius), 1e-12)
        self.distance = float(np.clip(self.distance * factor, 0.02 * r, 200.0 * r))

    def frame(self, points: np.ndarray, aspect: float, margin: float = 1.15) -> None:
        """Centre on ``points`` (n, 3) and back off until their bounding sphere fits
        both fields of view with ``margin``; the view direction is kept."""
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts) == 0:
            return
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        centre = (lo + hi) / 2.0
        radius = float(np.max(np.linalg.norm(pts - centre, axis=1)))
        if radius <= 0.0:
            radius = max(float(self.scene_radius), 1e-6) if len(pts) == 1 else 1e-6
        half_y = self.fov_y / 2.0
        half_x = math.atan(math.tan(half_y) * aspect)
        half = min(half_y, half_x)
        self.target = centre
        self.scene_radius = radius
        self.distance = margin * radius / math.sin(half)

    def set_view(self, name: str) -> None:
        """Snap to a named view: front (eye on +z, facing the character), back, left
        (eye on +x, the character's left side), right, top, bottom."""
        try:
            self.yaw, self.pitch = VIEWS[name]
        except KeyError:
            raise ValueError(f"unknown view {name!r}; expected one of {sorted(VIEWS)}") from None

    # --- screen space ----------------------------------------------------------
    def ray_from_pixel(self, px: float, py: float, width: float, height: float):
        """Ray through window pixel (px, py) (top-left origin).

        Returns ``(origin (3,), direction (3,) unit)``; the origin is the eye.
        """
        t = math.tan(self.fov_y / 2.0)
        aspect = width / height
        nx = 2.0 * px / width - 1.0
        ny = 1.0 - 2.0 * py / height
        d = self.right() * (nx * t * aspect) + self.up() * (ny * t) + self.forward()
        return self.eye(), _unit(d)

    def project(self, points: np.ndarray, width: float, height: float):
        """Window pixels (n, 2) (top-left origin) and view depth (n,) of ``points`` (n, 3).

        Depth is the distance along the view direction (positive in front of the
        eye); pixels of points behind the eye are meaningless (check depth > 0).
        Exact inverse of :meth:`ray_from_pixel`.
        """
        pts = np.asarray(points, dtype=float).reshape(-1, 3)
        mvp = self.projection_matrix(width / height) @ self.view_matrix()
        h = np.c_[pts, np.ones(len(pts))] @ mvp.T
        w = h[:, 3]
        with np.errstate(divide="ignore", invalid="ignore"):
            ndc = h[:, :2] / w[:, None]
        px = np.c_[(ndc[:, 0] + 1.0) * 0.5 * width, (1.0 - ndc[:, 1]) * 0.5 * height]
        return px, w  # clip w == view depth for this projection


def drag_plane_point(camera: OrbitCamera, anchor, px: float, py: float, width: float, height: float) -> np.ndarray:
    """Point (3,) under pixel (px, py) on the plane through ``anchor`` (3,) whose
    normal is the camera forward. Returns ``anchor`` if the ray is parallel to the
    plane or the plane is behind the eye."""
    anchor = np.asarray(anchor, dtype=float).reshape(3)
    o, d = camera.ray_from_pixel(px, py, width, height)
    n = camera.forward()
    denom = float(d @ n)
    if abs(denom) < 1e-9:
        return anchor.copy()
    t = float((anchor - o) @ n) / denom
    if not math.isfinite(t) or t < 0.0:
        return anchor.copy()
    return o + t * d


def depth_drag(camera: OrbitCamera, point, d_pixels: float, viewport_height: float) -> np.ndarray:
    """Move ``point`` (3,) along the line of sight through it (so it stays under the
    cursor) by ``d_pixels`` times the world size of a pixel at its depth; positive
    moves away from the eye. Never moves it behind 1% of its depth. Returns (3,)."""
    p = np.asarray(point, dtype=float).reshape(3)
    e = camera.eye()
    v = p - e
    dist = float(np.linalg.norm(v))
    if dist < 1e-12:
        v, dist = camera.forward(), 0.0
    else:
        v = v / dist
    depth = max(float(v @ camera.forward()) * dist, 1e-3 * camera.scene_radius)
    step = d_pixels * camera.units_per_pixel(depth, viewport_height)
    new_dist = max(dist + step, 0.01 * dist)
    return e + v * new_dist


def fit_camera(camera, skel, points, aspect: float, *, margin: float = 1.15) -> None:
    """Frame ``points (n, 3)`` (e.g. every bone start and end) in ``camera`` for a viewport
    of ``aspect = w / h``; keeps the view direction. ``scene_radius`` is made at least half
    the skeleton's size so clip planes and zoom limits suit the character."""
    camera.frame(points, aspect, margin=margin)
    if skel is not None:
        camera.scene_radius = max(float(camera.scene_radius), 0.5 * skel.height)

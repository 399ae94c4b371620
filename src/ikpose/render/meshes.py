"""Pure numpy mesh builders. Triangle meshes are ``(positions (k, 3), normals (k, 3))``
float32, non-indexed, counter-clockwise front faces; line sets are ``(k, 3)`` with
vertex pairs."""

from __future__ import annotations

import numpy as np

BONE_WIDEST = 0.12
"""Where along its length (fraction) the unit bone is widest."""

MAX_GRID_LINES = 10000
"""The most lines :func:`grid_lines` draws each way (a grid of 1e308 would never end)."""


def _flat(tris: np.ndarray):
    """Flat-shaded (positions, normals) for triangles (t, 3, 3), outward CCW."""
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    n /= np.linalg.norm(n, axis=1, keepdims=True)
    pos = tris.reshape(-1, 3).astype(np.float32)
    nrm = np.repeat(n, 3, axis=0).astype(np.float32)
    return pos, nrm


def octahedral_bone(widest: float = BONE_WIDEST):
    """Blender-style bone from (0,0,0) to (0,1,0): two 4-sided pyramids meeting at a
    square ring of half-width 1 (scaled per instance) at y = ``widest``. 8 flat faces,
    24 vertices."""
    head, tail = np.array([0.0, 0, 0]), np.array([0.0, 1, 0])
    ring = np.array([[1.0, widest, 0], [0, widest, -1.0], [-1.0, widest, 0], [0, widest, 1.0]])
    tris = []
    for i in range(4):
        a, b = ring[i], ring[(i + 1) % 4]
        tris.append([tail, a, b])  # toward the tip: outward normal for this winding
        tris.append([head, b, a])
    tris = np.array(tris)
    # make every face wind outward (normal away from the bone's centre line)
    centre = np.array([0.0, widest, 0.0])
    n = np.cross(tris[:, 1] - tris[:, 0], tris[:, 2] - tris[:, 0])
    flip = np.einsum("ij,ij->i", n, tris.mean(axis=1) - centre) < 0
    tris[flip] = tris[flip][:, ::-1]
    return _flat(tris)


def uv_sphere(segments: int = 20, rings: int = 12, indexed: bool = False):
    """Unit sphere (smooth normals) with ``segments`` around and ``rings`` top to bottom.

    Returns (positions, normals) non-indexed, or with ``indexed=True``
    (positions (v, 3), normals (v, 3), indices (t*3,) uint32) -- much less vertex
    work per instance on a software renderer.
    """
    th = np.linspace(0.0, np.pi, rings + 1)  # polar from +y
    ph = np.linspace(0.0, 2.0 * np.pi, segments + 1)
    T, P = np.meshgrid(th, ph, indexing="ij")
    grid = np.stack([np.sin(T) * np.sin(P), np.cos(T), np.sin(T) * np.cos(P)], axis=-1)
    grid[0], grid[-1] = (0.0, 1.0, 0.0), (0.0, -1.0, 0.0)  # exact poles
    ids = np.arange((rings + 1) * (segments + 1)).reshape(rings + 1, segments + 1)
    a, b, c, d = ids[:-1, :-1], ids[1:, :-1], ids[1:, 1:], ids[:-1, 1:]
    # the top ring's (a, c, d) and the bottom ring's (a, b, c) are degenerate (pole)
    idx = np.concatenate([np.stack([a, b, c], -1)[:-1].reshape(-1, 3),
                          np.stack([a, c, d], -1)[1:].reshape(-1, 3)])
    verts = grid.reshape(-1, 3).astype(np.float32)
    if indexed:
        return verts, verts.copy(), idx.reshape(-1).astype(np.uint32)
    pos = verts[idx.reshape(-1)]
    return pos, pos.copy()


def grid_lines(extent: float, spacing: float, y: float = 0.0, centre=(0.0, 0.0)) -> np.ndarray:
    """Lines (k, 3) of a square grid in the plane ``y``, half-size ``extent`` around
    ``centre`` (x, z), one line every ``spacing`` (aligned to world multiples); at most
    :data:`MAX_GRID_LINES` lines each way (none for sizes that are not finite)."""
    if spacing <= 0 or extent <= 0:
        raise ValueError("extent and spacing must be positive")
    cx, cz = centre
    if not np.all(np.isfinite([extent, spacing, y, cx, cz])) or 2 * extent / spacing > MAX_GRID_LINES:
        return np.zeros((0, 3), np.float32)
    i0 = np.ceil((cx - extent) / spacing)
    i1 = np.floor((cx + extent) / spacing)
    j0 = np.ceil((cz - extent) / spacing)
    j1 = np.floor((cz + extent) / spacing)
    xs = np.arange(i0, i1 + 1) * spacing
    zs = np.arange(j0, j1 + 1) * spacing
    vx = np.stack([np.c_[xs, np.full_like(xs, y), np.full_like(xs, cz - extent)],
                   np.c_[xs, np.full_like(xs, y), np.full_like(xs, cz + extent)]], 1)
    vz = np.stack([np.c_[np.full_like(zs, cx - extent), np.full_like(zs, y), zs],
                   np.c_[np.full_like(zs, cx + extent), np.full_like(zs, y), zs]], 1)
    return np.concatenate([vx.reshape(-1, 3), vz.reshape(-1, 3)]).astype(np.float32)


def default_bone_radii(starts, ends) -> np.ndarray:
    """Widest radius (n,) per bone: 10% of its length (Blender's proportion), clamped
    to [0.4%, 3.5%] of the skeleton's bounding-box diagonal so short and zero-length
    bones stay visible."""
    s = np.asarray(starts, dtype=float).reshape(-1, 3)
    e = np.asarray(ends, dtype=float).reshape(-1, 3)
    if len(s) == 0:
        return np.zeros(0)
    pts = np.concatenate([s, e])
    size = float(np.linalg.norm(pts.max(0) - pts.min(0))) or 1.0
    return np.clip(0.1 * np.linalg.norm(e - s, axis=1), 0.004 * size, 0.035 * size)

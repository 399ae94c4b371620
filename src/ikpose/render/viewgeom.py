"""Pure view geometry shared by the app and :mod:`ikpose.render.scene` (numpy only, no GL):
skeleton size, drawn / picked bone radii, side-by-side viewports."""

from __future__ import annotations

import numpy as np

from ikpose.render.meshes import default_bone_radii


def skeleton_size(skel) -> float:
    """Largest extent of the rest pose (raw units), cached on the skeleton; >= tiny floor."""
    cache = getattr(skel, "_cache", {})
    v = cache.get("scene_size")
    if v is None:
        from ikpose.fk import forward_kinematics

        fk = forward_kinematics(skel, skel.rest_pose())
        pts = np.concatenate([fk.starts, fk.ends])
        v = float(np.max(np.ptp(pts, axis=0))) if len(pts) else 1.0
        if not v > 0:
            v = float(np.sum(skel.lengths)) or 1.0
        cache["scene_size"] = v
    return v


def bone_radii(skel) -> np.ndarray:
    """Drawn (and picked) bone radii ``(n_bones,)`` from the rest pose, cached: the same
    for every pose, so bones do not swell while the character moves."""
    cache = getattr(skel, "_cache", {})
    r = cache.get("scene_radii")
    if r is None:
        from ikpose.fk import forward_kinematics

        fk = forward_kinematics(skel, skel.rest_pose())
        r = np.asarray(default_bone_radii(fk.starts, fk.ends), dtype=float)
        r.setflags(write=False)
        cache["scene_radii"] = r
    return r


def pick_radii(skel, *, min_fraction: float = 0.012) -> np.ndarray:
    """Radii for picking ``(n_bones,)``: the drawn radii, at least ``min_fraction`` of the
    skeleton size so thin fingers stay clickable."""
    return np.maximum(bone_radii(skel) * 1.15, min_fraction * skeleton_size(skel))


def split_viewports(width: int, height: int, n: int, *, gap: int = 0) -> list[tuple[int, int, int, int]]:
    """``n`` side-by-side viewports (x, y, w, h) covering ``width`` x ``height``, GL
    convention (origin bottom-left), left to right, ``gap`` pixels between them. Widths
    differ by at most one pixel; every viewport is at least 1 x 1."""
    n = max(int(n), 1)
    width, height = max(int(width), 1), max(int(height), 1)
    usable = max(width - gap * (n - 1), n)
    out = []
    x = 0
    for i in range(n):
        w = usable * (i + 1) // n - usable * i // n
        out.append((x, 0, max(w, 1), height))
        x += w + gap
    return out



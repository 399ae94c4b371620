"""Pure view geometry shared by the app and :mod:`ikpose.render.scene` (numpy only, no GL):
drawn / picked bone radii, side-by-side viewports."""

from __future__ import annotations

import weakref

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.render.meshes import default_bone_radii

#: drawn bone radii per skeleton (computed once from its rest pose)
_RADII: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def bone_radii(skel) -> np.ndarray:
    """Drawn (and picked) bone radii ``(n_bones,)`` from the rest pose, cached: the same
    for every pose, so bones do not swell while the character moves."""
    r = _RADII.get(skel)
    if r is None:
        fk = forward_kinematics(skel, skel.rest_pose())
        r = np.asarray(default_bone_radii(fk.starts, fk.ends), dtype=float)
        r.setflags(write=False)
        _RADII[skel] = r
    return r


def pick_radii(skel, *, min_fraction: float = 0.012) -> np.ndarray:
    """Radii for picking ``(n_bones,)``: the drawn radii, at least ``min_fraction`` of the
    skeleton size so thin fingers stay clickable."""
    return np.maximum(bone_radii(skel) * 1.15, min_fraction * skel.height)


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



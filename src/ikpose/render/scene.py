"""Scene helpers shared by the GUI and the headless renderers: colours, one call to draw
a posed skeleton with its effector / chain / pins / targets, camera framing, floor height
and side-by-side viewports.

Nothing here creates or owns a GL context: :func:`draw_skeleton` draws with a
:class:`~ikpose.render.SkeletonRenderer` into whatever framebuffer is bound (a window's
or an :class:`~ikpose.render.OffscreenTarget`), so ``ikpose render`` / ``screenshot`` and
the GUI look the same. Colour and marker logic (:func:`bone_colors`, :func:`joint_colors`,
:func:`marker_arrays`, :func:`bone_radii`) is pure numpy and can be used without GL.

Bone ``i`` is drawn from ``fk.starts[i]`` to ``fk.ends[i]``; the root is a zero-length
bone at the root position (only its joint sphere shows).
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np

from ikpose.render.viewgeom import bone_radii, pick_radii, split_viewports  # noqa: F401  (pure, re-exported)

RGBA = tuple[float, float, float, float]

#: target kinds understood by :func:`draw_skeleton` / :func:`marker_arrays`
TARGET_KINDS = ("target", "pin", "ghost", "pole")


@dataclass(frozen=True)
class SceneStyle:
    """Colours (RGBA floats in [0, 1]) and sizes of a scene.

    ``bone``/``joint`` for ordinary bones; ``effector`` the selected bone; ``chain`` the
    bones the solver may move for it; ``pinned`` pinned bones; ``hover`` the bone under the
    cursor (mixed in by ``hover_mix``); ``target_marker`` / ``pin_marker`` the goal
    spheres; ``tether`` the thin line from the effector to its target; ``ghost_alpha`` the
    opacity of a ghost overlay; ``background`` a flat RGB or a (top, bottom) gradient;
    ``marker_scale`` marker radius as a fraction of the skeleton height.
    """

    bone: RGBA = (0.72, 0.75, 0.80, 1.0)
    joint: RGBA = (0.86, 0.87, 0.90, 1.0)
    effector: RGBA = (1.00, 0.56, 0.12, 1.0)  # orange
    chain: RGBA = (0.30, 0.68, 1.00, 1.0)  # sky blue
    pinned: RGBA = (0.90, 0.22, 0.38, 1.0)  # crimson
    hover: RGBA = (1.00, 0.95, 0.55, 1.0)  # pale yellow
    hover_mix: float = 0.55
    target_marker: RGBA = (1.00, 0.80, 0.15, 1.0)  # amber
    pin_marker: RGBA = (0.95, 0.30, 0.45, 1.0)
    tether: RGBA = (1.00, 0.80, 0.15, 1.0)
    pole_marker: RGBA = (0.62, 0.45, 1.00, 1.0)  # violet: a knee's or elbow's pole
    ghost_alpha: float = 0.30
    background: tuple = ((0.205, 0.215, 0.240), (0.105, 0.110, 0.125))
    marker_scale: float = 0.016


DEFAULT_STYLE = SceneStyle()


def _index(skel, bone) -> int | None:
    if bone is None:
        return None
    if isinstance(bone, str):
        return skel.index(bone)
    return int(bone)


def _indices(skel, bones: Iterable) -> list[int]:
    return [i for i in (_index(skel, b) for b in bones) if i is not None]


def bone_colors(skel, *, effector=None, chain: Sequence = (), pinned: Sequence = (), hover=None,
                style: SceneStyle = DEFAULT_STYLE) -> np.ndarray:
    """RGBA per bone ``(n_bones, 4)`` float32.

    Precedence: ordinary < chain < pinned < effector; the hovered bone is mixed toward
    ``style.hover``. Bones are indices or names.
    """
    return _role_colors(skel, style.bone, chain, pinned, effector, hover, style)


def _role_colors(skel, base, chain, pinned, effector, hover, style: SceneStyle) -> np.ndarray:
    """``base`` everywhere, then chain < pinned < effector on top, hover mixed in."""
    c = np.tile(np.asarray(base, np.float32), (skel.n_bones, 1))
    for bones, color in ((_indices(skel, chain), style.chain), (_indices(skel, pinned), style.pinned)):
        if bones:
            c[bones] = color
    e = _index(skel, effector)
    if e is not None:
        c[e] = style.effector
    h = _index(skel, hover)
    if h is not None:
        m = float(style.hover_mix)
        c[h, :3] = (1 - m) * c[h, :3] + m * np.asarray(style.hover[:3], np.float32)
    return c


def joint_colors(skel, *, effector=None, pinned: Sequence = (), hover=None,
                 style: SceneStyle = DEFAULT_STYLE) -> np.ndarray:
    """RGBA per joint sphere ``(n_bones, 4)`` (the sphere at bone i's end): light grey,
    effector / pinned / hovered ends coloured like their bones."""
    return _role_colors(skel, style.joint, (), pinned, effector, hover, style)


def marker_arrays(targets, skel_size: float, *, style: SceneStyle = DEFAULT_STYLE):
    """``targets`` [(pos (3,), kind)] -> (positions (m, 3), colors (m, 4), radii (m,)).

    kind ``"target"`` (the dragged effector's goal), ``"pin"`` (a pinned bone's goal,
    drawn smaller), ``"ghost"`` (a faded target, e.g. another solver's) or ``"pole"`` (a
    limb's pole point)."""
    pos, col, rad = [], [], []
    base = float(style.marker_scale) * float(skel_size)
    for p, kind in targets:
        pos.append(np.asarray(p, float).reshape(3))
        if kind == "pin":
            col.append(style.pin_marker)
            rad.append(0.7 * base)
        elif kind == "pole":
            col.append(style.pole_marker)
            rad.append(0.75 * base)
        elif kind == "ghost":
            c = style.target_marker
            col.append((c[0] * 0.6, c[1] * 0.6, c[2] * 0.6, 1.0))
            rad.append(0.8 * base)
        else:
            col.append(style.target_marker)
            rad.append(base)
    if not pos:
        return np.zeros((0, 3)), np.zeros((0, 4), np.float32), np.zeros(0)
    return np.array(pos), np.array(col, np.float32), np.array(rad)


def floor_height(ends) -> float:
    """Ground height for the grid: the lowest y among the points ``(n, 3)`` (bone ends
    and, if passed, starts); 0 for an empty set."""
    e = np.asarray(ends, dtype=float).reshape(-1, 3)
    e = e[np.all(np.isfinite(e), axis=1)]
    return float(e[:, 1].min()) if len(e) else 0.0


def draw_skeleton(renderer, camera, skel, fk, viewport, *, effector=None, chain: Sequence = (),
                  pinned: Sequence = (), hover=None, targets: Sequence = (), ghost: bool = False,
                  clear: bool = True, style: SceneStyle = DEFAULT_STYLE, grid: bool = True,
                  grid_y: float | None = None, show_axes: bool = True, tether: bool = True,
                  bone_color=None, framebuffer=None, lines: Sequence = ()) -> None:
    """Draw a posed skeleton with ``renderer`` into ``viewport`` (x, y, w, h; GL
    convention, bottom-left origin) of the bound framebuffer (or ``framebuffer``).

    ``fk``: an :class:`~ikpose.fk.FKResult` (``starts``/``ends`` are used).
    ``effector``, ``chain``, ``pinned``, ``hover``: bones (names or indices) to colour.
    ``targets``: [(pos (3,), kind)] with kind in :data:`TARGET_KINDS`; with ``tether`` a
    thin line joins the effector's end to the first ``"target"``.
    ``ghost``: semi-transparent overlay (use ``clear=False``; ``style.ghost_alpha``).
    ``bone_color``: one RGBA for every bone (e.g. a per-solver tint in compare mode),
    overriding the role colours except the effector's.
    ``grid_y``: ground height (default :func:`floor_height` of the pose).
    ``lines``: [(a (3,), b (3,))] thin guide lines in the pole colour (pole -> knee).
    """
    x, y, w, h = (int(v) for v in viewport)
    aspect = max(w, 1) / max(h, 1)
    starts = np.asarray(fk.starts, dtype=float).reshape(-1, 3)
    ends = np.asarray(fk.ends, dtype=float).reshape(-1, 3)
    size = skel.height
    radii = bone_radii(skel)
    if bone_color is not None:
        bcol = np.tile(np.asarray(bone_color, np.float32), (skel.n_bones, 1))
        e = _index(skel, effector)
        if e is not None:
            bcol[e] = style.effector
        jcol = np.tile(np.asarray(style.joint, np.float32), (skel.n_bones, 1))
    else:
        bcol = bone_colors(skel, effector=effector, chain=chain, pinned=pinned, hover=hover, style=style)
        jcol = joint_colors(skel, effector=effector, pinned=pinned, hover=hover, style=style)
    jrad = 0.55 * radii
    e = _index(skel, effector)
    if e is not None:
        jrad = jrad.copy()
        jrad[e] = max(jrad[e], 0.6 * radii.max(initial=0.0))
    mpos, mcol, mrad = marker_arrays(targets, size, style=style)
    if tether and e is not None:
        goal = next((np.asarray(p, float) for p, k in targets if k == "target"), None)
        if goal is not None and np.linalg.norm(goal - ends[e]) > 1e-3 * size:
            starts = np.r_[starts, ends[e][None]]
            ends = np.r_[ends, goal[None]]
            bcol = np.r_[bcol, np.asarray(style.tether, np.float32)[None]]
            jcol = np.r_[jcol, np.asarray(style.tether, np.float32)[None]]
            radii = np.r_[radii, 0.0025 * size]
            jrad = np.r_[jrad, 0.0]
    for a, b in lines:
        starts = np.r_[starts, np.asarray(a, float).reshape(1, 3)]
        ends = np.r_[ends, np.asarray(b, float).reshape(1, 3)]
        bcol = np.r_[bcol, np.asarray(style.pole_marker, np.float32)[None]]
        jcol = np.r_[jcol, np.asarray(style.pole_marker, np.float32)[None]]
        radii = np.r_[radii, 0.0018 * size]
        jrad = np.r_[jrad, 0.0]
    if grid_y is None:
        grid_y = floor_height(np.r_[np.asarray(fk.starts).reshape(-1, 3), np.asarray(fk.ends).reshape(-1, 3)])
    renderer.draw(
        camera.view_matrix(), camera.projection_matrix(aspect), starts, ends, bcol,
        bone_radius=radii, joint_radius=jrad, joint_colors=jcol,
        markers=(mpos, mcol, mrad) if len(mpos) else None,
        grid_y=grid_y if grid else None, show_axes=show_axes,
        ghost=ghost, ghost_alpha=style.ghost_alpha, viewport=(x, y, w, h), clear=clear,
        background=style.background, framebuffer=framebuffer,
    )

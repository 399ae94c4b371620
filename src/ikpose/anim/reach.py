"""Where a leg can reach, and the hips' move that helps it (a clean-up's bounded root move).

:func:`leg_reach` gives each leg's hip joint over the clip and how far its ankle may be from
it; :func:`reach_need` the move of the hips that brings every ankle target within it;
:func:`smooth_offsets` caps such moves and spreads them without a jump; :func:`within_reach`
pulls a foot that still cannot be reached toward its hip, as one piece.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ikpose.core.fk import forward_kinematics
from ikpose.core.limbs import limb_segments, limbs
from ikpose.core.skeleton import Pose, Skeleton


@dataclass(frozen=True)
class HipsMove:
    """The hips' move where a leg could not reach: ``offset (F, 3)`` added to the root's
    translation (raw units), ``frames`` how many frames moved, ``largest`` the largest move."""

    offset: np.ndarray
    frames: int
    largest: float


#: how far a leg may stretch, as a fraction of its full length (a straight knee is a singularity)
REACH = 0.995


def leg_reach(skel: Skeleton, poses: Pose, points) -> list[tuple[int, list[int], np.ndarray, np.ndarray]]:
    """Per leg with an ankle point: ``(ankle point index, the leg's point indices, hip (F, 3),
    reach (F,))``: the hip joint on each frame and how far the ankle may be from it (:data:`REACH`
    of the leg's length, or the clip's own stretch on that frame if longer)."""
    fk = forward_kinematics(skel, poses)
    starts, ends = np.asarray(fk.starts), np.asarray(fk.ends)
    out = []
    for leg in [m for m in limbs(skel) if m.kind == "leg"]:
        seg = limb_segments(skel, leg)
        mine = [k for k, p in enumerate(points) if p.leg == leg.name]
        ankle = [k for k in mine if seg is not None and points[k].bone == seg[1]]
        if not ankle:
            continue
        upper, lower = seg
        hip = starts[:, upper]
        length = float(skel.lengths[upper] + skel.lengths[lower])
        out.append((ankle[0], mine, hip, np.maximum(REACH * length, np.linalg.norm(ends[:, lower] - hip, axis=-1))))
    return out


def reach_need(legs: list, targets: np.ndarray) -> np.ndarray:
    """``(F, 3)`` the move of the hips that brings every leg's ankle target within reach
    (``legs``: :func:`leg_reach`)."""
    need = np.zeros((len(targets), 3))
    for k, _, hip, limit in legs:
        v = targets[:, k] - hip
        d = np.linalg.norm(v, axis=-1)
        need += v / np.maximum(d, 1e-12)[:, None] * np.maximum(d - limit, 0.0)[:, None]
    return need


def within_reach(legs: list, targets: np.ndarray, offset: np.ndarray) -> np.ndarray:
    """``targets`` with each leg's foot moved (as one piece) toward its hip, moved by
    ``offset (F, 3)``, where the ankle would be out of reach (``legs``: :func:`leg_reach`):
    the foot gives way smoothly instead of the knee snapping straight."""
    out = targets.copy()
    for k, mine, hip, limit in legs:
        v = targets[:, k] - (hip + offset)
        d = np.linalg.norm(v, axis=-1)
        back = v / np.maximum(d, 1e-12)[:, None] * np.maximum(d - limit, 0.0)[:, None]
        out[:, mine] -= back[:, None]
    return out


def smooth_offsets(need: np.ndarray, cap: float, smooth: int) -> np.ndarray:
    """``need (F, 3)`` capped at length ``cap`` and spread smoothly: the largest need within
    ``smooth`` frames of each frame, averaged over a Hann window of that width (each frame
    gets at least what it needs, up to the cap; nothing jumps)."""
    F = len(need)

    def capped(x):
        n = np.linalg.norm(x, axis=-1)
        return x * np.minimum(1.0, cap / np.maximum(n, 1e-300))[:, None]

    need = capped(need)
    if smooth <= 0 or not need.any():
        return need
    idx = np.arange(F)[:, None] + np.arange(2 * smooth + 1)[None]
    pad = np.pad(need, ((smooth, smooth), (0, 0)))
    pick = pad[idx[np.arange(F), np.linalg.norm(pad, axis=-1)[idx].argmax(axis=1)]]
    win = np.hanning(2 * smooth + 3)[1:-1]
    win /= win.sum()
    return capped(np.einsum("fwc,w->fc", np.pad(pick, ((smooth, smooth), (0, 0)), mode="edge")[idx], win))

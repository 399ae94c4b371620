"""Foot sliding, as the motion-synthesis literature measures it, and the other measures of a
clean-up (how far the rest of the body changed, limits, jumps).

**Sliding** (mm per frame): over every foot point and every pair of consecutive frames
``(t, t+1)`` of one of its contacts, the point's horizontal displacement ``|xz(t+1) - xz(t)|``
weighted by ``clip(2 - 2^(h/H), 0, 1)``, with ``h`` its height at ``t`` above its standing
height over the ground (metres) and ``H`` = 5 cm; the mean over those pairs, in millimetres.
A foot that stands still scores 0; one that slides at its standing height scores its
displacement; one lifted by ``H`` or more does not count.

numpy only.
"""

from __future__ import annotations

import numpy as np

from ikpose.core.skeleton import Pose, Skeleton

#: the height (metres) above which a foot's motion is not sliding
SLIDE_HEIGHT = 0.05


def sliding_weight(h_metres: np.ndarray, H: float = SLIDE_HEIGHT) -> np.ndarray:
    """``clip(2 - 2^(h/H), 0, 1)``: 1 at (or below) the ground, 0 from ``H`` up."""
    return np.clip(2.0 - np.power(2.0, np.asarray(h_metres, float) / H), 0.0, 1.0)


def contact_pairs(down: np.ndarray) -> np.ndarray:
    """``(F-1, P)`` bool: frame t and t+1 both in a contact of point p."""
    d = np.asarray(down, bool)
    return d[:-1] & d[1:]


def sliding_mm(positions: np.ndarray, heights: np.ndarray, down: np.ndarray, metres_per_unit: float,
               H: float = SLIDE_HEIGHT) -> float:
    """Foot sliding in mm per frame (see the module docstring): ``positions (F, P, 3)`` the
    foot points (raw units), ``heights (F, P)`` above their standing height (raw units),
    ``down (F, P)`` the contacts. 0.0 when there is no contact pair."""
    pairs = contact_pairs(down)
    if len(positions) < 2 or not pairs.any():
        return 0.0
    step = np.linalg.norm(np.diff(positions[:, :, [0, 2]], axis=0), axis=-1) * metres_per_unit
    w = sliding_weight(heights[:-1] * metres_per_unit, H)
    return float((step * w)[pairs].mean() * 1000.0)


def angle_changes(skel: Skeleton, before: Pose, after: Pose, *, world=None) -> np.ndarray:
    """``(F, n_bones)`` the angle (degrees) of the change of each bone's local rotation;
    ``world`` the two clips' world rotations ``(F, n_bones, 3, 3)`` if already computed."""
    from ikpose.core.fk import forward_kinematics

    if world is None:
        world = (forward_kinematics(skel, before).R_world, forward_kinematics(skel, after).R_world)
    a = _local(skel, np.asarray(world[0]))
    b = _local(skel, np.asarray(world[1]))
    rel = np.einsum("...ji,...jk->...ik", a, b)
    cos = np.clip((np.trace(rel, axis1=-2, axis2=-1) - 1.0) / 2.0, -1.0, 1.0)
    return np.degrees(np.arccos(cos))


def _local(skel: Skeleton, R_world: np.ndarray) -> np.ndarray:
    """``(..., n_bones, 3, 3)`` each bone's rotation relative to its parent's (the root's: its own)."""
    par = np.asarray(skel.parents).copy()
    out = R_world.copy()
    idx = np.arange(1, skel.n_bones)
    out[..., idx, :, :] = np.einsum("...bji,...bjk->...bik", R_world[..., par[idx], :, :], R_world[..., idx, :, :])
    return out


def limit_violations(skel: Skeleton, before: Pose, after: Pose, eps: float = 1e-9) -> int:
    """How many (frame, dof) values of ``after`` lie outside the ASF limits further than the
    same value of ``before`` did (a clean-up adds no violation; a clip already outside its
    limits is not blamed on it)."""
    lim = np.asarray(skel.limits)
    lo, hi = lim[:, 0], lim[:, 1]
    b, a = np.atleast_2d(before.dofs), np.atleast_2d(after.dofs)
    over_b = np.maximum(b - hi, 0) + np.maximum(lo - b, 0)
    over_a = np.maximum(a - hi, 0) + np.maximum(lo - a, 0)
    return int(np.count_nonzero(over_a > over_b + eps))


def largest_steps(starts: np.ndarray, ends: np.ndarray) -> np.ndarray:
    """``(n_bones,)`` each bone end's largest frame-to-frame move over a clip (raw units):
    ``starts``/``ends (F, n_bones, 3)`` (the root's point is its start)."""
    pts = ends.copy()
    pts[:, 0] = starts[:, 0]
    if len(pts) < 2:
        return np.zeros(pts.shape[1])
    return np.linalg.norm(np.diff(pts, axis=0), axis=-1).max(axis=0)

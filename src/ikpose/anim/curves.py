"""Interpolation between keys, per value (each dof and each root coordinate on its own).

``smooth`` is a cubic Hermite segment with **auto-clamped** tangents (Fritsch-Carlson /
Fritsch-Butland, the monotone "PCHIP" rule, close to Blender's auto-clamped handles): a
key that is a local extreme of its neighbours gets a flat tangent, others the weighted
harmonic mean of the two secants. That gives:

- exact values at the keys (the segment starts and ends on them);
- continuous velocity at a key between two smooth intervals (one tangent serves both);
- no overshoot: each segment stays between its two keys' values, so a value between two
  in-limit keys is in the limits on every frame, with no clamping needed.

``linear`` and ``step`` are what they say. Before the first key and after the last the
values hold. Weights for fades use :func:`ease` (smoothstep: zero velocity at both ends).
"""

from __future__ import annotations

import numpy as np

from ikpose.anim.model import Interpolation

_CODE = {Interpolation.STEP: 0, Interpolation.LINEAR: 1, Interpolation.SMOOTH: 2}


def ease(t: np.ndarray) -> np.ndarray:
    """Smoothstep ``3t^2 - 2t^3`` of ``t`` clipped to [0, 1] (any shape)."""
    t = np.clip(np.asarray(t, dtype=float), 0.0, 1.0)
    return t * t * (3.0 - 2.0 * t)


def tangents(kf: np.ndarray, values: np.ndarray) -> np.ndarray:
    """Auto-clamped tangents ``(K, D)`` (value per frame) at key frames ``kf (K,)`` of
    ``values (K, D)``: zero at the ends and at local extremes, else the weighted harmonic
    mean of the neighbouring secants (Fritsch-Butland), which keeps every segment monotone."""
    K = len(kf)
    m = np.zeros_like(values, dtype=float)
    if K < 3:
        return m
    h = np.diff(kf).astype(float)[:, None]  # (K-1, 1)
    d = np.diff(values, axis=0) / h  # (K-1, D) secants
    d0, d1 = d[:-1], d[1:]
    h0, h1 = h[:-1], h[1:]
    w1, w2 = 2.0 * h1 + h0, h1 + 2.0 * h0
    same = (d0 * d1) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        hm = (w1 + w2) / (w1 / d0 + w2 / d1)
    m[1:-1] = np.where(same, hm, 0.0)
    return m


def interpolate(kf: np.ndarray, values: np.ndarray, kinds, frames: np.ndarray) -> np.ndarray:
    """Values ``(F, D)`` at ``frames (F,)`` from keys at sorted ``kf (K,)`` with ``values
    (K, D)`` and ``kinds`` (K Interpolation: the interval starting at each key)."""
    kf = np.asarray(kf, dtype=np.int64)
    values = np.asarray(values, dtype=float)
    frames = np.asarray(frames)
    K = len(kf)
    if K == 0:
        raise ValueError("interpolate needs at least one key")
    i = np.clip(np.searchsorted(kf, frames, side="right") - 1, 0, K - 1)
    out = values[i].copy()  # holds before the first key, after the last, and on step intervals
    inside = (frames > kf[0]) & (frames < kf[-1]) & (frames != kf[i])
    if not inside.any() or K < 2:
        return out
    code = np.array([_CODE[Interpolation(k)] for k in kinds], dtype=np.int64)
    m = tangents(kf, values)
    j = i[inside]
    f = frames[inside].astype(float)
    h = (kf[j + 1] - kf[j]).astype(float)
    t = ((f - kf[j]) / h)[:, None]
    v0, v1 = values[j], values[j + 1]
    c = code[j][:, None]
    lin = v0 + t * (v1 - v0)
    t2, t3 = t * t, t * t * t
    herm = ((2 * t3 - 3 * t2 + 1) * v0 + (t3 - 2 * t2 + t) * h[:, None] * m[j]
            + (-2 * t3 + 3 * t2) * v1 + (t3 - t2) * h[:, None] * m[j + 1])
    # a cubic's rounding may step a hair past its keys: keep it between them (no overshoot)
    herm = np.clip(herm, np.minimum(v0, v1), np.maximum(v0, v1))
    out[inside] = np.where(c == 0, v0, np.where(c == 1, lin, herm))
    return out

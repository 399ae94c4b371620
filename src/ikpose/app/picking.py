"""Ray picking against bones (capsules) and markers (spheres), vectorised numpy.

Rays are ``origin + t * direction`` with ``t >= 0``; ``direction`` need not be unit
(it is normalised, so returned ray parameters are world distances from the origin).

Which bone a click means (:func:`rank_capsule_hits`): among the capsules the ray passes
through near the first one it enters, the one whose *axis* the ray passes nearest, not the
one whose surface is nearest the camera (a thumb in front of a hand, a fat shin around the
top of a foot); at a joint the bone that ends there. A repeated click steps through that
order (:func:`cycle_next`).
"""

from __future__ import annotations

import numpy as np

_EPS = 1e-12


def _ray(origin, direction):
    o = np.asarray(origin, dtype=float).reshape(3)
    d = np.asarray(direction, dtype=float).reshape(3)
    n = np.linalg.norm(d)
    if not n > 0:
        raise ValueError("ray direction must be non-zero")
    return o, d / n


def ray_segment_distance(origin, direction, starts, ends):
    """Closest approach between a ray and each segment.

    origin (3,), direction (3,), starts/ends (n, 3) -> ``(dist (n,), t_ray (n,))``.
    The minimum of the squared distance over t >= 0, s in [0, 1] lies in the
    interior (unconstrained solution) or on an edge t = 0, s = 0 or s = 1; every
    candidate is evaluated and the smallest kept, which is exact for zero-length
    segments and parallel rays. Among (near-)equal distances the smallest t wins.
    """
    o, d = _ray(origin, direction)
    s0 = np.asarray(starts, dtype=float).reshape(-1, 3)
    s1 = np.asarray(ends, dtype=float).reshape(-1, 3)
    n = len(s0)
    if n == 0:
        return np.zeros(0), np.zeros(0)
    a = s1 - s0  # (n,3)
    w = o - s0  # (n,3)
    aa = np.einsum("ij,ij->i", a, a)
    ad = a @ d
    aw = np.einsum("ij,ij->i", a, w)
    dw = w @ d
    safe_aa = np.where(aa > _EPS, aa, 1.0)

    ts, ss = [], []
    # interior: solve d.(w + t d - s a) = 0, a.(w + t d - s a) = 0 (|d| = 1)
    den = aa - ad * ad  # = |a|^2 sin^2(angle) >= 0
    ok = den > 1e-12 * np.maximum(aa, _EPS)
    safe_den = np.where(ok, den, 1.0)
    t_i = (ad * aw - aa * dw) / safe_den
    s_i = (aw - ad * dw) / safe_den
    ok &= (t_i >= 0.0) & (s_i >= 0.0) & (s_i <= 1.0)
    ts.append(np.where(ok, t_i, 0.0))
    ss.append(np.where(ok, s_i, 0.0))
    valid = [ok]
    # edge t = 0: origin against the segment
    ts.append(np.zeros(n))
    ss.append(np.where(aa > _EPS, np.clip(aw / safe_aa, 0.0, 1.0), 0.0))
    valid.append(np.ones(n, bool))
    # edges s = 0 and s = 1: ray against each end point
    ts.append(np.maximum(-dw, 0.0))
    ss.append(np.zeros(n))
    valid.append(np.ones(n, bool))
    ts.append(np.maximum(ad - dw, 0.0))  # (s1 - o).d = (a - w).d
    ss.append(np.ones(n))
    valid.append(np.ones(n, bool))

    T = np.stack(ts, axis=1)  # (n,4)
    S = np.stack(ss, axis=1)
    V = np.stack(valid, axis=1)
    P = o[None, None, :] + T[..., None] * d[None, None, :]
    Q = s0[:, None, :] + S[..., None] * a[:, None, :]
    D = np.linalg.norm(P - Q, axis=2)
    D = np.where(V, D, np.inf)
    dmin = D.min(axis=1)
    scale = 1.0 + np.abs(w).max(axis=1) + np.abs(a).max(axis=1)
    near = D <= (dmin + 1e-9 * scale)[:, None]
    t_best = np.where(near, T, np.inf).min(axis=1)
    return dmin, t_best


def _ray_sphere_entry(o, d, centres, radii):
    """Entry ray parameter (n,) into balls; 0 if the origin is inside, inf on a miss."""
    m = o[None, :] - centres
    b = m @ d
    c = np.einsum("ij,ij->i", m, m) - radii * radii
    disc = b * b - c
    root = np.sqrt(np.maximum(disc, 0.0))
    t0 = -b - root
    t1 = -b + root
    hit = (disc >= 0.0) & (t1 >= 0.0)
    return np.where(hit, np.where(c <= 0.0, 0.0, np.maximum(t0, 0.0)), np.inf)


def ray_capsule_entry(origin, direction, starts, ends, radii):
    """Exact ray parameter (n,) where the ray first enters each capsule (inf = miss,
    0 = origin inside). A capsule is every point within ``radii[i]`` of segment i;
    it is the union of a finite cylinder and two end balls, so its entry is the
    smallest of the cylinder side entry and the two ball entries."""
    o, d = _ray(origin, direction)
    s0 = np.asarray(starts, dtype=float).reshape(-1, 3)
    s1 = np.asarray(ends, dtype=float).reshape(-1, 3)
    r = np.broadcast_to(np.asarray(radii, dtype=float), (len(s0),))
    a = s1 - s0
    L = np.linalg.norm(a, axis=1)
    long_ = L > _EPS
    ah = a / np.where(long_, L, 1.0)[:, None]
    m = o[None, :] - s0
    dax = ah @ d
    max_ = np.einsum("ij,ij->i", m, ah)
    dp = d[None, :] - dax[:, None] * ah  # d perpendicular to the axis
    mp = m - max_[:, None] * ah
    A = np.einsum("ij,ij->i", dp, dp)
    B = np.einsum("ij,ij->i", dp, mp)
    C = np.einsum("ij,ij->i", mp, mp) - r * r
    disc = B * B - A * C
    okA = long_ & (A > 1e-14)
    safeA = np.where(okA, A, 1.0)
    t0 = (-B - np.sqrt(np.maximum(disc, 0.0))) / safeA
    axial0 = max_ + t0 * dax
    side = okA & (disc >= 0.0) & (t0 >= 0.0) & (axial0 >= 0.0) & (axial0 <= L)
    inside = long_ & (C <= 0.0) & (max_ >= 0.0) & (max_ <= L)
    t_cyl = np.where(inside, 0.0, np.where(side, t0, np.inf))
    t_a = _ray_sphere_entry(o, d, s0, r)
    t_b = _ray_sphere_entry(o, d, s1, r)
    return np.minimum(t_cyl, np.minimum(t_a, t_b))


def pick_capsule(origin, direction, starts, ends, radii) -> int | None:
    """Index of the capsule (segments (n, 3) -> (n, 3), radii (n,) or scalar) the
    ray enters first, or None. Exact ray-capsule intersection (not closest
    approach), so a click anywhere on a bone's body picks it and, where capsules
    overlap along the ray, the one whose surface is nearer the camera wins."""
    t = ray_capsule_entry(origin, direction, starts, ends, radii)
    if t.size == 0 or not np.isfinite(t).any():
        return None
    return int(np.argmin(t))


def ray_capsule_exit(origin, direction, starts, ends, radii):
    """Ray parameter (n,) where the ray leaves each capsule (inf = miss): the entry of the
    reversed ray from a point beyond every capsule, exact as :func:`ray_capsule_entry`."""
    o, d = _ray(origin, direction)
    s0 = np.asarray(starts, dtype=float).reshape(-1, 3)
    s1 = np.asarray(ends, dtype=float).reshape(-1, 3)
    if len(s0) == 0:
        return np.zeros(0)
    r = np.broadcast_to(np.asarray(radii, dtype=float), (len(s0),))
    far = float(np.max(np.linalg.norm(np.r_[s0, s1] - o, axis=1))) + 2.0 * float(r.max()) + 1.0
    back = ray_capsule_entry(o + far * d, -d, s0, s1, r)
    return np.where(np.isfinite(back), far - back, np.inf)


#: at a joint (two axes equally near the ray) the bone that ends there wins by this
#: fraction of its radius: clicking a hand's end picks the hand, not the fingers
JOINT_PREFERENCE = 0.25


def rank_capsule_hits(origin, direction, starts, ends, radii) -> list[int]:
    """Indices of every capsule (segments (n, 3) -> (n, 3), radii (n,) or scalar) the ray
    enters, in the order a click should pick them; empty on a miss.

    The *front group* is the capsule entered first and every capsule the ray enters before
    it has gone past that one by more than the two radii (bones touching or overlapping
    there: a thumb in front of its hand, the shin around the top of the foot). The group
    comes first, ordered by how near the ray passes each bone's axis (plus
    :data:`JOINT_PREFERENCE` x radius x (1 - s), s in [0, 1] the point of the axis nearest
    the ray, so at a shared joint the bone ending there comes before the one starting
    there); the capsules behind it (a face behind a hand) follow, nearest first."""
    o, d = _ray(origin, direction)
    s0 = np.asarray(starts, dtype=float).reshape(-1, 3)
    s1 = np.asarray(ends, dtype=float).reshape(-1, 3)
    r = np.broadcast_to(np.asarray(radii, dtype=float), (len(s0),))
    t_in = ray_capsule_entry(o, d, s0, s1, r)
    hits = np.flatnonzero(np.isfinite(t_in))
    if hits.size == 0:
        return []
    first = int(hits[np.argmin(t_in[hits])])
    t_out = ray_capsule_exit(o, d, s0[[first]], s1[[first]], r[[first]])[0]
    front = hits[t_in[hits] <= t_out + r[first] + r[hits]]
    behind = np.setdiff1d(hits, front)
    dist, t_ray = ray_segment_distance(o, d, s0[front], s1[front])
    a = s1[front] - s0[front]
    aa = np.einsum("ij,ij->i", a, a)
    p = o + t_ray[:, None] * d
    s = np.where(aa > _EPS, np.clip(np.einsum("ij,ij->i", p - s0[front], a) / np.where(aa > _EPS, aa, 1.0), 0, 1), 1.0)
    score = dist + JOINT_PREFERENCE * r[front] * (1.0 - s)
    ordered = front[np.lexsort((t_in[front], score))]
    return [int(i) for i in ordered] + [int(i) for i in behind[np.argsort(t_in[behind], kind="stable")]]


def cycle_next(ranked, current):
    """The pick after ``current`` in ``ranked`` (a repeated click at the same spot), wrapping
    round; the first when ``current`` is not in it; None when ``ranked`` is empty."""
    ranked = list(ranked)
    if not ranked:
        return None
    if current not in ranked:
        return ranked[0]
    return ranked[(ranked.index(current) + 1) % len(ranked)]


def pick_point(origin, direction, points, radius) -> int | None:
    """Index of the sphere (centres (n, 3), radius scalar or (n,)) the ray enters
    first, or None."""
    o, d = _ray(origin, direction)
    c = np.asarray(points, dtype=float).reshape(-1, 3)
    if len(c) == 0:
        return None
    r = np.broadcast_to(np.asarray(radius, dtype=float), (len(c),))
    t = _ray_sphere_entry(o, d, c, r)
    if not np.isfinite(t).any():
        return None
    return int(np.argmin(t))

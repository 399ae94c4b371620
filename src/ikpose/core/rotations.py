"""Rotation matrices from Euler angles in any axis order, and small vector helpers.

Convention (the Acclaim one): an axis-order string such as ``"xyz"`` lists the
rotations in the order they are *applied* to a column vector, about fixed axes.
So ``euler_to_matrix((a, b, c), "xyz") == Rz(c) @ Ry(b) @ Rx(a)``: the first letter
is applied first and therefore stands rightmost in the product.

Everything here is numpy only and works on leading batch dimensions.
"""

from __future__ import annotations

import numpy as np

AXIS_LETTERS = "xyz"


def axis_index(letter: str) -> int:
    """0, 1, 2 for ``x``, ``y``, ``z`` (any case); ValueError otherwise."""
    i = AXIS_LETTERS.find(letter.lower())
    if i < 0 or len(letter) != 1:
        raise ValueError(f"not an axis letter: {letter!r}")
    return i


def parse_axis_order(token: str) -> tuple[int, ...]:
    """Axis indices of an order token: ``"XYZ"`` -> ``(0, 1, 2)``, ``"zx"`` -> ``(2, 0)``.

    Letters must be distinct. ValueError for anything else.
    """
    axes = tuple(axis_index(ch) for ch in token)
    if not axes or len(set(axes)) != len(axes):
        raise ValueError(f"not an axis order: {token!r}")
    return axes


def skew(v: np.ndarray) -> np.ndarray:
    """Cross-product matrix: ``skew(v) @ w == cross(v, w)``. ``(..., 3) -> (..., 3, 3)``."""
    v = np.asarray(v, dtype=float)
    k = np.zeros(v.shape[:-1] + (3, 3))
    k[..., 0, 1], k[..., 0, 2] = -v[..., 2], v[..., 1]
    k[..., 1, 0], k[..., 1, 2] = v[..., 2], -v[..., 0]
    k[..., 2, 0], k[..., 2, 1] = -v[..., 1], v[..., 0]
    return k


def axis_angle_matrix(axis: np.ndarray, angle: np.ndarray | float) -> np.ndarray:
    """Rodrigues: rotation by ``angle`` about unit ``axis``.

    axis ``(..., 3)`` (unit), angle ``(...)`` broadcastable -> ``(..., 3, 3)``.
    """
    k = skew(axis)
    angle = np.asarray(angle, dtype=float)[..., None, None]
    return np.eye(3) + np.sin(angle) * k + (1.0 - np.cos(angle)) * (k @ k)


def rotation_about(axis: int, angle: np.ndarray | float) -> np.ndarray:
    """Rotation about coordinate axis 0/1/2 by ``angle`` (radians). ``(...) -> (..., 3, 3)``."""
    angle = np.asarray(angle, dtype=float)
    c, s = np.cos(angle), np.sin(angle)
    r = np.zeros(angle.shape + (3, 3))
    i, j = (axis + 1) % 3, (axis + 2) % 3
    r[..., axis, axis] = 1.0
    r[..., i, i] = c
    r[..., j, j] = c
    r[..., i, j] = -s
    r[..., j, i] = s
    return r


def euler_to_matrix(angles: np.ndarray, order: str | tuple[int, ...]) -> np.ndarray:
    """Rotation from angles applied in ``order`` (first applied first, fixed axes).

    angles ``(..., k)`` radians, order a k-letter token or k axis indices -> ``(..., 3, 3)``.
    """
    axes = parse_axis_order(order) if isinstance(order, str) else tuple(order)
    angles = np.asarray(angles, dtype=float)
    if angles.shape[-1] != len(axes):
        raise ValueError(f"{angles.shape[-1]} angles for axis order of length {len(axes)}")
    r = np.broadcast_to(np.eye(3), angles.shape[:-1] + (3, 3)).copy()
    for k, axis in enumerate(axes):
        r = rotation_about(axis, angles[..., k]) @ r
    return r


def axis_values_matrix(xyz_angles, order: str) -> np.ndarray:
    """An ASF ``axis``/``orientation`` matrix: the values are the x, y, z angles (radians)
    and ``order`` the order they are applied in: ``axis 10 20 30 ZYX`` is
    ``Rx(10) Ry(20) Rz(30)`` (Z applied first). ``(..., 3) -> (..., 3, 3)``."""
    xyz = np.asarray(xyz_angles, dtype=float)
    axes = parse_axis_order(order)
    return euler_to_matrix(xyz[..., list(axes)], axes)


def matrix_to_euler(r: np.ndarray, order: str | tuple[int, ...]) -> np.ndarray:
    """Inverse of :func:`euler_to_matrix` for a 3-letter order of distinct axes.

    ``(..., 3, 3) -> (..., 3)`` radians; the middle angle lies in [-pi/2, pi/2]. At gimbal
    lock the last angle is set to 0 and the first absorbs the rotation.
    """
    a, b, c = parse_axis_order(order) if isinstance(order, str) else tuple(order)
    if len({a, b, c}) != 3:
        raise ValueError("matrix_to_euler needs three distinct axes")
    r = np.asarray(r, dtype=float)
    # +1 for an even permutation of (x, y, z), -1 for an odd one
    sign = 1.0 if (a, b, c) in ((0, 1, 2), (1, 2, 0), (2, 0, 1)) else -1.0
    # R = Rc(g) Rb(be) Ra(al)
    cos_beta = np.hypot(r[..., c, b], r[..., c, c])  # the rest of row c: accurate near +-pi/2 too
    beta = np.arctan2(-sign * r[..., c, a], cos_beta)
    locked = cos_beta < 1e-9
    alpha = np.arctan2(sign * r[..., c, b], r[..., c, c])
    gamma = np.arctan2(sign * r[..., b, a], r[..., a, a])
    if np.any(locked):
        # gamma := 0, so R = Rb(beta) Ra(alpha); read alpha from the b/c rows of column b, c
        alpha_locked = np.arctan2(-sign * r[..., b, c], r[..., b, b])
        alpha = np.where(locked, alpha_locked, alpha)
        gamma = np.where(locked, 0.0, gamma)
    return np.stack([alpha, beta, gamma], axis=-1)


def rotation_angle(r: np.ndarray) -> float:
    """The angle (radians, 0..pi) of rotation matrix ``r (3, 3)``."""
    c = (float(np.trace(r)) - 1.0) / 2.0
    return float(np.arccos(min(1.0, max(-1.0, c))))


def rotation_vector(r: np.ndarray) -> np.ndarray:
    """The rotation vector ``(3,)`` (axis times angle, radians) of rotation matrix ``r (3, 3)``."""
    r = np.asarray(r, dtype=float)
    angle = rotation_angle(r)
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if angle < 1e-12:
        return 0.5 * w
    if np.pi - angle < 1e-6:  # a half turn: the axis from the symmetric part
        m = (r + np.eye(3)) / 2.0
        axis = m[int(np.argmax(np.diag(m)))]
        return axis / np.linalg.norm(axis) * angle
    return w * (angle / (2.0 * np.sin(angle)))

"""Euler orders composed two ways agree; inverse round trips; C C^-1 = I."""

import itertools

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from ikpose.core.rotations import axis_angle_matrix, euler_to_matrix, matrix_to_euler, parse_axis_order, rotation_about

ORDERS3 = ["".join(p) for p in itertools.permutations("xyz")]
ORDERS_ANY = ORDERS3 + ["x", "y", "z", "xy", "zx", "yz", "zy"]
angle = st.floats(-np.pi, np.pi, allow_nan=False)


@given(st.sampled_from(ORDERS_ANY), st.lists(angle, min_size=3, max_size=3))
def test_order_composes_as_fixed_axis_product(order, angles):
    """First letter applied first: R = R_last ... R_first (fixed axes), and the same
    product built a second way, from Rodrigues rotations about the unit axes."""
    a = np.array(angles[: len(order)])
    r = euler_to_matrix(a, order)
    expected = np.eye(3)
    for letter, t in zip(order, a, strict=False):
        expected = rotation_about("xyz".index(letter), t) @ expected
    np.testing.assert_allclose(r, expected, atol=1e-12)
    # second route: Rodrigues about the unit axes
    rod = np.eye(3)
    for letter, t in zip(order, a, strict=False):
        rod = axis_angle_matrix(np.eye(3)["xyz".index(letter)], t) @ rod
    np.testing.assert_allclose(r, rod, atol=1e-12)


@given(st.sampled_from(ORDERS_ANY), st.lists(angle, min_size=3, max_size=3))
def test_orthonormal_and_inverse_is_transpose(order, angles):
    c = euler_to_matrix(np.array(angles[: len(order)]), order)
    np.testing.assert_allclose(c @ c.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(np.linalg.det(c), 1.0, atol=1e-12)


@settings(max_examples=300)
@given(st.sampled_from(ORDERS3), st.lists(angle, min_size=3, max_size=3))
def test_matrix_to_euler_round_trip(order, angles):
    r = euler_to_matrix(np.array(angles), order)
    back = matrix_to_euler(r, order)
    np.testing.assert_allclose(euler_to_matrix(back, order), r, atol=1e-9)


@given(st.sampled_from(ORDERS3), angle, st.sampled_from([np.pi / 2, -np.pi / 2]), angle)
def test_matrix_to_euler_at_gimbal_lock(order, a, b, c):
    r = euler_to_matrix(np.array([a, b, c]), order)
    back = matrix_to_euler(r, order)
    np.testing.assert_allclose(euler_to_matrix(back, order), r, atol=1e-7)


def test_known_values():
    # 90 deg about z maps x to y; about x maps y to z
    np.testing.assert_allclose(rotation_about(2, np.pi / 2) @ [1, 0, 0], [0, 1, 0], atol=1e-15)
    np.testing.assert_allclose(rotation_about(0, np.pi / 2) @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    # "xyz" with x=90 then z=90: x-rotation first: y -> z, then z-rotation leaves z
    r = euler_to_matrix([np.pi / 2, 0, np.pi / 2], "xyz")
    np.testing.assert_allclose(r @ [0, 1, 0], [0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(r @ [1, 0, 0], [0, 1, 0], atol=1e-15)


def test_batched_shapes():
    a = np.random.default_rng(1).normal(size=(4, 5, 3))
    assert euler_to_matrix(a, "zyx").shape == (4, 5, 3, 3)
    assert matrix_to_euler(euler_to_matrix(a, "zyx"), "zyx").shape == (4, 5, 3)


@given(st.sampled_from(ORDERS3), st.lists(angle, min_size=3, max_size=3))
def test_fixed_axes_equal_moving_axes_in_reverse_order(order, angles):
    """Applying the rotations about fixed axes in ``order`` equals applying them about the
    body's own (moving) axes in the reverse order."""
    a = np.array(angles)
    fixed = euler_to_matrix(a, order)
    moving = np.eye(3)
    for letter, t in reversed(list(zip(order, a, strict=False))):
        axis_now = moving[:, "xyz".index(letter)]  # the body's current axis in world coordinates
        moving = axis_angle_matrix(axis_now, t) @ moving
    np.testing.assert_allclose(moving, fixed, atol=1e-12)


def test_bad_orders_rejected():
    for bad in ["", "xx", "xyw", "xyzx"]:
        try:
            parse_axis_order(bad)
        except ValueError:
            continue
        raise AssertionError(f"{bad!r} accepted")

"""Rotation geometry on S^3: chart round trips, poles, matrices at 180 degrees, angles, canonical form."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from quatgrasp.geometry.s3 import (
    canonicalize,
    from_hyperspherical,
    from_uniform_cube,
    matrix_to_quat,
    quat_conjugate,
    quat_multiply,
    quat_to_matrix,
    random_quaternions,
    rotate_vectors,
    rotation_angle,
    to_hyperspherical,
)

finite = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)
quaternions = arrays(float, 4, elements=finite).filter(lambda q: np.linalg.norm(q) > 1e-3).map(
    lambda q: q / np.linalg.norm(q))
chart_angles = st.tuples(st.floats(0, 2 * np.pi, exclude_max=True), st.floats(0, np.pi), st.floats(0, np.pi))


@given(quaternions)
def test_chart_round_trip_from_quaternion_is_exact(q):
    angles = to_hyperspherical(q)
    assert 0 <= angles[0] < 2 * np.pi and 0 <= angles[1] <= np.pi and 0 <= angles[2] <= np.pi
    np.testing.assert_allclose(from_hyperspherical(angles), q, atol=1e-12)


@given(chart_angles)
def test_chart_round_trip_from_angles_away_from_poles(angles):
    angles = np.array(angles)
    q = from_hyperspherical(angles)
    back = to_hyperspherical(q)
    np.testing.assert_allclose(from_hyperspherical(back), q, atol=1e-12)
    if np.sin(angles[0]) > 1e-6 and np.sin(angles[1]) > 1e-6 and q[3] != 0.0:  # chart is 1:1 there
        np.testing.assert_allclose(back, angles, atol=1e-6)


def test_known_angles():
    np.testing.assert_allclose(from_hyperspherical([np.pi / 2, np.pi / 2, np.pi / 2]), [0, 0, 0, 1], atol=1e-15)
    np.testing.assert_allclose(to_hyperspherical([0.0, 0.0, 0.0, -1.0]), [3 * np.pi / 2, np.pi / 2, np.pi / 2])
    np.testing.assert_allclose(to_hyperspherical([0.0, 0.0, -1.0, 0.0]), [np.pi / 2, np.pi / 2, np.pi])


@pytest.mark.parametrize("q, expected", [
    ([1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0]),        # pole v = 0
    ([-1.0, 0.0, 0.0, 0.0], [np.pi, 0.0, 0.0]),     # the other pole
    ([0.0, 1.0, 0.0, 0.0], [np.pi / 2, 0.0, 0.0]),  # sin(psi) = 0
    ([0.0, -1.0, 0.0, 0.0], [np.pi / 2, np.pi, 0.0]),
    ([0.0, -1.0, -0.0, -0.0], [np.pi / 2, np.pi, 0.0]),  # -0.0 is +0.0, theta is not -pi
    ([0.6, 0.0, 0.8, -0.0], [np.arccos(0.6), np.pi / 2, 0.0]),
])
def test_poles_and_negative_zero_follow_the_convention(q, expected):
    np.testing.assert_allclose(to_hyperspherical(np.array(q)), expected, atol=1e-15)


def test_vectorised_over_leading_axes():
    q = random_quaternions(24, 3).reshape(2, 3, 4, 4)
    assert to_hyperspherical(q).shape == (2, 3, 4, 3)
    assert quat_to_matrix(q).shape == (2, 3, 4, 3, 3)
    np.testing.assert_allclose(from_hyperspherical(to_hyperspherical(q)), q, atol=1e-12)


@given(quaternions)
def test_canonical_form_is_in_the_so3_chart_half_and_same_rotation(q):
    c = canonicalize(q)
    assert to_hyperspherical(c)[0] <= np.pi  # < pi but for rounding when |(x, y, z)| ~ 1e-300
    assert np.array_equal(canonicalize(-q), c)
    assert rotation_angle(c, q) < 1e-7


def test_canonical_tie_break_on_the_z_zero_boundary():
    for q in ([0.0, 0.3, -0.4, 0.0], [-0.6, 0.8, 0.0, 0.0], [-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, -1.0, -0.0]):
        c = canonicalize(np.array(q))
        assert to_hyperspherical(c)[0] < np.pi
        assert np.array_equal(canonicalize(-np.array(q)), c)
    assert np.array_equal(canonicalize(np.array([-1.0, 0.0, 0.0, 0.0])), [1.0, 0.0, 0.0, 0.0])


@given(quaternions)
def test_matrix_round_trip(q):
    R = quat_to_matrix(q)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)
    assert rotation_angle(matrix_to_quat(R), q) < 1e-7


@given(arrays(float, 3, elements=finite).filter(lambda a: np.linalg.norm(a) > 1e-3))
def test_matrix_round_trip_at_180_degrees(axis):
    axis = axis / np.linalg.norm(axis)
    q = np.concatenate([[0.0], axis])  # half angle 90 degrees: trace R = -1, w = 0
    R = quat_to_matrix(q)
    assert np.trace(R) == pytest.approx(-1.0)
    back = matrix_to_quat(R)
    np.testing.assert_allclose(np.linalg.norm(back), 1.0)
    assert rotation_angle(back, q) < 1e-7
    near = q + np.array([1e-7, 0.0, 0.0, 0.0])  # just short of 180 degrees, w tiny
    near /= np.linalg.norm(near)
    assert rotation_angle(matrix_to_quat(quat_to_matrix(near)), near) < 1e-7


def test_matrix_of_a_known_rotation():
    q = np.array([np.cos(np.pi / 4), 0.0, 0.0, np.sin(np.pi / 4)])  # 90 degrees about z
    np.testing.assert_allclose(quat_to_matrix(q), [[0, -1, 0], [1, 0, 0], [0, 0, 1]], atol=1e-15)
    np.testing.assert_allclose(rotate_vectors(q, [1.0, 0.0, 0.0]), [0.0, 1.0, 0.0], atol=1e-15)


def test_rotation_angle_is_precise_for_tiny_angles_and_ignores_sign():
    for angle in (1e-9, 1e-5, 0.3, np.pi - 1e-6, np.pi):
        q = np.array([np.cos(angle / 2), 0.0, np.sin(angle / 2), 0.0])
        assert rotation_angle(np.array([1.0, 0, 0, 0]), q) == pytest.approx(angle, rel=1e-9)
        assert rotation_angle(np.array([-1.0, 0, 0, 0]), q) == pytest.approx(angle, rel=1e-9)


@given(quaternions, quaternions, arrays(float, 3, elements=finite))
@settings(max_examples=50)
def test_products_compose_rotations(a, b, v):
    ab = quat_multiply(a, b)
    np.testing.assert_allclose(quat_to_matrix(ab), quat_to_matrix(a) @ quat_to_matrix(b), atol=1e-12)
    np.testing.assert_allclose(rotate_vectors(ab, v), quat_to_matrix(a) @ quat_to_matrix(b) @ v, atol=1e-12)
    assert rotation_angle(quat_multiply(a, quat_conjugate(a)), np.array([1.0, 0, 0, 0])) < 1e-7
    # the angle between a and b is the angle of the relative rotation a^-1 b
    relative = quat_multiply(quat_conjugate(a), b)
    assert rotation_angle(a, b) == pytest.approx(rotation_angle(relative, np.array([1.0, 0, 0, 0])), abs=1e-7)


def test_random_quaternions_are_uniform_rotations():
    q = random_quaternions(20000, 7)
    np.testing.assert_allclose(np.linalg.norm(q, axis=1), 1.0)
    # Haar measure: the rotation angle w from the identity has density (1 - cos w) / pi, mean pi/2 + 2/pi
    angles = rotation_angle(q, np.array([1.0, 0, 0, 0]))
    assert np.mean(angles) == pytest.approx(np.pi / 2 + 2 / np.pi, abs=0.02)
    # every rotated axis is uniform on the sphere: mean zero, second moments 1/3
    z = rotate_vectors(q, np.array([0.0, 0.0, 1.0]))
    np.testing.assert_allclose(z.mean(axis=0), 0.0, atol=0.02)
    np.testing.assert_allclose((z**2).mean(axis=0), 1 / 3, atol=0.02)
    np.testing.assert_array_equal(random_quaternions(5, 3), random_quaternions(5, 3))


@given(st.lists(st.floats(0.0, 1.0), min_size=3, max_size=3))
def test_the_uniform_cube_maps_to_unit_quaternions(u):
    q = from_uniform_cube(np.array(u))
    assert q.shape == (4,) and abs(np.linalg.norm(q) - 1.0) < 1e-12


def test_uniform_points_of_the_cube_are_uniform_rotations():
    # Haar measure on S^3: E[q q^T] = I / 4, and w has density (2 / pi) sqrt(1 - w^2), so E|w| = 4 / (3 pi)
    q = from_uniform_cube(np.random.default_rng(7).random((40_000, 3)))
    np.testing.assert_allclose(q.T @ q / len(q), np.eye(4) / 4, atol=0.006)
    assert abs(np.abs(q[:, 0]).mean() - 4 / (3 * np.pi)) < 0.005

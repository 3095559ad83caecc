"""quatgrasp.geometry.so3: rotation vectors, axis-angle pairs and the super-Fibonacci grid (property tests)."""

from __future__ import annotations

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays

from quatgrasp.geometry.s3 import canonicalize, quat_multiply, quat_to_matrix, rotate_vectors, rotation_angle
from quatgrasp.geometry.so3 import axis_angle_quaternions, rotation_vector_quaternions, super_fibonacci_rotations

VECTORS = arrays(float, 3, elements=st.floats(-1.8, 1.8, allow_nan=False))  # norms below pi
IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])


@given(VECTORS)
def test_a_rotation_vector_turns_by_its_norm_about_itself(vector):
    q = rotation_vector_quaternions(vector)
    assert np.isclose(np.linalg.norm(q), 1.0)
    assert np.isclose(rotation_angle(IDENTITY, q), np.linalg.norm(vector), atol=1e-9)
    assert np.allclose(rotate_vectors(q, vector), vector, atol=1e-12)            # the axis stays put


@given(VECTORS)
def test_half_a_rotation_vector_twice_is_the_whole(vector):
    half = rotation_vector_quaternions(0.5 * vector)
    assert np.allclose(quat_multiply(half, half), rotation_vector_quaternions(vector), atol=1e-12)


@given(VECTORS.filter(lambda v: np.linalg.norm(v) > 1e-6), st.floats(-3.0, 3.0))
def test_axis_angle_is_the_rotation_vector_of_axis_times_angle(vector, angle):
    axis = vector / np.linalg.norm(vector)
    by_axis = axis_angle_quaternions(axis[None, :], angle)[0]
    assert np.allclose(quat_to_matrix(by_axis), quat_to_matrix(rotation_vector_quaternions(angle * axis)),
                       atol=1e-12)


@settings(max_examples=25, deadline=None)
@given(st.integers(1, 400))
def test_the_grid_is_canonical_unit_and_distinct_rotations(n):
    grid = super_fibonacci_rotations(n)
    assert grid.shape == (n, 4) and np.allclose(np.linalg.norm(grid, axis=1), 1.0)
    assert np.array_equal(canonicalize(grid), grid) and np.array_equal(super_fibonacci_rotations(n), grid)
    if n > 1:
        first = np.broadcast_to(grid[0], grid[1:].shape)
        assert rotation_angle(first, grid[1:]).min() > 0.0

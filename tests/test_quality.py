"""Grasp Wrench Space quality: known answers (Ferrari & Canny 1992), sign convention, invariances, degeneracy."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from quatgrasp import quality
from quatgrasp.errors import InputError
from quatgrasp.quality import (
    epsilon,
    epsilon_and_volume,
    epsilon_and_volume_from_wrenches,
    epsilon_from_wrenches,
    grasp_wrenches,
    merge_contacts,
    torque_scale_for,
    volume,
    volume_from_wrenches,
)

ORIGIN = np.zeros(3)
coordinates = st.floats(-1.0, 1.0, allow_nan=False, allow_infinity=False)


def unit_rows(count: int, rng: np.random.Generator) -> np.ndarray:
    """``count`` random unit vectors in R^3."""
    rows = rng.normal(size=(count, 3))
    return rows / np.linalg.norm(rows, axis=1, keepdims=True)


def sphere_grasp(count: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Contacts on the unit sphere about the origin, normals pointing to its centre."""
    points = unit_rows(count, np.random.default_rng(seed))
    return points, -points


def planar_disk_wrenches(mu: float) -> np.ndarray:
    """Two antipodal contacts on a unit disk, planar wrenches (fx, fy, tau) of the 2-edge friction cones."""
    rows = []
    for x in (1.0, -1.0):
        for sign in (1.0, -1.0):
            force = np.array([-x, sign * mu])  # inward normal (-x, 0) plus tangential (0, +-mu)
            rows.append([force[0], force[1], x * force[1]])  # torque about the centre: x * fy - y * fx, y = 0
    return np.array(rows)


# --- known answers ------------------------------------------------------------------------------------


def test_cross_polytope_in_r6_has_epsilon_one_over_sqrt6_and_its_volume() -> None:
    W = np.vstack([np.eye(6), -np.eye(6)])
    assert epsilon_from_wrenches(W) == pytest.approx(1.0 / math.sqrt(6.0), abs=1e-12)
    assert volume_from_wrenches(W) == pytest.approx(2.0**6 / math.factorial(6), rel=1e-12)


@pytest.mark.parametrize("mu", [0.1, 0.5, 1.0, 2.0])
def test_planar_antipodal_contacts_on_a_unit_disk(mu: float) -> None:
    assert epsilon_from_wrenches(planar_disk_wrenches(mu)) == pytest.approx(mu / math.sqrt(2.0 + mu**2), abs=1e-12)


@pytest.mark.parametrize("mu", [0.3, 1.0])
def test_planar_answer_from_the_spatial_wrenches_projected_to_fx_fy_tauz(mu: float) -> None:
    """With 4 cone edges (+-t1, +-t2) the (fx, fy, tau_z) projection of the 6-D wrenches is the planar grasp."""
    points = np.array([[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0]])
    W = grasp_wrenches(points, -points, mu, ORIGIN, torque_scale=1.0, edges=4)
    assert epsilon_from_wrenches(W[:, [0, 1, 5]]) == pytest.approx(mu / math.sqrt(2.0 + mu**2), abs=1e-12)


@pytest.mark.parametrize("mu", [0.0, 0.5, 1.5])
def test_two_antipodal_point_contacts_on_a_sphere_have_no_closure(mu: float) -> None:
    points = np.array([[0.0, 0.0, 0.05], [0.0, 0.0, -0.05]])
    args = (points, -points, mu, ORIGIN, 1.0 / 0.05)
    assert epsilon(*args) == 0.0
    assert volume(*args) == 0.0


def test_three_finger_grasp_on_a_sphere_is_force_closure() -> None:
    angles = 2.0 * np.pi * np.arange(3) / 3.0
    points = np.stack([np.cos(angles), np.sin(angles), np.zeros(3)], axis=1)
    assert epsilon(points, -points, 0.8, ORIGIN, 1.0) > 0.0
    assert volume(points, -points, 0.8, ORIGIN, 1.0) > 0.0


def test_one_dimensional_wrenches() -> None:
    assert epsilon_from_wrenches([[-1.0], [2.0]]) == pytest.approx(1.0)
    assert epsilon_from_wrenches([[1.0], [3.0]]) == pytest.approx(-1.0)
    assert epsilon_from_wrenches([[-3.0], [-0.5]]) == pytest.approx(-0.5)
    assert volume_from_wrenches([[-1.0], [2.0]]) == pytest.approx(3.0)


# --- sign convention ----------------------------------------------------------------------------------


def test_origin_outside_gives_minus_its_distance_to_the_hull() -> None:
    cube = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T
    assert epsilon_from_wrenches(cube + [1.5, 0.0, 0.0]) == pytest.approx(-0.5, abs=1e-9)
    # Nearest point is a corner's edge, not a facet plane: the distance, not the facet violation (1.0).
    assert epsilon_from_wrenches(cube + [2.0, 2.0, 0.0]) == pytest.approx(-math.sqrt(2.0), abs=1e-9)
    assert epsilon_from_wrenches(cube) == pytest.approx(1.0, abs=1e-12)


def test_facets_decide_when_the_distance_solver_gives_up(monkeypatch: pytest.MonkeyPatch) -> None:
    def exhausted(*args, **kwargs):
        raise RuntimeError("Maximum number of iterations reached.")

    monkeypatch.setattr(quality, "nnls", exhausted)
    cube = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T
    assert epsilon_from_wrenches(cube) == pytest.approx(1.0, abs=1e-12)
    assert epsilon_from_wrenches(cube + [1.5, 0.0, 0.0]) == pytest.approx(-0.5, abs=1e-12)


def test_all_fingers_pushing_one_way_is_minus_one() -> None:
    """Every wrench has f_z = -1 (a flat hull); the nearest one is a pure normal push through the centre."""
    points = np.array([[0.0, 0.0, 0.1], [0.03, 0.0, 0.1], [0.0, 0.03, 0.1], [-0.02, -0.02, 0.1]])
    normals = np.tile([0.0, 0.0, -1.0], (4, 1))
    assert epsilon(points, normals, 0.5, ORIGIN, 10.0) == pytest.approx(-1.0, abs=1e-9)
    assert volume(points, normals, 0.5, ORIGIN, 10.0) == 0.0


# --- degenerate input never raises --------------------------------------------------------------------


@pytest.mark.parametrize(
    "W",
    [
        np.zeros((0, 6)),
        np.zeros((1, 6)),
        np.zeros((20, 6)),
        np.vstack([np.eye(6), -np.eye(6)])[:, :5] @ np.eye(5, 6),  # flat in R^6, origin in its relative interior
        np.vstack([np.eye(2), -np.eye(2), np.zeros((1, 2))]) @ np.eye(2, 4),  # a square in R^4 about the origin
        np.array([[-1.0, 1.0, 0.0], [1.0, -1.0, 0.0]]),  # a segment through the origin
        np.zeros((3, 1)),
    ],
)
def test_origin_in_a_degenerate_hull_gives_zero(W: np.ndarray) -> None:
    assert epsilon_from_wrenches(W) == 0.0
    assert volume_from_wrenches(W) == 0.0


@pytest.mark.parametrize(
    ("W", "distance"),
    [
        (np.tile([1.0, 2.0, 3.0], (10, 1)), math.sqrt(14.0)),
        (np.eye(6), 1.0 / math.sqrt(6.0)),  # a 5-simplex whose centroid is the nearest point
        (np.array([[2.0], [2.0]]), 2.0),
        (np.array([[1.0, -1.0, 1.0], [1.0, 1.0, 1.0]]), math.sqrt(2.0)),
    ],
)
def test_origin_off_a_degenerate_hull_gives_minus_its_distance(W: np.ndarray, distance: float) -> None:
    assert epsilon_from_wrenches(W) == pytest.approx(-distance, abs=1e-9)
    assert volume_from_wrenches(W) == 0.0


def test_zero_and_single_contacts_give_zero() -> None:
    none = np.zeros((0, 3))
    assert grasp_wrenches(none, none, 0.5, ORIGIN, 1.0).shape == (0, 6)
    assert epsilon(none, none, 0.5, ORIGIN, 1.0) == 0.0
    assert volume(none, none, 0.5, ORIGIN, 1.0) == 0.0
    one = np.array([[0.0, 0.0, 1.0]])
    assert epsilon(one, -one, 0.5, ORIGIN, 1.0) == pytest.approx(-1.0, abs=1e-9)  # a pure push: |f| = 1
    assert volume(one, -one, 0.5, ORIGIN, 1.0) == 0.0


@pytest.mark.parametrize("jitter", [0.0, 1e-15, 1e-13, 1e-11, 1e-8, 1e-6])
def test_repeated_contacts_do_not_change_epsilon(jitter: float) -> None:
    """MuJoCo repeats contacts; qhull without joggling fails on points 1e-13 apart unless they are merged."""
    points, radial = sphere_grasp(5, seed=11)
    normals = radial + 0.3 * np.random.default_rng(1).normal(size=radial.shape)  # cone frame well defined
    single = epsilon(points, normals, 0.7, ORIGIN, 1.0)
    assert single > 0.0
    noise = jitter * np.random.default_rng(0).normal(size=(2, 15, 3))
    repeated_points = np.repeat(points, 3, axis=0) + noise[0]
    repeated = epsilon(repeated_points, np.repeat(normals, 3, axis=0) + noise[1], 0.7, ORIGIN, 1.0)
    assert repeated == pytest.approx(single, abs=1e-5)


# --- wrenches -----------------------------------------------------------------------------------------


def test_wrench_layout_forces_and_torques() -> None:
    rng = np.random.default_rng(5)
    points, normals = rng.normal(size=(3, 3)), unit_rows(3, rng)
    mu, center, scale, edges = np.array([0.2, 0.5, 1.0]), rng.normal(size=3), 4.0, 6
    W = grasp_wrenches(points, normals, mu, center, scale, edges)
    assert W.shape == (3 * edges, 6)
    forces = W[:, :3].reshape(3, edges, 3)
    normal_parts = np.einsum("ijk,ik->ij", forces, normals)
    np.testing.assert_allclose(normal_parts, 1.0, atol=1e-12)
    tangential = forces - normals[:, None, :]
    np.testing.assert_allclose(np.linalg.norm(tangential, axis=2), np.repeat(mu[:, None], edges, 1), atol=1e-12)
    np.testing.assert_allclose(tangential.sum(axis=1), 0.0, atol=1e-12)  # edges evenly spread round the cone
    expected_torques = scale * np.cross(np.repeat(points - center, edges, axis=0), W[:, :3])
    np.testing.assert_allclose(W[:, 3:], expected_torques, atol=1e-12)


def test_normals_are_normalised() -> None:
    points, normals = sphere_grasp(4, seed=2)
    np.testing.assert_allclose(
        grasp_wrenches(points, 7.0 * normals, 0.5, ORIGIN, 1.0),
        grasp_wrenches(points, normals, 0.5, ORIGIN, 1.0),
        atol=1e-14,
    )


def test_torque_scale_for_is_one_over_the_largest_radius() -> None:
    vertices = np.array([[1.0, 0.0, 0.0], [0.0, 3.0, 0.0], [0.0, 0.0, -2.0]])
    assert torque_scale_for(vertices, ORIGIN) == pytest.approx(1.0 / 3.0)
    assert torque_scale_for(vertices, [0.0, -1.0, 0.0]) == pytest.approx(1.0 / 4.0)


def test_scaling_the_object_with_its_torque_scale_leaves_epsilon_unchanged() -> None:
    points, normals = sphere_grasp(5, seed=8)
    center = np.array([0.1, -0.2, 0.3])
    base = epsilon(points + center, normals, 0.6, center, torque_scale_for(points + center, center))
    scaled = 0.037 * (points + center)
    scaled_center = 0.037 * center
    scaled_value = epsilon(scaled, normals, 0.6, scaled_center, torque_scale_for(scaled, scaled_center))
    assert scaled_value == pytest.approx(base, abs=1e-9)


# --- properties ---------------------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(
    points=arrays(float, (4, 3), elements=coordinates),
    normals=arrays(float, (4, 3), elements=coordinates),
    rotation=arrays(float, 4, elements=coordinates),
    shift=arrays(float, 3, elements=coordinates),
    mu=st.floats(0.1, 1.5),
)
def test_rotating_and_moving_the_whole_grasp_leaves_quality_unchanged(
    points: np.ndarray, normals: np.ndarray, rotation: np.ndarray, shift: np.ndarray, mu: float
) -> None:
    lengths = np.linalg.norm(normals, axis=1)
    assume(lengths.min() > 0.1 and np.linalg.norm(rotation) > 0.1)
    normals = normals / lengths[:, None]
    in_plane = points - np.sum(points * normals, axis=1, keepdims=True) * normals
    assume(np.linalg.norm(in_plane, axis=1).min() > 1e-3)  # the tangent basis is then rotation-equivariant
    R = Rotation.from_quat(rotation).as_matrix()
    moved = points @ R.T + shift
    before = epsilon(points, normals, mu, ORIGIN, 1.0, edges=6)
    after = epsilon(moved, normals @ R.T, mu, shift, 1.0, edges=6)
    assert after == pytest.approx(before, abs=1e-9)
    assert volume(moved, normals @ R.T, mu, shift, 1.0, edges=6) == pytest.approx(
        volume(points, normals, mu, ORIGIN, 1.0, edges=6), rel=1e-7, abs=1e-12
    )


@settings(max_examples=60, deadline=None)
@given(
    W=arrays(float, st.tuples(st.integers(5, 12), st.integers(2, 4)), elements=coordinates),
    shift=arrays(float, 4, elements=coordinates),
    extra=arrays(float, 4, elements=st.floats(-2.0, 2.0)),
)
def test_adding_a_wrench_never_decreases_epsilon(W: np.ndarray, shift: np.ndarray, extra: np.ndarray) -> None:
    d = W.shape[1]
    W = W + shift[:d]  # let the origin fall inside or outside; degenerate sets included
    assert epsilon_from_wrenches(np.vstack([W, extra[:d]])) >= epsilon_from_wrenches(W) - 1e-9


@settings(max_examples=60, deadline=None)
@given(
    W=arrays(float, st.tuples(st.integers(5, 12), st.integers(2, 4)), elements=coordinates),
    shift=arrays(float, 4, elements=st.floats(-0.5, 0.5)),
)
def test_epsilon_agrees_with_the_facets_of_the_hull(W: np.ndarray, shift: np.ndarray) -> None:
    """Inside: the nearest facet plane. Outside: at least the most violated plane, at most the nearest vertex."""
    d = W.shape[1]
    W = W + shift[:d]
    assume(np.linalg.svd(W - W.mean(0), compute_uv=False)[-1] > 1e-3)
    offsets = -ConvexHull(W).equations[:, -1]
    value = epsilon_from_wrenches(W)
    if offsets.min() > 1e-9:
        assert value == pytest.approx(offsets.min(), abs=1e-9)
    elif offsets.min() < -1e-9:
        assert -np.linalg.norm(W, axis=1).min() - 1e-9 <= value <= offsets.min() + 1e-9


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), count=st.integers(3, 6), mu=st.floats(0.2, 1.2))
def test_the_epsilon_ball_fits_under_every_support_plane(seed: int, count: int, mu: float) -> None:
    """h(u) = max_i u . w_i >= epsilon for every unit direction u when the origin is inside."""
    points, normals = sphere_grasp(count, seed)
    W = grasp_wrenches(points, normals, mu, ORIGIN, 1.0, edges=6)
    value = epsilon_from_wrenches(W)
    directions = np.random.default_rng(seed).normal(size=(500, 6))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    support = (directions @ W.T).max(axis=1)
    if value > 0:
        assert support.min() >= value - 1e-9
    else:
        assert value <= 0.0


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("flip", [1.0, -1.0])
def test_epsilon_and_volume_together_equal_the_separate_calls(seed: int, flip: float) -> None:
    points, normals = sphere_grasp(4, seed)
    normals = flip * normals + 0.5 * np.random.default_rng(seed).normal(size=normals.shape)
    args = (points, normals, 0.6, ORIGIN, 1.0)
    assert epsilon_and_volume(*args) == (epsilon(*args), volume(*args))
    for W in (np.zeros((0, 3)), np.array([[-1.0], [2.0]]), np.eye(6), np.vstack([np.eye(6), -np.eye(6)])):
        assert epsilon_and_volume_from_wrenches(W) == (epsilon_from_wrenches(W), volume_from_wrenches(W))


# --- merging duplicate contacts -----------------------------------------------------------------------


def test_merge_contacts_joins_near_duplicates_and_keeps_opposite_sides_of_a_wall() -> None:
    up, down = [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]
    points = np.array(
        [[0.0, 0.0, 0.0], [0.0005, 0.0, 0.0], [0.0, 0.0, 0.003], [0.05, 0.0, 0.0], [0.0, 0.0004, 0.0]]
    )
    normals = np.array([up, up, down, up, up])
    mu = np.array([0.4, 0.6, 1.0, 1.0, 0.5])
    merged_points, merged_normals, merged_mu = merge_contacts(points, normals, mu, tol=0.001)
    np.testing.assert_allclose(merged_points, [[0.0005 / 3, 0.0004 / 3, 0.0], [0.0, 0.0, 0.003], [0.05, 0.0, 0.0]])
    np.testing.assert_allclose(merged_normals, [up, down, up])
    np.testing.assert_allclose(merged_mu, [0.5, 1.0, 1.0])


def test_merge_contacts_without_neighbours_is_the_identity() -> None:
    points, normals = sphere_grasp(6, seed=4)
    merged = merge_contacts(points, normals, 0.8, tol=1e-3)
    np.testing.assert_allclose(merged[0], points)
    np.testing.assert_allclose(merged[1], normals)
    np.testing.assert_allclose(merged[2], 0.8)
    assert merge_contacts(np.zeros((0, 3)), np.zeros((0, 3)), 0.5, tol=1e-3)[0].shape == (0, 3)


# --- bad input ----------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("call", "field"),
    [
        (lambda: grasp_wrenches(np.zeros((2, 2)), np.zeros((2, 2)), 0.5, ORIGIN, 1.0), "points"),
        (lambda: grasp_wrenches(np.zeros((2, 3)), np.ones((3, 3)), 0.5, ORIGIN, 1.0), "normals"),
        (lambda: grasp_wrenches(np.zeros((1, 3)), np.zeros((1, 3)), 0.5, ORIGIN, 1.0), "normals"),
        (lambda: grasp_wrenches(np.zeros((2, 3)), np.ones((2, 3)), [0.5, 0.5, 0.5], ORIGIN, 1.0), "mu"),
        (lambda: grasp_wrenches(np.zeros((2, 3)), np.ones((2, 3)), -0.1, ORIGIN, 1.0), "mu"),
        (lambda: grasp_wrenches(np.zeros((2, 3)), np.ones((2, 3)), 0.5, [0.0, 0.0], 1.0), "center"),
        (lambda: grasp_wrenches(np.zeros((2, 3)), np.ones((2, 3)), 0.5, ORIGIN, 0.0), "torque_scale"),
        (lambda: grasp_wrenches(np.zeros((2, 3)), np.ones((2, 3)), 0.5, ORIGIN, 1.0, edges=0), "edges"),
        (lambda: grasp_wrenches(np.full((2, 3), np.nan), np.ones((2, 3)), 0.5, ORIGIN, 1.0), "points"),
        (lambda: epsilon_from_wrenches(np.ones(6)), "wrenches"),
        (lambda: epsilon_from_wrenches([[np.inf, 0.0]]), "wrenches"),
        (lambda: torque_scale_for(np.zeros((3, 3)), ORIGIN), "mesh_vertices"),
        (lambda: merge_contacts(np.zeros((2, 3)), np.ones((2, 3)), 0.5, tol=-1.0), "tol"),
    ],
)
def test_bad_input_names_the_field(call, field: str) -> None:
    with pytest.raises(InputError, match=field):
        call()

"""Grasp Wrench Space quality: known answers, sign convention, invariances, degeneracy, soft-finger contacts and
the expanding-polytope epsilon checked against qhull."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
from scipy.optimize import nnls
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st
from hypothesis.extra.numpy import arrays
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

from quatgrasp import quality
from quatgrasp.errors import InputError
from quatgrasp.quality import (
    EPSILON_METHODS,
    cone_distance,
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
# Contacts of real simulated grasps (successes, drops and slips of the example config on its goblet).
GOBLET = json.loads((Path(__file__).parent / "data" / "goblet_contacts.json").read_text())


def goblet_wrenches(index: int, soft: bool = True, edges: int | None = None, jitter: float = 0.0,
                    seed: int = 0) -> np.ndarray:
    """Wrenches of real grasp ``index``, soft or point contacts, optionally with jittered points and normals."""
    grasp = GOBLET["grasps"][index]
    rng = np.random.default_rng(seed)
    points = np.array(grasp["points"]) + jitter * rng.normal(size=(len(grasp["points"]), 3))
    normals = np.array(grasp["normals"]) + 10.0 * jitter * rng.normal(size=(len(grasp["points"]), 3))
    return grasp_wrenches(points, normals, grasp["mu"], GOBLET["center"], GOBLET["torque_scale"],
                          edges or GOBLET["cone_edges"], grasp["torsion"] if soft else 0.0)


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


@pytest.mark.parametrize("method", EPSILON_METHODS)
def test_cross_polytope_in_r6_has_epsilon_one_over_sqrt6_and_its_volume(method: str) -> None:
    W = np.vstack([np.eye(6), -np.eye(6)])
    assert epsilon_from_wrenches(W, method) == pytest.approx(1.0 / math.sqrt(6.0), abs=1e-12)
    assert volume_from_wrenches(W) == pytest.approx(2.0**6 / math.factorial(6), rel=1e-12)


@pytest.mark.parametrize("method", EPSILON_METHODS)
@pytest.mark.parametrize("mu", [0.1, 0.5, 1.0, 2.0])
def test_planar_antipodal_contacts_on_a_unit_disk(mu: float, method: str) -> None:
    expected = mu / math.sqrt(2.0 + mu**2)
    assert epsilon_from_wrenches(planar_disk_wrenches(mu), method) == pytest.approx(expected, abs=1e-12)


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


# --- soft-finger contacts -----------------------------------------------------------------------------


def test_zero_torsion_is_the_point_contact_model_bit_for_bit() -> None:
    """torsion=0 gives exactly the wrenches of the point-contact formula, and a soft contact's cone rows too."""
    rng = np.random.default_rng(21)
    points, normals = rng.normal(size=(3, 3)), unit_rows(3, rng)
    mu, center, scale, edges = np.array([0.3, 0.7, 1.1]), rng.normal(size=3), 6.0, 8
    normals = normals / np.linalg.norm(normals, axis=1)[:, None]  # as grasp_wrenches normalises them
    offsets = points - center
    t1, t2 = quality._tangent_bases(offsets, normals)
    angles = 2.0 * np.pi * np.arange(edges) / edges
    tangential = np.cos(angles)[None, :, None] * t1[:, None, :] + np.sin(angles)[None, :, None] * t2[:, None, :]
    forces = normals[:, None, :] + mu[:, None, None] * tangential
    point_model = np.concatenate([forces, scale * quality._cross(offsets[:, None, :], forces)], axis=2)
    for torsion in (0.0, np.zeros(3)):
        assert np.array_equal(grasp_wrenches(points, normals, mu, center, scale, edges, torsion),
                              point_model.reshape(-1, 6))
    torsion = np.array([0.02, 0.0, 0.005])
    soft = grasp_wrenches(points, normals, mu, center, scale, edges, torsion)
    assert soft.shape == (3 * edges + 4, 6)
    first, second, third = soft[: edges + 2], soft[edges + 2: 2 * edges + 2], soft[2 * edges + 2:]
    for rows, i in ((first, 0), (second, 1), (third, 2)):
        assert np.array_equal(rows[:edges], point_model[i])
    for rows, i in ((first, 0), (third, 2)):
        arm = scale * np.cross(offsets[i], normals[i])
        np.testing.assert_allclose(rows[edges:, :3], [normals[i], normals[i]], atol=1e-15)
        np.testing.assert_allclose(rows[edges:, 3:], [arm + scale * torsion[i] * normals[i],
                                                      arm - scale * torsion[i] * normals[i]], atol=1e-14)


def soft_pinch(radius: float, mu: float, torsion: float, edges: int) -> tuple:
    """Two antipodal contacts at +-radius on the z axis of a sphere about the origin, torque scale 1/radius."""
    points = np.array([[0.0, 0.0, radius], [0.0, 0.0, -radius]])
    return points, -points / radius, mu, ORIGIN, 1.0 / radius, edges, torsion


@pytest.mark.parametrize("edges", [3, 4, 8])
@pytest.mark.parametrize("mu", [0.2, 0.5, 1.0, 1.5])
@pytest.mark.parametrize("ratio", [0.01, 0.1, 0.5, 2.0])
def test_two_antipodal_soft_contacts_on_a_sphere_in_closed_form(edges: int, mu: float, ratio: float) -> None:
    """eps = min(A / sqrt(A^2 + 4), g A / sqrt(A^2 + 2 g^2)), A = sqrt(2) mu cos(pi / edges), g = gamma / r.

    Derivation (torque scale 1/r). In the orthonormal coordinates (f_z, tau_z, u, v), u = (f_xy + R^T tau_xy)
    / sqrt 2 and v = (f_xy - R^T tau_xy) / sqrt 2 with R the quarter turn about z, the contact at +r z has
    cone edges (-1, 0, sqrt2 mu e_j, 0) and torsion rows (-1, +-g, 0, 0); the one at -r z has (1, 0, 0,
    sqrt2 mu e'_j) and (1, +-g, 0, 0); e_j, e'_j are regular polygons of unit radius, inradius cos(pi / E).
    For a unit direction w the support is h(w) >= max(-w_z + X, w_z + Y) with X = max(g|w_tau|, A|w_u|),
    Y = max(g|w_tau|, A|w_v|). If h(w) = H then |w_u| <= (H + w_z) / A, |w_v| <= (H - w_z) / A and
    |w_tau| <= (H - |w_z|) / g, so 1 <= z^2 + (H - z)^2 / g^2 + 2 (H^2 + z^2) / A^2 with z = |w_z| in [0, H];
    the right side is convex in z, largest at z = 0 or z = H, which gives H >= the smaller of the two values.
    Both are reached: w = (eps, 0, 2 eps / A, 0) (u towards an edge midpoint) and
    w = (0, eps / g, eps / A, eps / A).
    """
    radius = 0.05
    g = ratio
    A = math.sqrt(2.0) * mu * math.cos(math.pi / edges)
    expected = min(A / math.sqrt(A**2 + 4.0), g * A / math.sqrt(A**2 + 2.0 * g**2))
    W = grasp_wrenches(*soft_pinch(radius, mu, ratio * radius, edges))
    for method in EPSILON_METHODS:
        assert epsilon_from_wrenches(W, method) == pytest.approx(expected, abs=1e-12)


@settings(max_examples=60, deadline=None)
@given(
    axis=arrays(float, 3, elements=coordinates),
    middle=arrays(float, 3, elements=coordinates),
    width=st.floats(0.01, 0.1),
    mu=st.floats(0.1, 1.5),
    torsion=st.floats(1e-4, 0.03),
    edges=st.integers(3, 8),
)
def test_an_antipodal_pinch_holds_exactly_when_its_pads_resist_torsion(
    axis: np.ndarray, middle: np.ndarray, width: float, mu: float, torsion: float, edges: int
) -> None:
    """Two pads squeezing along one line: as point contacts they cannot resist torque about that line (their
    wrenches span 5 dimensions: 0), as soft fingers they hold, wherever the line passes the centre of mass
    (two soft fingers with the line between them inside both friction cones are force closure; Murray, Li &
    Sastry 1994, ch. 5)."""
    assume(np.linalg.norm(axis) > 0.1)
    axis = axis / np.linalg.norm(axis)
    points = 0.05 * middle + np.array([0.5, -0.5])[:, None] * width * axis
    normals = np.array([-axis, axis])
    scale = 1.0 / np.linalg.norm(points, axis=1).max()
    assert epsilon(points, normals, mu, ORIGIN, scale, edges) == 0.0
    assert epsilon(points, normals, mu, ORIGIN, scale, edges, torsion) > 0.0


@settings(max_examples=40, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    count=st.integers(2, 4),
    mu=st.floats(0.1, 1.2),
    high=arrays(float, 4, elements=st.floats(0.0, 0.05)),
    fraction=arrays(float, 4, elements=st.floats(0.0, 1.0)),
)
def test_epsilon_never_decreases_as_torsion_grows(
    seed: int, count: int, mu: float, high: np.ndarray, fraction: np.ndarray
) -> None:
    """The torsion rows for gamma' <= gamma are convex combinations of those for gamma: the hull only grows."""
    points, radial = sphere_grasp(count, seed)
    normals = radial + 0.4 * np.random.default_rng(seed).normal(size=radial.shape)
    args = (points, normals, mu, ORIGIN, 1.0, 6)
    low = high[:count] * fraction[:count]
    point_value = epsilon(*args)
    low_value = epsilon(*args, low)
    assert low_value >= point_value - 1e-9
    assert epsilon(*args, high[:count]) >= low_value - 1e-9


def test_the_distance_outside_is_the_minimum_norm_point_where_one_weighting_stops_short():
    # found by the property above: non-negative least squares with the sum row weighted 1e4 alone stopped
    # at an active set 2e-6 short of the minimum; the optimality check sends it to another weighting
    points, radial = sphere_grasp(2, 526046)
    normals = radial + 0.4 * np.random.default_rng(526046).normal(size=radial.shape)
    args = (points, normals, 0.5, ORIGIN, 1.0, 6)
    point_value, soft_value = epsilon(*args), epsilon(*args, np.array([0.03125, 0.0]))
    assert point_value < 0 and soft_value >= point_value - 1e-12
    W = grasp_wrenches(*args, np.array([0.03125, 0.0]))
    weights = nnls(np.vstack([W.T, np.full((1, len(W)), 1e6)]), np.r_[np.zeros(6), 1e6], maxiter=5000)[0]
    assert abs(-soft_value - np.linalg.norm(W.T @ weights / weights.sum())) < 1e-9


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), count=st.integers(2, 5), order=st.permutations(range(5)))
def test_contact_order_does_not_change_the_quality(seed: int, count: int, order: list[int]) -> None:
    rng = np.random.default_rng(seed)
    points, radial = sphere_grasp(count, seed)
    normals = radial + 0.3 * rng.normal(size=radial.shape)
    mu, torsion = rng.uniform(0.2, 1.0, count), rng.choice([0.0, 0.01, 0.04], count)
    permutation = [i for i in order if i < count]
    before = epsilon_and_volume(points, normals, mu, ORIGIN, 1.0, 6, torsion)
    after = epsilon_and_volume(points[permutation], normals[permutation], mu[permutation], ORIGIN, 1.0, 6,
                               torsion[permutation])
    assert after[0] == pytest.approx(before[0], abs=1e-9)
    assert after[1] == pytest.approx(before[1], rel=1e-9, abs=1e-15)


# --- the expanding polytope against qhull -------------------------------------------------------------


def qhull_epsilon(W: np.ndarray) -> float:
    """The nearest facet plane of scipy's ConvexHull, independently of quality.py (full-dimensional W)."""
    return float(np.min(-ConvexHull(W).equations[:, -1]))


@settings(max_examples=200, deadline=None)
@given(
    W=arrays(float, st.tuples(st.integers(3, 40), st.integers(2, 7)), elements=coordinates),
    shift=arrays(float, 7, elements=st.floats(-0.3, 0.3)),
)
def test_expanding_polytope_agrees_with_qhull_on_random_sets(W: np.ndarray, shift: np.ndarray) -> None:
    """Any set, degenerate and repeated points included (hypothesis favours 0, +-1 and repeats)."""
    W = W + shift[: W.shape[1]]
    value = epsilon_from_wrenches(W)
    assert value == pytest.approx(epsilon_from_wrenches(W, "qhull"), abs=1e-9)
    if len(W) > W.shape[1] and np.linalg.svd(W - W.mean(0), compute_uv=False)[-1] > 1e-6 and value > 1e-9:
        assert value == pytest.approx(qhull_epsilon(W), abs=1e-9)


@settings(max_examples=60, deadline=None)
@given(
    seed=st.integers(0, 2**32 - 1),
    count=st.integers(2, 6),
    edges=st.integers(3, 8),
    soft=st.booleans(),
)
def test_expanding_polytope_agrees_with_qhull_on_grasps(seed: int, count: int, edges: int, soft: bool) -> None:
    rng = np.random.default_rng(seed)
    points, radial = sphere_grasp(count, seed)
    normals = radial + rng.uniform(0.0, 0.6) * rng.normal(size=radial.shape)
    torsion = rng.uniform(0.0, 0.05, count) if soft else 0.0
    W = grasp_wrenches(points, normals, rng.uniform(0.1, 1.2, count), ORIGIN, 1.0, edges, torsion)
    assert epsilon_from_wrenches(W) == pytest.approx(epsilon_from_wrenches(W, "qhull"), abs=1e-9)


@pytest.mark.parametrize("soft", [True, False])
def test_expanding_polytope_agrees_with_qhull_on_real_grasps(soft: bool) -> None:
    values = []
    for index in range(len(GOBLET["grasps"])):
        W = goblet_wrenches(index, soft)
        values.append(epsilon_from_wrenches(W))
        assert values[-1] == pytest.approx(epsilon_from_wrenches(W, "qhull"), abs=1e-9)
    assert sum(value > 0 for value in values) >= (40 if soft else 10)  # many grasps with closure to check


@settings(max_examples=80, deadline=None)
@given(
    index=st.integers(0, len(GOBLET["grasps"]) - 1),
    jitter=st.floats(0.0, 0.003),
    seed=st.integers(0, 2**32 - 1),
    edges=st.integers(3, 8),
    soft=st.booleans(),
)
def test_expanding_polytope_agrees_with_qhull_on_perturbed_real_grasps(
    index: int, jitter: float, seed: int, edges: int, soft: bool
) -> None:
    W = goblet_wrenches(index, soft, edges, jitter, seed)
    assert epsilon_from_wrenches(W) == pytest.approx(epsilon_from_wrenches(W, "qhull"), abs=1e-9)


def test_soft_contacts_never_score_below_point_contacts_on_real_grasps() -> None:
    soft = [epsilon_from_wrenches(goblet_wrenches(i)) for i in range(len(GOBLET["grasps"]))]
    point = [epsilon_from_wrenches(goblet_wrenches(i, soft=False)) for i in range(len(GOBLET["grasps"]))]
    assert all(s >= p - 1e-9 for s, p in zip(soft, point))
    assert sum(s > 0 >= p for s, p in zip(soft, point)) >= 10  # pinches the pads' torsion closes


def test_the_expanding_polytope_needs_no_hull(monkeypatch: pytest.MonkeyPatch) -> None:
    """Inside, degenerate and outside answers without qhull; qhull only for the volume."""
    expected = [epsilon_from_wrenches(goblet_wrenches(i)) for i in range(len(GOBLET["grasps"]))]

    def no_qhull(*args, **kwargs):
        raise AssertionError("qhull called")

    monkeypatch.setattr(quality, "ConvexHull", no_qhull)
    assert [epsilon_from_wrenches(goblet_wrenches(i)) for i in range(len(GOBLET["grasps"]))] == expected
    assert epsilon_from_wrenches(np.vstack([np.eye(6), -np.eye(6)])) == pytest.approx(1.0 / math.sqrt(6.0), abs=1e-12)
    assert epsilon(*soft_pinch(0.05, 0.5, 0.0, 8)) == 0.0
    assert epsilon(*soft_pinch(0.05, 0.5, 0.01, 8)) > 0.0
    cube = np.array(np.meshgrid(*[[-1.0, 1.0]] * 3)).reshape(3, -1).T
    assert epsilon_from_wrenches(cube + [1.5, 0.0, 0.0]) == pytest.approx(-0.5, abs=1e-9)


@pytest.mark.parametrize("failure", ["solve", "none"])
def test_qhull_answers_when_the_expanding_polytope_fails(monkeypatch: pytest.MonkeyPatch, failure: str) -> None:
    W = grasp_wrenches(*soft_pinch(0.05, 0.7, 0.02, 8))
    expected = epsilon_from_wrenches(W, "qhull")
    if failure == "solve":
        def singular(*args, **kwargs):
            raise np.linalg.LinAlgError("Singular matrix")

        monkeypatch.setattr(quality, "_facet_planes", singular)
    else:
        monkeypatch.setattr(quality, "_nearest_facet_offset", lambda W: None)
    assert epsilon_from_wrenches(W) == expected > 0.0


# --- merging duplicate contacts -----------------------------------------------------------------------


def test_merge_contacts_joins_near_duplicates_and_keeps_opposite_sides_of_a_wall() -> None:
    up, down = [0.0, 0.0, 1.0], [0.0, 0.0, -1.0]
    points = np.array(
        [[0.0, 0.0, 0.0], [0.0005, 0.0, 0.0], [0.0, 0.0, 0.003], [0.05, 0.0, 0.0], [0.0, 0.0004, 0.0]]
    )
    normals = np.array([up, up, down, up, up])
    mu = np.array([0.4, 0.6, 1.0, 1.0, 0.5])
    torsion = np.array([0.01, 0.0, 0.005, 0.002, 0.02])
    merged_points, merged_normals, merged_mu, merged_torsion = merge_contacts(points, normals, mu, tol=0.001,
                                                                              torsion=torsion)
    np.testing.assert_allclose(merged_points, [[0.0005 / 3, 0.0004 / 3, 0.0], [0.0, 0.0, 0.003], [0.05, 0.0, 0.0]])
    np.testing.assert_allclose(merged_normals, [up, down, up])
    np.testing.assert_allclose(merged_mu, [0.5, 1.0, 1.0])
    np.testing.assert_allclose(merged_torsion, [0.01, 0.005, 0.002])


def test_merge_contacts_without_neighbours_is_the_identity() -> None:
    points, normals = sphere_grasp(6, seed=4)
    merged = merge_contacts(points, normals, 0.8, tol=1e-3)
    np.testing.assert_allclose(merged[0], points)
    np.testing.assert_allclose(merged[1], normals)
    np.testing.assert_allclose(merged[2], 0.8)
    np.testing.assert_array_equal(merged[3], 0.0)
    assert merge_contacts(np.zeros((0, 3)), np.zeros((0, 3)), 0.5, tol=1e-3)[0].shape == (0, 3)


# --- one task wrench: the cone distance -----------------------------------------------------------------


def friction_cone_edges(mu: float, edges: int = 8) -> np.ndarray:
    """The linearised friction cone of one contact pushing along +z: forces (k, 3), the first edge along +x."""
    angles = 2.0 * np.pi * np.arange(edges) / edges
    return np.column_stack([mu * np.cos(angles), mu * np.sin(angles), np.ones(edges)])


@pytest.mark.parametrize("mu", [0.3, 0.8, 1.5])
def test_the_cone_distance_of_one_friction_cone_in_closed_form(mu: float) -> None:
    """Inside the cone 0; along +x (the direction of an edge) the sine of its angle to that edge,
    1 / sqrt(1 + mu^2); straight against the cone 1."""
    cone = friction_cone_edges(mu)
    assert cone_distance(cone, [0.0, 0.0, 5.0]) == pytest.approx(0.0, abs=1e-12)
    assert cone_distance(cone, [0.2 * mu, 0.0, 1.0]) == pytest.approx(0.0, abs=1e-12)
    assert cone_distance(cone, [1.0, 0.0, 0.0]) == pytest.approx(1.0 / math.sqrt(1.0 + mu**2), abs=1e-12)
    assert cone_distance(cone, [0.0, 0.0, -1.0]) == pytest.approx(1.0)
    assert cone_distance(np.zeros((0, 3)), [0.0, 0.0, 1.0]) == 1.0


@given(st.integers(0, 10_000), st.floats(0.1, 10.0))
@settings(max_examples=40, deadline=None)
def test_the_cone_distance_ignores_the_rows_lengths_and_order(seed: int, scale: float) -> None:
    """A cone is the same cone whatever positive length its generators have, in any order."""
    rng = np.random.default_rng(seed)
    W, target = rng.normal(size=(rng.integers(1, 12), 6)), rng.normal(size=6)
    lengths = rng.uniform(0.1, 10.0, size=(len(W), 1))
    expected = cone_distance(W, target)
    assert 0.0 <= expected <= 1.0
    assert cone_distance(W * lengths, scale * target) == pytest.approx(expected, abs=1e-9)
    assert cone_distance(W[rng.permutation(len(W))], target) == pytest.approx(expected, abs=1e-9)


def wall_pinch_wrenches(center, torsion: float, scale: float = 10.0) -> np.ndarray:
    """A two-pad pinch across a 4 mm wall at x = +-2 mm, y = z = 0 (normals along -+x, into the wall), mu 0.8:
    the wrenches about ``center`` of point contacts (``torsion`` 0) or soft ones."""
    points = np.array([[0.002, 0.0, 0.0], [-0.002, 0.0, 0.0]])
    return grasp_wrenches(points, np.array([[-1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]), 0.8, center, scale, 8, torsion)


@pytest.mark.parametrize("offset", [0.01, 0.03, 0.1])
def test_lifting_a_weight_beside_a_point_contact_pinch_in_closed_form(offset: float) -> None:
    """Two point contacts cannot resist torque about the line through them. With the centre of mass ``offset``
    along the wall at their height, every wrench they make has torque_x = -s offset f_z (s the torque scale),
    so the upward force (0, 0, 1, 0, 0, 0) lies s offset / sqrt(1 + (s offset)^2) from their cone; soft pads
    resist that torque, and a weight directly below the pinch needs none."""
    up = [0.0, 0.0, 1.0, 0.0, 0.0, 0.0]
    beside, scale = [0.0, offset, 0.0], 10.0
    expected = scale * offset / math.sqrt(1.0 + (scale * offset) ** 2)
    assert cone_distance(wall_pinch_wrenches(beside, 0.0, scale), up) == pytest.approx(expected, abs=1e-9)
    assert cone_distance(wall_pinch_wrenches(beside, 0.005, scale), up) == pytest.approx(0.0, abs=1e-9)
    assert cone_distance(wall_pinch_wrenches([0.0, 0.0, -0.05], 0.0, scale), up) == pytest.approx(0.0, abs=1e-9)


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
        (lambda: grasp_wrenches(np.zeros((2, 3)), np.ones((2, 3)), 0.5, ORIGIN, 1.0, torsion=-0.01), "torsion"),
        (lambda: grasp_wrenches(np.zeros((2, 3)), np.ones((2, 3)), 0.5, ORIGIN, 1.0, torsion=[0.1] * 3), "torsion"),
        (lambda: epsilon(np.zeros((2, 3)), np.ones((2, 3)), 0.5, ORIGIN, 1.0, torsion=np.nan), "torsion"),
        (lambda: epsilon_from_wrenches(np.eye(3), method="lp"), "method"),
        (lambda: cone_distance(np.eye(3), np.zeros(3)), "wrench"),
        (lambda: cone_distance(np.eye(3), np.ones(2)), "wrench"),
    ],
)
def test_bad_input_names_the_field(call, field: str) -> None:
    with pytest.raises(InputError, match=field):
        call()


def test_the_horizon_is_the_same_with_and_without_integer_ridge_keys() -> None:
    """Ridges shared by two seen facets cancel; the integer keys (base m) and the row comparison agree."""
    ridges = np.array([[0, 1, 4], [1, 2, 4], [0, 1, 4], [2, 3, 5], [1, 2, 4], [1, 2, 4], [0, 3, 5]])
    powers = 6 ** np.arange(2, -1, -1, dtype=np.int64)
    expected = [[0, 3, 5], [1, 2, 4], [2, 3, 5]]
    assert sorted(quality._unpaired(ridges, powers).tolist()) == expected
    assert sorted(quality._unpaired(ridges, None).tolist()) == expected

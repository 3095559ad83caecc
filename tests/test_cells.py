"""Chart cells: volumes on S^3, octree tiling, the longest split's centre child, and the two domains."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quatgrasp.errors import InputError
from quatgrasp.geometry.cells import Cell, cell_volumes, center_child_index, root_cell, side_arc_lengths
from quatgrasp.geometry.s3 import canonicalize, from_hyperspherical, random_quaternions, to_hyperspherical


def leaves(cell: Cell, split: str, depth: int) -> list[Cell]:
    if cell.depth == depth:
        return [cell]
    return [leaf for child in cell.split(split) for leaf in leaves(child, split, depth)]


def contains(cell: Cell, angles: np.ndarray) -> bool:
    return bool(np.all(angles >= cell.lower) and np.all(angles < cell.upper))


@pytest.mark.parametrize("domain, total", [("s3", 2 * np.pi**2), ("so3", np.pi**2)])
@pytest.mark.parametrize("split, depth", [("octree", 2), ("longest", 3)])
def test_volumes_sum_to_the_domain(domain, total, split, depth):
    root = root_cell(domain)
    assert root.volume == pytest.approx(total, rel=1e-14)
    assert sum(leaf.volume for leaf in leaves(root, split, depth)) == pytest.approx(total, rel=1e-12)


def test_volume_matches_monte_carlo_share_of_rotations():
    cell = Cell(np.array([0.3, 0.2, 1.0]), np.array([1.1, 1.4, 2.5]), 0)
    q = random_quaternions(200000, 11)  # canonical: phi in [0, pi), each rotation once
    angles = to_hyperspherical(q)
    inside = np.all((angles >= cell.lower) & (angles < cell.upper), axis=1)
    assert inside.mean() == pytest.approx(cell.volume / np.pi**2, rel=0.03)


def test_volumes_vectorised_and_small_near_the_poles():
    lower, upper = np.array([[0, 0, 0], [1.4, 1.4, 0]]), np.array([[0.2, 0.2, 0.2], [1.6, 1.6, 0.2]])
    volumes = cell_volumes(lower, upper)
    assert volumes.shape == (2,)
    assert volumes[0] < volumes[1] / 100


@given(st.integers(0, 10**6))
@settings(max_examples=25)
def test_octree_children_tile_their_parent(seed):
    rng = np.random.default_rng(seed)
    lower = rng.uniform([0, 0, 0], [np.pi, np.pi / 2, np.pi / 2])
    parent = Cell(lower, lower + rng.uniform(0.01, [np.pi, np.pi / 2, np.pi / 2]), 3)
    children = parent.split("octree")
    assert len(children) == 8 and all(c.depth == 4 for c in children)
    assert sum(c.volume for c in children) == pytest.approx(parent.volume, rel=1e-12)
    points = rng.uniform(parent.lower, parent.upper, size=(200, 3))
    owners = np.array([[contains(c, p) for c in children] for p in points]).sum(axis=1)
    assert np.all(owners == 1)  # every point of the parent in exactly one child
    assert not any(np.allclose(c.center, parent.center) for c in children)


def test_longest_split_cuts_the_longest_arc_in_three_and_keeps_the_centre():
    # phi is short in angle but psi's arc shrinks with sin(phi) near the pole
    near_pole = Cell(np.array([0.0, 0.0, 0.0]), np.array([0.3, 1.0, 1.0]), 0)
    lengths = side_arc_lengths(near_pole)
    assert np.argmax(lengths) == 0
    children = near_pole.split("longest")
    assert len(children) == 3
    np.testing.assert_allclose([c.upper[0] - c.lower[0] for c in children], 0.1)
    middle = children[center_child_index("longest")]
    np.testing.assert_allclose(middle.center, near_pole.center, atol=1e-15)
    np.testing.assert_allclose(middle.quaternion, near_pole.quaternion, atol=1e-15)
    assert center_child_index("octree") is None
    wide = Cell(np.array([1.0, 1.0, 0.0]), np.array([2.0, 2.0, 2.0]), 0)
    assert np.argmax(side_arc_lengths(wide)) == 2
    assert sum(c.volume for c in wide.split("longest")) == pytest.approx(wide.volume, rel=1e-12)


def test_so3_domain_holds_exactly_one_of_q_and_minus_q():
    root = root_cell("so3")
    for q in random_quaternions(2000, 5):
        inside = [contains(root, to_hyperspherical(s * q)) for s in (1.0, -1.0)]
        assert sum(inside) == 1
    full = root_cell("s3")
    q = random_quaternions(500, 6)
    assert all(contains(full, to_hyperspherical(s * p)) for p in q for s in (1.0, -1.0))


def test_s3_first_octree_split_makes_antipodal_twins():
    children = root_cell("s3").split("octree")
    low = [c for c in children if c.upper[0] <= np.pi]
    high = [c for c in children if c.lower[0] >= np.pi]
    for a, b in zip(low, high):
        np.testing.assert_allclose(a.quaternion, -b.quaternion, atol=1e-12)
        np.testing.assert_allclose(canonicalize(a.quaternion), canonicalize(b.quaternion), atol=1e-12)


def test_cell_quaternion_is_the_chart_image_of_its_centre():
    cell = root_cell("so3").split("longest")[0]
    np.testing.assert_allclose(cell.quaternion, from_hyperspherical(cell.center))


def test_unknown_split_and_domain_name_the_option():
    with pytest.raises(InputError, match="split"):
        root_cell().split("binary")
    with pytest.raises(InputError, match="domain"):
        root_cell("so2")

"""Rim point sampling and validation."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial.distance import pdist

from quatgrasp.errors import InputError
from quatgrasp.objects import GraspObject, bundled_object, load_object, sample_rim_points, validate_rim_points
from quatgrasp.objects.procedural import BUNDLED
from quatgrasp.objects.rim import farthest_point_sampling, rim_candidates


@pytest.fixture(scope="module")
def goblet():
    return load_object(bundled_object("goblet_tall"))


@pytest.fixture(scope="module")
def pan():
    return load_object(bundled_object("pan_medium"))


def test_same_seed_same_points_other_seed_other_points(goblet):
    first = sample_rim_points(goblet, 5, seed=3)
    np.testing.assert_array_equal(first, sample_rim_points(goblet, 5, seed=3))
    assert not np.allclose(first, sample_rim_points(goblet, 5, seed=4))


def test_lip_points_are_on_the_surface_at_the_top_and_well_apart(goblet):
    points = sample_rim_points(goblet, 5, seed=0, kinds=["lip"])
    _, distances, _ = goblet.mesh.nearest.on_surface(points)
    assert distances.max() < 1e-6
    assert points[:, 2].min() >= goblet.mesh.bounds[1, 2] - 0.005
    lip_radius = np.linalg.norm(points[:, :2], axis=1).mean()
    # five points on a circle: the best spacing is a 72 degree chord (1.18 r); farthest-point sampling
    # guarantees at least half of the best, and does better here
    assert pdist(points).min() > 0.6 * lip_radius


def test_edges_reach_the_goblet_stem(goblet):
    spec = BUNDLED["goblet_tall"]
    points = sample_rim_points(goblet, 5, seed=0, kinds=["lip", "edges"])
    radial = np.linalg.norm(points[:, :2], axis=1)
    near_stem = (radial < spec.stem_radius + 0.01) & (points[:, 2] < spec.height - spec.bowl_depth + 0.01)
    assert near_stem.any()
    assert (points[:, 2] >= goblet.table_z + 0.01).all()  # nothing at the table


def test_edges_reach_the_pan_handle(pan):
    spec = BUNDLED["pan_medium"]
    points = sample_rim_points(pan, 5, seed=1, kinds=["lip", "edges"])
    assert (points[:, 0] > spec.top_radius + 0.05).any()


def test_default_kinds_stay_on_the_rim_of_a_pan_not_its_raised_handle(pan):
    spec = BUNDLED["pan_medium"]
    assert pan.mesh.bounds[1, 2] > spec.depth + 0.02  # the handle's end rises above the rim
    points = sample_rim_points(pan, 5, seed=2)
    np.testing.assert_allclose(points[:, 2], spec.depth, atol=0.005)
    radial = np.linalg.norm(points[:, :2], axis=1)
    assert ((radial > spec.top_radius - spec.wall - 1e-3) & (radial < spec.top_radius + 1e-3)).all()


def test_open_boundary_is_a_rim(tmp_path):
    cylinder = trimesh.creation.cylinder(radius=0.03, height=0.08, sections=32)
    tube = trimesh.Trimesh(cylinder.vertices, cylinder.faces[np.abs(cylinder.face_normals[:, 2]) < 0.5])
    path = tmp_path / "tube.stl"
    tube.export(path)
    obj = load_object(path, decompose=False)
    points = sample_rim_points(obj, 6, seed=0, kinds=["boundary"])
    assert np.allclose(np.abs(points[:, 2]), 0.04)
    assert np.allclose(np.linalg.norm(points[:, :2], axis=1), 0.03, atol=1e-3)


@settings(max_examples=25, deadline=None)
@given(size=st.tuples(*[st.floats(0.02, 0.2)] * 3), seed=st.integers(0, 2**31), count=st.integers(1, 6))
def test_box_lip_points_lie_on_the_top_face(size, seed, count):
    box = trimesh.creation.box(size)
    candidates = rim_candidates(_as_object(box), ["lip"], lip_band=1e-6)
    points = farthest_point_sampling(candidates, count, np.random.default_rng(seed))
    assert points.shape == (count, 3)
    np.testing.assert_allclose(points[:, 2], size[2] / 2)
    assert (np.abs(points[:, :2]) <= np.array(size[:2]) / 2 + 1e-9).all()
    if count <= 4:  # the four top corners are the farthest-apart choices
        assert len(np.unique(points.round(9), axis=0)) == count


def _as_object(mesh: trimesh.Trimesh) -> GraspObject:
    """A GraspObject around `mesh` without loading a file (rim candidates need only the mesh)."""
    return GraspObject(name="box", path=Path("box.stl"), mesh=mesh,
                       parts=[mesh], mass=1.0, friction=0.8, center_of_mass=np.zeros(3),
                       inertia=np.eye(3), table_z=float(mesh.bounds[0, 2]))


def test_explicit_points_are_validated(goblet):
    ok = [[0.03, 0.0, 0.19], [0.035, 0.0, 0.21]]
    np.testing.assert_array_equal(validate_rim_points(goblet, ok), np.array(ok))
    with pytest.raises(InputError, match=r"points\[1\].*cm from the surface"):
        validate_rim_points(goblet, [[0.035, 0.0, 0.21], [0.0, 0.0, 0.5]])
    with pytest.raises(InputError, match="x, y, z"):
        validate_rim_points(goblet, [[0.0, 0.1]])
    with pytest.raises(InputError, match="NaN"):
        validate_rim_points(goblet, [[0.0, np.nan, 0.1]])


def test_bad_requests_are_rejected(goblet):
    with pytest.raises(InputError, match="rim kinds"):
        sample_rim_points(goblet, 3, seed=0, kinds=["handles"])
    with pytest.raises(InputError, match="count"):
        sample_rim_points(goblet, 0, seed=0)
    with pytest.raises(InputError, match="candidate points"):
        sample_rim_points(goblet, 10**6, seed=0)

"""Object loading, repair, mass properties, convex decomposition and the bundled objects."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import trimesh
from hypothesis import given
from hypothesis import strategies as st

from quatgrasp.errors import InputError
from quatgrasp.objects import GraspObject, bundled_names, bundled_object, load_object
from quatgrasp.objects import decompose
from quatgrasp.objects.decompose import decomposition_key, points_inside_parts, precomputed_path
from quatgrasp.objects.mesh import up_axis_rotation
from quatgrasp.objects.procedural import BUNDLED, DEVELOPMENT, Goblet, Mug, Pan, revolve_profile
from quatgrasp.quality import torque_scale_for
from quatgrasp.resources import models_dir


@pytest.fixture(autouse=True)
def private_cache(tmp_path, monkeypatch):
    """Every test gets an empty decomposition cache of its own."""
    monkeypatch.setenv("QUATGRASP_CACHE", str(tmp_path / "cache"))


@pytest.fixture
def no_coacd(monkeypatch):
    """Make any CoACD run fail, to prove a result came from a shipped file or the cache."""
    def refuse(*args, **kwargs):
        raise AssertionError("CoACD was run")
    monkeypatch.setattr(decompose, "run_coacd", refuse)


def small_cup() -> trimesh.Trimesh:
    """A coarse concave cup (5 cm, 4 mm walls): quick for CoACD."""
    profile = np.array([[0.0, 0.0], [0.025, 0.0], [0.025, 0.05], [0.021, 0.05], [0.021, 0.004], [0.0, 0.004]])
    return revolve_profile(profile, segments=16)


def test_stl_box_loads_with_known_mass_and_inertia(tmp_path):
    path = tmp_path / "box.stl"
    trimesh.creation.box([0.1, 0.05, 0.02]).export(path)
    obj = load_object(path, density=1000.0)
    assert isinstance(obj, GraspObject) and obj.name == "box"
    assert obj.mass == pytest.approx(1000.0 * 0.1 * 0.05 * 0.02)
    expected = obj.mass / 12 * np.diag([0.05**2 + 0.02**2, 0.1**2 + 0.02**2, 0.1**2 + 0.05**2])
    np.testing.assert_allclose(obj.inertia, expected, atol=1e-12)
    np.testing.assert_allclose(obj.center_of_mass, 0.0, atol=1e-12)
    assert torque_scale_for(obj.mesh.vertices, obj.center_of_mass) == pytest.approx(
        1.0 / np.linalg.norm([0.05, 0.025, 0.01]))
    assert obj.table_z == pytest.approx(-0.01)
    assert len(obj.parts) == 1 and obj.parts[0].is_convex


def test_default_mass_is_default_density_times_volume(tmp_path):
    path = tmp_path / "box.stl"
    trimesh.creation.box([0.1, 0.1, 0.1]).export(path)
    assert load_object(path).mass == pytest.approx(500.0 * 1e-3)
    assert load_object(path, mass=0.3).mass == 0.3


def test_obj_with_missing_material_file_loads(tmp_path):
    path = tmp_path / "textured.obj"
    box = trimesh.creation.box([0.04, 0.04, 0.04])
    lines = ["mtllib missing.mtl", "usemtl wood"]
    lines += [f"v {x} {y} {z}" for x, y, z in box.vertices]
    lines += ["vt 0 0", "vt 1 0", "vt 0 1"]
    lines += [f"f {a + 1}/1 {b + 1}/2 {c + 1}/3" for a, b, c in box.faces]
    path.write_text("\n".join(lines) + "\n")
    obj = load_object(path)
    assert obj.mesh.is_watertight
    assert obj.mesh.volume == pytest.approx(0.04**3)


def test_ply_loads(tmp_path):
    path = tmp_path / "sphere.ply"
    trimesh.creation.icosphere(subdivisions=2, radius=0.03).export(path)
    obj = load_object(path)
    assert obj.extents == pytest.approx([0.06] * 3, rel=1e-6)


def test_glb_scene_is_converted_from_y_up(tmp_path):
    path = tmp_path / "scene.glb"
    tall_in_y = trimesh.creation.box([0.02, 0.08, 0.03])
    second = trimesh.creation.box([0.02, 0.02, 0.03])
    second.apply_translation([0.0, 0.05, 0.0])  # on top of the first, in y-up terms
    trimesh.Scene([tall_in_y, second]).export(path)
    obj = load_object(path)
    np.testing.assert_allclose(obj.extents, [0.02, 0.03, 0.10], atol=1e-7)
    assert obj.mesh.bounds[1, 2] == pytest.approx(0.06)  # the second box ends up above, along +z


def test_scale_and_up_axis(tmp_path):
    path = tmp_path / "mm.stl"
    trimesh.creation.box([40.0, 10.0, 20.0]).export(path)
    with pytest.warns(UserWarning, match="scale=0.001"):
        load_object(path)
    obj = load_object(path, scale=0.001, up_axis="x")
    np.testing.assert_allclose(obj.extents, [0.02, 0.01, 0.04], atol=1e-9)
    flipped = load_object(path, scale=0.001, up_axis="-z")
    np.testing.assert_allclose(flipped.extents, [0.04, 0.01, 0.02], atol=1e-9)


@given(axis=st.sampled_from(["x", "y", "z", "-x", "-y", "-z", "+y"]))
def test_up_axis_rotation_is_proper_and_takes_the_axis_to_z(axis):
    matrix = up_axis_rotation(axis)
    rotation = matrix[:3, :3]
    np.testing.assert_allclose(rotation @ rotation.T, np.eye(3), atol=1e-12)
    assert np.linalg.det(rotation) == pytest.approx(1.0)
    up = np.zeros(3)
    up["xyz".index(axis[-1])] = -1.0 if axis.startswith("-") else 1.0
    np.testing.assert_allclose(rotation @ up, [0.0, 0.0, 1.0], atol=1e-12)
    np.testing.assert_allclose(matrix[:3, 3], 0.0)


def test_plausible_size_gives_no_warning(tmp_path):
    path = tmp_path / "cup.stl"
    small_cup().export(path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        load_object(path, decompose=False)


def test_tiny_object_warns(tmp_path):
    path = tmp_path / "tiny.stl"
    trimesh.creation.box([0.002, 0.002, 0.002]).export(path)
    with pytest.warns(UserWarning, match="larger scale"):
        load_object(path)


def test_repair_merges_duplicates_and_drops_degenerate_faces(tmp_path):
    box = trimesh.creation.box([0.05, 0.05, 0.05])
    soup = box.vertices[box.faces].reshape(-1, 3)  # every face with its own three vertices
    faces = np.arange(len(soup)).reshape(-1, 3)
    degenerate = np.array([[0, 0, 1]])
    duplicate = faces[:1]
    raw = trimesh.Trimesh(soup, np.vstack([faces, degenerate, duplicate]), process=False)
    path = tmp_path / "soup.ply"
    raw.export(path)
    obj = load_object(path)
    assert len(obj.mesh.vertices) == 8 and len(obj.mesh.faces) == 12
    assert obj.mesh.is_watertight and obj.mesh.volume == pytest.approx(0.05**3)


def test_small_hole_is_filled_and_inverted_winding_fixed(tmp_path):
    sphere = trimesh.creation.icosphere(subdivisions=3, radius=0.04)
    around_vertex = (sphere.faces == 0).any(axis=1)
    holed = trimesh.Trimesh(sphere.vertices, sphere.faces[~around_vertex][:, ::-1], process=False)  # inside out
    path = tmp_path / "holed.stl"
    holed.export(path)
    obj = load_object(path)
    assert obj.mesh.is_watertight
    assert obj.mesh.volume == pytest.approx(sphere.volume, rel=0.01)


def test_large_opening_stays_open_and_mass_comes_from_parts(tmp_path):
    box = trimesh.creation.box([0.06, 0.06, 0.06])
    top = box.face_normals[:, 2] > 0.5
    open_box = trimesh.Trimesh(box.vertices, box.faces[~top], process=False)
    path = tmp_path / "open.stl"
    open_box.export(path)
    obj = load_object(path, density=1000.0, decompose=False)
    assert not obj.mesh.is_watertight
    assert obj.mass == pytest.approx(1000.0 * 0.06**3)


@pytest.mark.parametrize("suffix, content, problem", [
    (".stl", b"", "empty"),
    (".stl", b"solid nonsense\n this is not an stl\n", "cannot read|no triangles"),
    (".stl", bytes(range(256)) * 3, "cannot read|no triangles"),
    (".obj", b"v 0 0 0\nv 1 0 0\n", "cannot read|no triangles"),
    (".xyz123", b"1 2 3\n", "cannot read"),
])
def test_broken_files_are_rejected_naming_the_file(tmp_path, suffix, content, problem):
    path = tmp_path / f"broken{suffix}"
    path.write_bytes(content)
    with pytest.raises(InputError, match=problem) as error:
        load_object(path)
    assert path.name in str(error.value)


def test_missing_file_is_rejected(tmp_path):
    with pytest.raises(InputError, match="not found") as error:
        load_object(tmp_path / "nowhere.obj")
    assert "nowhere.obj" in str(error.value)


def test_nan_vertices_are_rejected(tmp_path):
    path = tmp_path / "nan.obj"
    path.write_text("v 0 0 0\nv 1 0 0\nv nan 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n")
    with pytest.raises(InputError, match="NaN") as error:
        load_object(path)
    assert "nan.obj" in str(error.value)


def test_flat_mesh_is_rejected(tmp_path):
    path = tmp_path / "sheet.obj"
    path.write_text("v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nf 1 2 3\nf 1 3 4\n")
    with pytest.raises(InputError, match="flat") as error:
        load_object(path)
    assert "sheet.obj" in str(error.value)


@pytest.mark.parametrize("options, field", [
    ({"scale": 0.0}, "scale"), ({"mass": -1.0}, "mass"), ({"friction": float("nan")}, "friction"),
    ({"mass": 1.0, "density": 2.0}, "mass or density"), ({"up_axis": "w"}, "up_axis"),
])
def test_bad_options_are_rejected_naming_the_option(tmp_path, options, field):
    path = tmp_path / "box.stl"
    trimesh.creation.box([0.05, 0.05, 0.05]).export(path)
    with pytest.raises(InputError, match=field):
        load_object(path, **options)


def test_convex_object_needs_no_decomposition(tmp_path, no_coacd):
    path = tmp_path / "cylinder.stl"
    trimesh.creation.cylinder(radius=0.03, height=0.1, sections=32).export(path)
    assert len(load_object(path).parts) == 1


def test_decomposition_keeps_the_inside_free_and_is_cached(tmp_path, monkeypatch):
    """One CoACD run (a few seconds): a thin-walled cup's cavity stays free; the second load hits the cache."""
    path = tmp_path / "cup.stl"
    small_cup().export(path)
    first = load_object(path)
    assert len(first.parts) > 1
    inside_cup = np.array([[0.0, 0.0, 0.02], [0.012, 0.0, 0.03], [0.0, -0.012, 0.045]])
    assert not points_inside_parts(first.parts, inside_cup).any()
    assert points_inside_parts(first.parts, np.array([[0.023, 0.0, 0.03], [0.0, 0.0, 0.002]])).all()
    assert not any(path.parent.glob("*.npz")), "nothing may be written next to the user's mesh"

    def refuse(*args, **kwargs):
        raise AssertionError("CoACD was run")
    monkeypatch.setattr(decompose, "run_coacd", refuse)
    second = load_object(path)
    assert len(second.parts) == len(first.parts)
    for a, b in zip(first.parts, second.parts):
        np.testing.assert_array_equal(a.vertices, b.vertices)
    mesh = first.mesh
    assert decomposition_key(mesh, 0.05, 0) != decomposition_key(mesh, 0.1, 0)
    assert decomposition_key(mesh, 0.05, 0) != decomposition_key(mesh, 0.05, 1)


def test_open_nearly_convex_mesh_is_its_own_hull(tmp_path, no_coacd):
    sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.04)
    cut = sphere.vertices[sphere.faces].mean(axis=1)[:, 2] < 0.035  # a cap cut off: open, still convex
    path = tmp_path / "cut_sphere.stl"
    trimesh.Trimesh(sphere.vertices, sphere.faces[cut]).export(path)
    obj = load_object(path)
    assert not obj.mesh.is_watertight and len(obj.parts) == 1


def test_bundled_objects_exist_with_compact_precomputed_parts():
    names = bundled_names()
    assert set(BUNDLED) <= set(names)
    assert sum(name.startswith("goblet") for name in names) >= 3
    assert sum(name.startswith("pan") for name in names) >= 3
    folder = models_dir() / "objects"
    assert sum(f.stat().st_size for f in folder.iterdir()) < 5_000_000
    for name in BUNDLED:
        assert precomputed_path(bundled_object(name)).stat().st_size < 1_000_000


def test_unknown_bundled_name_lists_the_choices():
    with pytest.raises(InputError, match="goblet_tall"):
        bundled_object("chalice")


@pytest.mark.parametrize("name", sorted(BUNDLED))
def test_bundled_object_loads_precomputed_parts_with_cavity_free(name, no_coacd):
    obj = load_object(bundled_object(name))
    spec = BUNDLED[name]
    assert len(obj.parts) > 3
    assert obj.mesh.is_watertight and obj.table_z == pytest.approx(0.0, abs=1e-9)
    # the cavity just below the lip, on the axis and halfway out, must not be filled by any part
    lip_z = float(obj.mesh.bounds[1, 2]) if not isinstance(spec, Pan) else spec.depth
    if isinstance(spec, Goblet):
        radius = spec.bowl_radius * (1 - spec.tulip)
        probe_z = [spec.height - spec.bowl_depth / 2, lip_z - 0.01]
    elif isinstance(spec, Pan):
        radius, probe_z = spec.top_radius - spec.flare, [0.015, lip_z - 0.01]
    elif isinstance(spec, Mug):
        radius, probe_z = spec.radius, [0.02, lip_z - 0.01]
    else:
        radius, probe_z = spec.radius * 0.7, [spec.foot_height + spec.depth * 0.6, lip_z - 0.01]
    probes = np.array([[r, 0.0, z] for z in probe_z for r in (0.0, 0.4 * radius)])
    assert not points_inside_parts(obj.parts, probes).any(), name
    parts_volume = sum(part.volume for part in obj.parts)
    assert obj.mesh.volume <= parts_volume * 1.02
    assert parts_volume < 2.5 * obj.mesh.volume  # thin walls survive: no filled bowls


def test_bundled_sizes_are_realistic():
    for name, spec in BUNDLED.items():
        extents = load_object(bundled_object(name), decompose=False).extents
        if isinstance(spec, Goblet):
            assert 0.15 <= extents[2] <= 0.22, name
        if isinstance(spec, Pan):
            assert 0.16 <= 2 * spec.top_radius <= 0.28 and extents[0] > 2 * spec.top_radius + 0.1, name


def test_bundled_files_match_the_generator(tmp_path):
    """The shipped STL files are what the current procedural code writes (byte for byte)."""
    for name, spec in BUNDLED.items():
        fresh = tmp_path / f"{name}.stl"
        spec.mesh().export(fresh)
        assert fresh.read_bytes() == bundled_object(name).read_bytes(), name


def test_development_objects_match_the_generator_and_are_not_bundled(tmp_path):
    """models/objects/dev/ holds what the code writes for the development objects, with their parts, and
    `bundled_names` keeps them out of the user's list."""
    dev = models_dir() / "objects" / "dev"
    for name, spec in DEVELOPMENT.items():
        fresh = tmp_path / f"{name}.stl"
        spec.mesh().export(fresh)
        assert fresh.read_bytes() == (dev / f"{name}.stl").read_bytes(), name
        assert len(load_object(dev / f"{name}.stl").parts) > 1, name  # the shipped decomposition is used
        assert name not in bundled_names() and name not in BUNDLED

"""Convex decomposition of concave objects with CoACD, cached by the mesh's content hash.

MuJoCo collides every mesh geom as its convex hull, which would fill a goblet's bowl; CoACD (Wei et al.,
SIGGRAPH 2022, PyPI `coacd`) splits a concave mesh into nearly convex parts. It takes seconds, so results
are cached under `quatgrasp.resources.cache_dir()/decompositions/<hash>.npz`, where the hash covers the
mesh's vertices and faces and every CoACD parameter. A mesh may also ship a precomputed decomposition
beside it (`<stem>.parts.npz`, as the bundled objects do); it is used only when its hash matches.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
import warnings
from pathlib import Path

import numpy as np
import trimesh

from quatgrasp.resources import cache_dir

# Fixed CoACD settings: threshold 0.05 keeps 3 mm walls apart from the bowl they enclose (measured on a
# 3 mm-walled cup: 28 parts, bowl left free; 0.1 gave 12 parts and 47 % extra volume); a fixed seed makes the result reproducible.
DEFAULT_THRESHOLD = 0.05
DEFAULT_SEED = 0
# A mesh whose hull exceeds its volume by less than this fraction is treated as convex: its hull is its part.
CONVEX_TOLERANCE = 0.03
_FORMAT_VERSION = 1


def decomposition_key(mesh: trimesh.Trimesh, threshold: float, seed: int) -> str:
    """Content hash of the mesh geometry plus the decomposition parameters (hex SHA-256)."""
    digest = hashlib.sha256()
    digest.update(np.ascontiguousarray(np.round(mesh.vertices, 9), dtype=np.float64).tobytes())
    digest.update(np.ascontiguousarray(mesh.faces, dtype=np.int64).tobytes())
    params = {"threshold": float(threshold), "seed": int(seed), "format": _FORMAT_VERSION}
    digest.update(json.dumps(params, sort_keys=True).encode())
    return digest.hexdigest()


def precomputed_path(mesh_path: Path) -> Path:
    """Where a mesh file's shipped decomposition lives: `<stem>.parts.npz` beside it."""
    return mesh_path.with_name(mesh_path.stem + ".parts.npz")


def is_nearly_convex(mesh: trimesh.Trimesh, tolerance: float = CONVEX_TOLERANCE) -> bool:
    """True if the mesh is its own convex hull, near enough.

    A closed mesh: its hull adds less than `tolerance` of its volume. An open mesh (no volume): no vertex
    lies deeper inside the hull than `tolerance` x 1/3 of the hull's bounding-box diagonal.
    """
    hull = mesh.convex_hull
    if mesh.is_watertight and mesh.volume > 0:
        return bool(hull.volume <= (1.0 + tolerance) * mesh.volume)
    depth_limit = tolerance / 3 * float(np.linalg.norm(hull.extents))
    for chunk in np.array_split(mesh.vertices, max(1, len(mesh.vertices) // 2000)):
        depths = np.einsum("fk,nfk->nf", hull.face_normals, hull.triangles[None, :, 0, :] - chunk[:, None, :])
        if depths.min(axis=1).max() > depth_limit:
            return False
    return True


def points_inside_parts(parts: list[trimesh.Trimesh], points: np.ndarray, margin: float = 0.0) -> np.ndarray:
    """For each point (n, 3): is it inside (deeper than `margin`) any of the convex `parts`?

    Used to check that a decomposition leaves a vessel's cavity free.
    """
    points = np.asarray(points, dtype=float)
    inside = np.zeros(len(points), dtype=bool)
    for part in parts:
        heights = np.einsum("nfk,fk->nf", points[:, None, :] - part.triangles[None, :, 0, :], part.face_normals)
        inside |= (heights < -margin).all(axis=1)
    return inside


def run_coacd(mesh: trimesh.Trimesh, threshold: float = DEFAULT_THRESHOLD,
              seed: int = DEFAULT_SEED) -> list[trimesh.Trimesh]:
    """Decompose `mesh` with CoACD (no cache); returns convex hull meshes of the parts."""
    import coacd

    coacd.set_log_level("error")
    result = coacd.run_coacd(coacd.Mesh(np.asarray(mesh.vertices, dtype=float),
                                        np.asarray(mesh.faces, dtype=int)),
                             threshold=threshold, seed=seed)
    return [trimesh.Trimesh(vertices, faces).convex_hull for vertices, faces in result]


def save_parts(path: Path, parts: list[trimesh.Trimesh], key: str) -> None:
    """Write parts compactly (float32 vertices, int32 faces, concatenated) to `path` atomically."""
    vertices = np.concatenate([part.vertices for part in parts]).astype(np.float32)
    faces = np.concatenate([part.faces for part in parts]).astype(np.int32)
    path.parent.mkdir(parents=True, exist_ok=True)
    handle, temporary = tempfile.mkstemp(dir=path.parent, suffix=".npz.tmp")
    with os.fdopen(handle, "wb") as stream:
        np.savez_compressed(stream, key=np.array(key), vertices=vertices, faces=faces,
                            vertex_counts=np.array([len(p.vertices) for p in parts], dtype=np.int32),
                            face_counts=np.array([len(p.faces) for p in parts], dtype=np.int32))
    os.chmod(temporary, 0o644)  # mkstemp makes it private; shipped files must be readable by all
    os.replace(temporary, path)


def load_parts(path: Path) -> tuple[str, list[trimesh.Trimesh]]:
    """Read a file written by `save_parts`: (key, parts)."""
    with np.load(path) as data:
        key = str(data["key"])
        vertex_splits = np.cumsum(data["vertex_counts"])[:-1]
        face_splits = np.cumsum(data["face_counts"])[:-1]
        vertices = np.split(data["vertices"].astype(float), vertex_splits)
        faces = np.split(data["faces"].astype(np.int64), face_splits)
    return key, [trimesh.Trimesh(v, f, process=False) for v, f in zip(vertices, faces)]


def _read_matching(path: Path, key: str) -> list[trimesh.Trimesh] | None:
    """Parts stored at `path` if the file exists, is readable and was made for `key`; else None."""
    if not path.is_file():
        return None
    try:
        stored_key, parts = load_parts(path)
    except (OSError, ValueError, KeyError):
        return None
    return parts if stored_key == key else None


def convex_parts(mesh: trimesh.Trimesh, source: Path | None = None,
                 threshold: float = DEFAULT_THRESHOLD, seed: int = DEFAULT_SEED) -> list[trimesh.Trimesh]:
    """Convex collision parts of `mesh`: its hull if nearly convex, else a (cached) CoACD decomposition.

    Looks first beside `source` (a shipped `<stem>.parts.npz`), then in the cache folder; computes and
    caches otherwise. Nothing is ever written next to `source`.
    """
    if is_nearly_convex(mesh):
        return [mesh.convex_hull]
    key = decomposition_key(mesh, threshold, seed)
    if source is not None:
        shipped = _read_matching(precomputed_path(Path(source)), key)
        if shipped is not None:
            return shipped
    cached_file = cache_dir() / "decompositions" / f"{key}.npz"
    cached = _read_matching(cached_file, key)
    if cached is not None:
        return cached
    if not mesh.is_watertight:
        warnings.warn(f"{source or 'mesh'}: not closed, so CoACD remeshes it first; this can take minutes "
                      f"(measured: 131 s for a 48-face open cup, against 6 s closed), once: the result is cached",
                      stacklevel=3)
    save_parts(cached_file, run_coacd(mesh, threshold, seed), key)
    return load_parts(cached_file)[1]  # the stored float32 form, so first and cached calls agree

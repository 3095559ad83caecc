"""Grasp Wrench Space (GWS) quality: contact wrenches, the signed Ferrari-Canny epsilon and the hull volume.

Conventions (Ferrari & Canny 1992, Miller & Allen's GraspIt! 2004; docs/design.md):

- A contact is a point ``p`` on the object, a unit normal ``n`` pointing INTO the object (the direction the
  finger pushes) and a Coulomb friction coefficient ``mu``. Its friction cone is linearised by ``edges``
  forces ``f_j = n + mu (cos a_j t1 + sin a_j t2)``, ``a_j = 2 pi j / edges``, each with unit normal
  component (the L1 / "sum of normal forces is 1" grasp wrench space).
- The wrench of a force is ``(f, torque_scale * (p - center) x f)``; ``torque_scale = 1 / r_max`` with
  ``r_max`` the largest distance from the centre of mass to the mesh makes torques comparable to forces
  and the quality independent of the object's size.
- The tangent basis ``t1, t2`` of a contact is built from the direction of ``p - center`` projected onto
  the contact plane, so rotating the whole grasp (points, normals and centre together) rotates every
  wrench and leaves epsilon and volume unchanged. Only when ``p - center`` is (nearly) parallel to ``n``
  does it fall back to a fixed world axis.
- Signed epsilon of a wrench set ``W``:
  * origin strictly inside ``conv(W)``: the radius of the largest ball about the origin inside the hull,
    i.e. the smallest offset of a hull facet plane from the origin (> 0, the classic Ferrari-Canny value);
  * origin outside the hull: minus the Euclidean distance from the origin to the hull (< 0). The
    distance, not the most violated facet plane: that plane's offset is not monotone when a wrench is
    added (measured: 44 of 300 random 3-D hulls got worse by adding a point), while the distance is, so
    epsilon never decreases when a contact is added, and it is continuous through 0, which gives an
    optimiser a slope to climb towards force closure. It needs no hull, so it also grades degenerate sets
    (contacts all pushing one way span a flat hull 1 away from the origin: epsilon -1);
  * origin in a degenerate hull (fewer than ``d + 1`` affinely independent wrenches, e.g. two antipodal
    point contacts, whose wrenches span 5 of 6 dimensions around the origin), or no contact at all: 0.0 —
    no force closure, never an exception.
- Volume: the ``d``-dimensional volume of the hull (0.0 when degenerate).

Order of work: the distance to the hull by non-negative least squares (cheap; it settles every grasp
without closure), then, only when the origin is in the hull, rank deficiency from the singular values of
the centred wrenches, then qhull without joggling ("QJ" would invent a full-dimensional hull) for the
facets, after dropping wrenches within 1e-9 (relative) of another (qhull fails on MuJoCo's repeated
contacts otherwise); a remaining ``QhullError`` counts as degenerate.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike
from scipy.optimize import nnls
from scipy.spatial import ConvexHull, QhullError

from quatgrasp.errors import InputError

# Singular values below this fraction of the largest count as zero: the hull is flat in that direction.
_RANK_TOLERANCE = 1e-9
# Below this length, p - center is treated as parallel to the contact normal (tangent basis fallback).
_PARALLEL_TOLERANCE = 1e-9
# The origin counts as outside the hull when farther than this fraction of the largest wrench coordinate.
_INSIDE_TOLERANCE = 1e-9
# Wrenches closer than this fraction of the largest coordinate count as one point for qhull.
_DUPLICATE_TOLERANCE = 1e-9
# Weight of the "weights sum to one" row in the non-negative least squares for the distance to the hull.
_SIMPLEX_WEIGHT = 1e4


def _as_contacts(
    points: ArrayLike, normals: ArrayLike, mu: ArrayLike | float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Validate contact arrays; return points (n,3), unit normals (n,3) and mu (n,)."""
    points = np.asarray(points, dtype=float)
    normals = np.asarray(normals, dtype=float)
    if points.ndim != 2 or points.shape[1] != 3:
        raise InputError(f"points: expected shape (n, 3), got {points.shape}")
    if normals.shape != points.shape:
        raise InputError(f"normals: expected shape {points.shape} like points, got {normals.shape}")
    if not (np.isfinite(points).all() and np.isfinite(normals).all()):
        raise InputError("points/normals: contain NaN or infinite values")
    lengths = np.linalg.norm(normals, axis=1)
    if (lengths < 1e-12).any():
        raise InputError("normals: a contact normal has zero length")
    mu = np.asarray(mu, dtype=float)
    if mu.ndim == 0:
        mu = np.full(len(points), float(mu))
    if mu.shape != (len(points),):
        raise InputError(f"mu: expected a number or shape ({len(points)},), got {mu.shape}")
    if not np.isfinite(mu).all() or (mu < 0).any():
        raise InputError("mu: friction coefficients must be finite and >= 0")
    return points, normals / lengths[:, None], mu


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (broadcast), the same arithmetic as np.cross without its set-up cost."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a1 * b2 - a2 * b1
    out[..., 1] = a2 * b0 - a0 * b2
    out[..., 2] = a0 * b1 - a1 * b0
    return out


def _tangent_bases(offsets: np.ndarray, normals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Orthonormal tangents (t1, t2) per contact, t1 along the in-plane part of ``offsets`` when it exists."""
    in_plane = offsets - np.sum(offsets * normals, axis=1, keepdims=True) * normals
    # Fallback for p - c parallel to n: the world axis least aligned with the normal.
    axes = np.eye(3)[np.argmin(np.abs(normals), axis=1)]
    fallback = _cross(normals, axes)
    length = np.linalg.norm(in_plane, axis=1)
    scale = np.maximum(np.linalg.norm(offsets, axis=1), 1.0)
    use_fallback = length <= _PARALLEL_TOLERANCE * scale
    t1 = np.where(use_fallback[:, None], fallback, in_plane)
    t1 /= np.linalg.norm(t1, axis=1, keepdims=True)
    return t1, _cross(normals, t1)


def grasp_wrenches(
    points: ArrayLike,
    normals: ArrayLike,
    mu: ArrayLike | float,
    center: ArrayLike,
    torque_scale: float,
    edges: int = 8,
) -> np.ndarray:
    """Primitive wrenches (n * edges, 6) of the linearised friction cones, contact-major.

    ``normals`` point into the object; row ``i * edges + j`` is edge ``j`` of contact ``i``:
    ``(f, torque_scale * (p - center) x f)`` with ``f = n + mu (cos a_j t1 + sin a_j t2)``.
    """
    points, normals, mu = _as_contacts(points, normals, mu)
    center = np.asarray(center, dtype=float)
    if center.shape != (3,) or not np.isfinite(center).all():
        raise InputError(f"center: expected 3 finite numbers, got {center.tolist()}")
    if not (np.isfinite(torque_scale) and torque_scale > 0):
        raise InputError(f"torque_scale: must be a finite number > 0, got {torque_scale}")
    if int(edges) != edges or edges < 1:
        raise InputError(f"edges: must be an integer >= 1, got {edges}")
    edges = int(edges)
    offsets = points - center
    t1, t2 = _tangent_bases(offsets, normals)
    angles = 2.0 * np.pi * np.arange(edges) / edges
    tangential = np.cos(angles)[None, :, None] * t1[:, None, :] + np.sin(angles)[None, :, None] * t2[:, None, :]
    forces = normals[:, None, :] + mu[:, None, None] * tangential  # (n, edges, 3)
    torques = torque_scale * _cross(offsets[:, None, :], forces)
    return np.concatenate([forces, torques], axis=2).reshape(-1, 6)


def _as_wrenches(wrenches: ArrayLike) -> np.ndarray:
    """Validate a wrench set: a finite (m, d) array with d >= 1."""
    W = np.asarray(wrenches, dtype=float)
    if W.ndim != 2 or W.shape[1] < 1:
        raise InputError(f"wrenches: expected shape (m, d) with d >= 1, got {W.shape}")
    if not np.isfinite(W).all():
        raise InputError("wrenches: contain NaN or infinite values")
    return W


def _is_degenerate(W: np.ndarray) -> bool:
    """True when W (m, d) does not span d dimensions: fewer than d + 1 affinely independent rows."""
    m, d = W.shape
    if m <= d:
        return True
    singular = np.linalg.svd(W - W.mean(axis=0), compute_uv=False)
    return bool(singular[-1] <= _RANK_TOLERANCE * max(singular[0], 1e-300))


def _without_near_duplicates(W: np.ndarray) -> np.ndarray:
    """W without rows closer than a roundoff-sized tolerance to an earlier row.

    Qhull (without joggling) stops with a precision error on points 1e-13 apart, which MuJoCo's repeated
    contacts produce; dropping them moves the hull by less than the tolerance.
    """
    tolerance = _DUPLICATE_TOLERANCE * max(float(np.abs(W).max()), 1e-300)
    close = np.linalg.norm(W[:, None, :] - W[None, :, :], axis=2) <= tolerance
    return W[~np.triu(close, 1).any(axis=0)]


def _hull(W: np.ndarray) -> ConvexHull | None:
    """Qhull's hull of a full-dimensional W (d >= 2) with scipy's default options, None if qhull fails."""
    try:
        return ConvexHull(_without_near_duplicates(W))
    except QhullError:
        return None


def _distance_to_hull(W: np.ndarray) -> float | None:
    """Euclidean distance from the origin to conv(W): the minimum-norm convex combination of the rows.

    Non-negative least squares with a heavily weighted "weights sum to one" row; dividing the combination
    by its weight sum makes the answer a point of the hull, exact once the active rows are found.
    None if the solver runs out of iterations (not seen in practice; the caller falls back to the facets).
    """
    system = np.vstack([W.T, np.full((1, len(W)), _SIMPLEX_WEIGHT)])
    target = np.zeros(W.shape[1] + 1)
    target[-1] = _SIMPLEX_WEIGHT
    try:
        weights, _ = nnls(system, target, maxiter=50 * len(W))
    except RuntimeError:
        return None
    return float(np.linalg.norm(W.T @ weights) / weights.sum())


def _quality(W: np.ndarray, with_volume: bool) -> tuple[float, float]:
    """(signed epsilon, hull volume) of a validated W; the volume is NaN unless ``with_volume``."""
    if len(W) == 0:
        return 0.0, 0.0
    if W.shape[1] == 1:
        return float(min(W.max(), -W.min())), float(W.max() - W.min())
    # Outside: a least-squares problem answers, far cheaper than the hull (most grasps lack closure).
    distance = _distance_to_hull(W)
    outside = distance is not None and distance > _INSIDE_TOLERANCE * max(float(np.abs(W).max()), 1e-300)
    if outside and not with_volume:
        return -distance, float("nan")
    hull = None if _is_degenerate(W) else _hull(W)
    hull_volume = 0.0 if hull is None else float(hull.volume)
    if outside:
        return -distance, hull_volume
    if hull is None:
        return 0.0, hull_volume
    # Qhull facets: a . x + b <= 0 inside, |a| = 1, so -b is the origin's signed distance inside each plane.
    nearest_offset = float(np.min(-hull.equations[:, -1]))
    if distance is None:  # solver failure: the most violated facet plane bounds the distance from below
        return nearest_offset, hull_volume
    return max(nearest_offset, 0.0), hull_volume


def epsilon_from_wrenches(wrenches: ArrayLike) -> float:
    """Signed L1 (Ferrari-Canny) quality of a wrench set (m, d): > 0 exactly when the origin is strictly inside.

    Inside: radius of the largest origin-centred ball in the hull. Outside: minus the distance from the
    origin to the hull. Origin in a degenerate (flat) hull, or no wrench: 0.0. Never raises on geometry.
    """
    return _quality(_as_wrenches(wrenches), with_volume=False)[0]


def volume_from_wrenches(wrenches: ArrayLike) -> float:
    """d-dimensional volume of conv(W) (length for d = 1); 0.0 for a degenerate hull or no wrench."""
    W = _as_wrenches(wrenches)
    if len(W) == 0:
        return 0.0
    if W.shape[1] == 1:
        return float(W.max() - W.min())
    hull = None if _is_degenerate(W) else _hull(W)
    return 0.0 if hull is None else float(hull.volume)


def epsilon_and_volume_from_wrenches(wrenches: ArrayLike) -> tuple[float, float]:
    """Both qualities of a wrench set from one hull: half the cost of the two calls when both are wanted."""
    return _quality(_as_wrenches(wrenches), with_volume=True)


def epsilon(
    points: ArrayLike,
    normals: ArrayLike,
    mu: ArrayLike | float,
    center: ArrayLike,
    torque_scale: float,
    edges: int = 8,
) -> float:
    """Signed epsilon quality of a grasp given its contacts (see ``epsilon_from_wrenches``)."""
    return epsilon_from_wrenches(grasp_wrenches(points, normals, mu, center, torque_scale, edges))


def volume(
    points: ArrayLike,
    normals: ArrayLike,
    mu: ArrayLike | float,
    center: ArrayLike,
    torque_scale: float,
    edges: int = 8,
) -> float:
    """Volume of the grasp wrench space of a grasp given its contacts (see ``volume_from_wrenches``)."""
    return volume_from_wrenches(grasp_wrenches(points, normals, mu, center, torque_scale, edges))


def epsilon_and_volume(
    points: ArrayLike,
    normals: ArrayLike,
    mu: ArrayLike | float,
    center: ArrayLike,
    torque_scale: float,
    edges: int = 8,
) -> tuple[float, float]:
    """(signed epsilon, volume) of a grasp from one hull (see ``epsilon_and_volume_from_wrenches``)."""
    return epsilon_and_volume_from_wrenches(grasp_wrenches(points, normals, mu, center, torque_scale, edges))


def torque_scale_for(mesh_vertices: ArrayLike, center: ArrayLike) -> float:
    """``1 / r_max``: r_max is the largest distance from ``center`` (the centre of mass) to a mesh vertex."""
    vertices = np.asarray(mesh_vertices, dtype=float)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or len(vertices) == 0:
        raise InputError(f"mesh_vertices: expected shape (n, 3) with n >= 1, got {vertices.shape}")
    r_max = float(np.max(np.linalg.norm(vertices - np.asarray(center, dtype=float), axis=1)))
    if not (np.isfinite(r_max) and r_max > 0):
        raise InputError("mesh_vertices: all vertices coincide with the centre (r_max = 0)")
    return 1.0 / r_max


def _first_connected(linked: np.ndarray) -> np.ndarray:
    """For a symmetric (n, n) link matrix: the lowest index in each node's connected component.

    Reachability by repeated squaring (about log2 n boolean matrix products): for the few dozen contacts of
    a grasp far cheaper than building a sparse graph for scipy's connected_components.
    """
    reach = linked.astype(float)
    np.fill_diagonal(reach, 1.0)  # every node reaches itself, whatever roundoff did to its own link
    while True:
        grown = (reach @ reach > 0).astype(float)
        if np.array_equal(grown, reach):
            return np.argmax(reach, axis=1)
        reach = grown


def merge_contacts(
    points: ArrayLike,
    normals: ArrayLike,
    mu: ArrayLike | float,
    tol: float,
    max_normal_angle: float = np.radians(20.0),
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Merge near-duplicate contacts (MuJoCo reports several nearly identical ones per pad).

    Contacts closer than ``tol`` (metres) whose normals differ by at most ``max_normal_angle`` (radians)
    are linked; each connected group becomes one contact at its mean point, with its normalised mean
    normal and mean mu. The normal test keeps the two sides of a thin wall apart. Returns
    ``(points (k, 3), normals (k, 3), mu (k,))`` with groups in order of their first contact.
    """
    points, normals, mu = _as_contacts(points, normals, mu)
    if not (np.isfinite(tol) and tol >= 0):
        raise InputError(f"tol: must be a finite distance >= 0, got {tol}")
    if len(points) == 0:
        return points.copy(), normals.copy(), mu.copy()
    close = np.linalg.norm(points[:, None, :] - points[None, :, :], axis=2) <= tol
    aligned = normals @ normals.T >= np.cos(max_normal_angle)
    # Each contact's group is numbered by the first contact it is connected to, so the groups come out in
    # order of their first contact.
    _, group = np.unique(_first_connected(close & aligned), return_inverse=True)
    counts = np.bincount(group)
    merged_points = np.zeros((len(counts), 3))
    merged_normals = np.zeros((len(counts), 3))
    np.add.at(merged_points, group, points)
    np.add.at(merged_normals, group, normals)
    merged_mu = np.bincount(group, weights=mu) / counts
    merged_normals /= np.linalg.norm(merged_normals, axis=1, keepdims=True)
    return merged_points / counts[:, None], merged_normals, merged_mu

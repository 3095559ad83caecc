"""Grasp Wrench Space (GWS) quality: contact wrenches, the signed Ferrari-Canny epsilon and the hull volume.

Conventions (Ferrari & Canny 1992; Miller & Allen's GraspIt!, 2004; docs/design.md):

- A contact is a point ``p`` on the object, a unit normal ``n`` pointing INTO the object (the direction the
  finger pushes), a Coulomb friction coefficient ``mu`` and a torsional friction coefficient ``gamma``
  (metres: the largest torque about ``n`` per unit normal force). Its friction cone is linearised by
  ``edges`` forces ``f_j = n + mu (cos a_j t1 + sin a_j t2)``, ``a_j = 2 pi j / edges``, each with unit
  normal component (the L1 / "sum of normal forces is 1" grasp wrench space).
- The wrench of a force is ``(f, torque_scale * (p - center) x f)``; ``torque_scale = 1 / r_max`` with
  ``r_max`` the largest distance from the centre of mass to the mesh makes torques comparable to forces
  and the quality independent of the object's size.
- Soft-finger contacts (``gamma > 0``, the soft-finger model of Murray, Li & Sastry 1994, ch. 5): the pad
  also resists torsion about the normal, up to ``gamma`` times the normal force. The contact gains the two
  wrenches ``(n, torque_scale * ((p - center) x n +- gamma n))``: the poles of the linearised friction
  ellipsoid of GraspIt!'s soft contact (whose cone edges are its equator), and the torsional row of a
  MuJoCo contact of condim 4 or 6, whose elliptic cone bounds ``|torsion| <= gamma f_n`` (``friction[2]``).
  Dex-Net (Mahler et al. 2017) adds pure torsion columns ``(0, +-torque_scale pi r^2 mu n)`` for a finger
  of radius r instead; carrying the normal force keeps every primitive wrench at unit normal force, like the
  cone edges. ``gamma = 0`` is the point contact with friction: no torsion rows, the same wrenches bit for bit.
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
- Volume: the ``d``-dimensional volume of the hull (0.0 when degenerate), from qhull, computed only when
  asked for.

Order of work for epsilon: the distance to the hull by non-negative least squares (cheap; it settles every
grasp without closure), then, only when the origin is in the hull, rank deficiency from the singular values
of the centred wrenches, then the nearest facet. That last step expands a polytope inside the hull towards
the origin (the expanding polytope algorithm of van den Bergen 2001, as Zheng 2013 applies it to this
quality): it builds only the facets nearest the origin, not the whole hull, and its answer is certified
(see ``_nearest_facet_offset``). Should its linear algebra fail, qhull's full hull answers instead, without
joggling ("QJ" would invent a full-dimensional hull), after dropping wrenches within 1e-9 (relative) of
another (qhull fails on MuJoCo's repeated contacts otherwise); a remaining ``QhullError`` counts as
degenerate.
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
# Weights of the "weights sum to one" row in the non-negative least squares for the distance to the hull,
# tried in turn until the answer passes the optimality check (1e4 alone once stopped 2e-6 short).
_SIMPLEX_WEIGHTS = (1e4, 1e2, 1e6)
# The expanding polytope: a wrench counts as beyond a facet plane, and a facet as one of the hull's, beyond
# (within) this fraction of the largest wrench coordinate. It bounds the error of the nearest facet's offset.
_FACET_TOLERANCE = 1e-12
EPSILON_METHODS = ("expand", "qhull")


def _per_contact(value: ArrayLike | float, count: int, name: str) -> np.ndarray:
    """A scalar or one value per contact, as a finite, non-negative (count,) array; InputError naming ``name``."""
    value = np.asarray(value, dtype=float)
    if value.ndim == 0:
        value = np.full(count, float(value))
    if value.shape != (count,):
        raise InputError(f"{name}: expected a number or shape ({count},), got {value.shape}")
    if not np.isfinite(value).all() or (value < 0).any():
        raise InputError(f"{name}: coefficients must be finite and >= 0")
    return value


def _as_contacts(
    points: ArrayLike, normals: ArrayLike, mu: ArrayLike | float, torsion: ArrayLike | float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Validate contact arrays; return points (n,3), unit normals (n,3), mu (n,) and torsion (n,)."""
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
    mu = _per_contact(mu, len(points), "mu")
    torsion = _per_contact(torsion, len(points), "torsion")
    return points, normals / lengths[:, None], mu, torsion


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
    torsion: ArrayLike | float = 0.0,
) -> np.ndarray:
    """Primitive wrenches (k, 6) of the linearised contacts, contact-major.

    ``normals`` point into the object. Contact ``i`` contributes ``edges`` rows, edge ``j`` being
    ``(f, torque_scale * (p - center) x f)`` with ``f = n + mu (cos a_j t1 + sin a_j t2)``, followed, when
    its ``torsion`` gamma (metres; a number or one per contact) is > 0, by the soft-finger rows
    ``(n, torque_scale * ((p - center) x n + gamma n))`` and then ``- gamma n``. With ``torsion=0`` the
    result is the point-contact model, row for row.
    """
    points, normals, mu, torsion = _as_contacts(points, normals, mu, torsion)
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
    cones = np.concatenate([forces, torques], axis=2)  # (n, edges, 6)
    soft = torsion > 0
    if not soft.any():
        return cones.reshape(-1, 6)
    # Soft fingers: normal force with +-gamma of torsion about the normal, after each contact's cone edges.
    twist = torsion[:, None, None] * np.array([1.0, -1.0])[None, :, None] * normals[:, None, :]
    spin_torques = torque_scale * (_cross(offsets, normals)[:, None, :] + twist)  # (n, 2, 3)
    spins = np.concatenate([np.repeat(normals[:, None, :], 2, axis=1), spin_torques], axis=2)
    rows = np.concatenate([cones, spins], axis=1)  # (n, edges + 2, 6)
    keep = np.ones(rows.shape[:2], dtype=bool)
    keep[:, edges:] = soft[:, None]
    return rows[keep]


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
    by its weight sum makes the answer a point of the hull, exact once the active rows are found, which the
    first-order optimality test checks (every row at least as far along the point as the point itself).
    None if the solver runs out of iterations (not seen in practice; the caller falls back to the facets).
    """
    scale_squared = max(float(np.abs(W).max()), 1e-300) ** 2
    found = []
    for simplex_weight in _SIMPLEX_WEIGHTS:
        system = np.vstack([W.T, np.full((1, len(W)), simplex_weight)])
        target = np.zeros(W.shape[1] + 1)
        target[-1] = simplex_weight
        try:
            weights, _ = nnls(system, target, maxiter=50 * len(W))
        except RuntimeError:
            continue
        point = W.T @ weights / weights.sum()
        found.append(float(np.linalg.norm(point)))
        # optimal iff no row lies on the origin's side of the plane through the point normal to it
        if float(np.min(W @ point)) >= point @ point - _INSIDE_TOLERANCE * scale_squared:
            return found[-1]
    # every weighting stopped at a non-optimal active set: each answer is a point of the hull, so the
    # nearest of them is the best bound; None if the solver failed every time
    return min(found) if found else None


def _initial_simplex(W: np.ndarray, tolerance: float) -> np.ndarray | None:
    """Sorted indices of d + 1 rows of W spanning a d-simplex, each the farthest from the span of those
    before it; None when some direction has no row farther than ``tolerance`` (a flat set)."""
    chosen = [int(np.argmax(np.sum((W - W.mean(axis=0)) ** 2, axis=1)))]
    residual = W - W[chosen[0]]
    for _ in range(W.shape[1]):
        lengths = np.einsum("ij,ij->i", residual, residual)
        i = int(np.argmax(lengths))
        if lengths[i] <= tolerance**2:
            return None
        direction = residual[i] / np.sqrt(lengths[i])
        residual = residual - np.outer(residual @ direction, direction)
        chosen.append(i)
    return np.sort(chosen)


def _facet_planes(corners: np.ndarray, inner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Unit normals (k, d) pointing away from ``inner`` and offsets b (k,), ``n . x = b`` on the plane, of
    the facets whose d vertices are ``corners`` (k, d, d). Solving ``a . (x - inner) = 1`` at the vertices
    is backward stable: the plane passes through its vertices to roundoff however thin the facet."""
    count, d, _ = corners.shape
    a = np.linalg.solve(corners - inner, np.ones((count, d, 1)))[..., 0]
    length = np.sqrt(np.einsum("kj,kj->k", a, a))
    return a / length[:, None], (1.0 + a @ inner) / length


def _unpaired(ridges: np.ndarray, powers: np.ndarray | None) -> np.ndarray:
    """The rows of ``ridges`` (sorted vertex indices) that occur an odd number of times: the horizon."""
    if powers is None:  # too many rows or dimensions for one integer key per ridge
        _, first, counts = np.unique(ridges, axis=0, return_index=True, return_counts=True)
    else:
        _, first, counts = np.unique(ridges @ powers, return_index=True, return_counts=True)
    return ridges[first[counts % 2 == 1]]


def _nearest_facet_offset(W: np.ndarray) -> float | None:
    """The smallest offset from the origin of a facet plane of conv(W), W full-dimensional (d >= 2) with the
    origin in its hull, to within ``_FACET_TOLERANCE`` of the largest coordinate; None if the linear
    algebra fails (the caller asks qhull).

    Expanding polytope: start from a d-simplex of rows of W and its centroid c; repeatedly take the facet
    of the current polytope P nearest the origin, and the row of W farthest along its normal. If that row
    is no farther out than the facet, the facet lies on a supporting plane of W: the answer. Otherwise the
    row joins P (beneath-beyond: the facets it sees go, the ridges on their rim are joined to it). Each
    step adds a row, so at most m - d - 1 steps; typically only the facets near the origin get built.

    Why it is exact: the facet chosen last gives an upper bound (a supporting plane of W at that offset).
    For the lower bound, the facets always form a closed surface (mod 2) winding once around c — each step
    replaces the facets a row sees by the cone from it over their rim, which does not contain c since c
    lies inside every facet plane — so when every facet plane has the origin strictly inside, every ray
    from the origin crosses a facet of P, no nearer than that facet's plane, and the segment to it lies
    in conv(W). Hence the ball of radius min offset lies in conv(W), whatever roundoff did to the facets'
    shapes: the two bounds differ by at most the tolerance.
    """
    m, d = W.shape
    tolerance = _FACET_TOLERANCE * max(float(np.abs(W).max()), 1e-300)
    simplex = _initial_simplex(W, tolerance)
    if simplex is None:
        return None
    inner = W[simplex].mean(axis=0)
    capacity = 8 * (d + 1)
    vertices = np.empty((capacity, d), dtype=np.int64)  # each facet's d vertex indices, ascending
    normals = np.zeros((capacity, d))
    offsets = np.full(capacity, np.inf)  # +inf marks a removed (or unused) facet
    first = np.broadcast_to(simplex, (d + 1, d + 1))[~np.eye(d + 1, dtype=bool)].reshape(d + 1, d)
    count = d + 1
    vertices[:count] = first
    in_polytope = np.zeros(m, dtype=bool)
    in_polytope[simplex] = True
    # ridge r of a facet drops its vertex r; a ridge's key is its vertex indices in base m
    ridge_columns = np.nonzero(~np.eye(d, dtype=bool))[1].reshape(d, d - 1)
    powers = m ** np.arange(d - 2, -1, -1, dtype=np.int64) if float(m) ** (d - 1) < 2.0**62 else None
    try:
        with np.errstate(divide="raise", over="raise", invalid="raise"):
            normals[:count], offsets[:count] = _facet_planes(W[first], inner)
            for _ in range(m - d):
                nearest = int(np.argmin(offsets[:count]))
                reach = W @ normals[nearest]
                farthest = int(np.argmax(reach))
                if reach[farthest] - offsets[nearest] <= tolerance:
                    return float(offsets[nearest])
                if in_polytope[farthest]:  # beyond a facet of its own polytope: roundoff has won
                    return None
                seen = np.nonzero(normals[:count] @ W[farthest] - offsets[:count] > tolerance)[0]
                horizon = _unpaired(vertices[seen][:, ridge_columns].reshape(-1, d - 1), powers)
                added = np.sort(np.hstack([horizon, np.full((len(horizon), 1), farthest)]), axis=1)
                if count + len(added) > capacity:
                    capacity = 2 * (count + len(added))
                    vertices = np.resize(vertices, (capacity, d))
                    normals = np.resize(normals, (capacity, d))
                    offsets = np.concatenate([offsets, np.full(capacity - len(offsets), np.inf)])
                offsets[seen] = np.inf
                span = slice(count, count + len(added))
                vertices[span] = added
                normals[span], offsets[span] = _facet_planes(W[added], inner)
                count += len(added)
                in_polytope[farthest] = True
    except (np.linalg.LinAlgError, FloatingPointError):
        return None
    return None


def _qhull_nearest_facet_offset(W: np.ndarray) -> float | None:
    """The smallest facet-plane offset of qhull's hull of a full-dimensional W, None if qhull fails."""
    hull = _hull(W)
    # Qhull facets: a . x + b <= 0 inside, |a| = 1, so -b is the origin's signed distance inside each plane.
    return None if hull is None else float(np.min(-hull.equations[:, -1]))


def _quality(W: np.ndarray, with_volume: bool, method: str = "expand") -> tuple[float, float]:
    """(signed epsilon, hull volume) of a validated W; the volume is NaN unless ``with_volume``."""
    if method not in EPSILON_METHODS:
        raise InputError(f"method: expected one of {', '.join(EPSILON_METHODS)}, got {method!r}")
    if len(W) == 0:
        return 0.0, 0.0
    if W.shape[1] == 1:
        return float(min(W.max(), -W.min())), float(W.max() - W.min())
    degenerate = None
    hull_volume = float("nan")
    if with_volume:
        degenerate = _is_degenerate(W)
        hull = None if degenerate else _hull(W)
        hull_volume = 0.0 if hull is None else float(hull.volume)
    # Outside: a least-squares problem answers, far cheaper than any facet (most grasps lack closure).
    distance = _distance_to_hull(W)
    if distance is not None and distance > _INSIDE_TOLERANCE * max(float(np.abs(W).max()), 1e-300):
        return -distance, hull_volume
    if degenerate is None:
        degenerate = _is_degenerate(W)
    if degenerate:
        return 0.0, hull_volume
    nearest = None
    if method == "expand" and distance is not None:
        nearest = _nearest_facet_offset(W)
    if nearest is None:
        nearest = _qhull_nearest_facet_offset(W)
        if nearest is None:
            return 0.0, hull_volume
    if distance is None:  # solver failure: the most violated facet plane bounds the distance from below
        return nearest, hull_volume
    return max(nearest, 0.0), hull_volume


def epsilon_from_wrenches(wrenches: ArrayLike, method: str = "expand") -> float:
    """Signed L1 (Ferrari-Canny) quality of a wrench set (m, d): > 0 exactly when the origin is strictly inside.

    Inside: radius of the largest origin-centred ball in the hull. Outside: minus the distance from the
    origin to the hull. Origin in a degenerate (flat) hull, or no wrench: 0.0. Never raises on geometry.
    ``method`` finds the nearest facet: "expand" builds only the facets near the origin, "qhull" the whole
    hull; both are exact (they agree to 1e-12 of the largest coordinate), "expand" is the faster.
    """
    return _quality(_as_wrenches(wrenches), with_volume=False, method=method)[0]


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
    """Both qualities of a wrench set, equal to the two separate calls (the rank test shared)."""
    return _quality(_as_wrenches(wrenches), with_volume=True)


def epsilon(
    points: ArrayLike,
    normals: ArrayLike,
    mu: ArrayLike | float,
    center: ArrayLike,
    torque_scale: float,
    edges: int = 8,
    torsion: ArrayLike | float = 0.0,
) -> float:
    """Signed epsilon quality of a grasp given its contacts (see ``grasp_wrenches``, ``epsilon_from_wrenches``)."""
    return epsilon_from_wrenches(grasp_wrenches(points, normals, mu, center, torque_scale, edges, torsion))


def volume(
    points: ArrayLike,
    normals: ArrayLike,
    mu: ArrayLike | float,
    center: ArrayLike,
    torque_scale: float,
    edges: int = 8,
    torsion: ArrayLike | float = 0.0,
) -> float:
    """Volume of the grasp wrench space of a grasp given its contacts (see ``volume_from_wrenches``)."""
    return volume_from_wrenches(grasp_wrenches(points, normals, mu, center, torque_scale, edges, torsion))


def epsilon_and_volume(
    points: ArrayLike,
    normals: ArrayLike,
    mu: ArrayLike | float,
    center: ArrayLike,
    torque_scale: float,
    edges: int = 8,
    torsion: ArrayLike | float = 0.0,
) -> tuple[float, float]:
    """(signed epsilon, volume) of a grasp (see ``epsilon_and_volume_from_wrenches``)."""
    wrenches = grasp_wrenches(points, normals, mu, center, torque_scale, edges, torsion)
    return epsilon_and_volume_from_wrenches(wrenches)


def cone_distance(wrenches: ArrayLike, wrench: ArrayLike) -> float:
    """Euclidean distance from the unit vector along ``wrench`` to the cone the rows of ``wrenches`` span
    (their non-negative combinations), in [0, 1]: 0 when some contact forces inside the linearised friction
    cones produce that wrench exactly, at some magnitude; the sine of its angle to the cone otherwise (1 when
    no combination has a positive component along it). No rows: 1.

    Where epsilon asks whether the contacts resist every wrench, this asks about one task wrench (Li and
    Sastry, "Task-oriented optimal grasping by multifingered robot hands", IEEE Journal of Robotics and
    Automation 4(1), 1988): the kinematic model asks it of the pure upward force at the centre of mass that
    holds the object's weight. Scaling a coordinate (the torque scale) does not change whether the distance is
    0. Non-negative least squares, about 0.03 ms for a two-pad pinch; 1 if the solver runs out of iterations.
    """
    W = _as_wrenches(wrenches)
    target = np.asarray(wrench, dtype=float)
    if target.shape != (W.shape[1],) or not np.isfinite(target).all() or not np.any(target):
        raise InputError(f"wrench: expected {W.shape[1]} finite numbers, not all 0, got {target.tolist()}")
    if len(W) == 0:
        return 1.0
    try:
        _, residual = nnls(W.T, target / np.linalg.norm(target), maxiter=50 * len(W))
    except RuntimeError:  # out of iterations (not seen in practice): not shown to be reachable
        return 1.0
    return float(min(residual, 1.0))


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
    torsion: ArrayLike | float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Merge near-duplicate contacts (MuJoCo reports several nearly identical ones per pad).

    Contacts closer than ``tol`` (metres) whose normals differ by at most ``max_normal_angle`` (radians)
    are linked; each connected group becomes one contact at its mean point, with its normalised mean
    normal, mean mu and mean torsion. The normal test keeps the two sides of a thin wall apart. Returns
    ``(points (k, 3), normals (k, 3), mu (k,), torsion (k,))`` with groups in order of their first contact.
    """
    points, normals, mu, torsion = _as_contacts(points, normals, mu, torsion)
    if not (np.isfinite(tol) and tol >= 0):
        raise InputError(f"tol: must be a finite distance >= 0, got {tol}")
    if len(points) == 0:
        return points.copy(), normals.copy(), mu.copy(), torsion.copy()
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
    merged_torsion = np.bincount(group, weights=torsion) / counts
    merged_normals /= np.linalg.norm(merged_normals, axis=1, keepdims=True)
    return merged_points / counts[:, None], merged_normals, merged_mu, merged_torsion

"""Near-uniform rotation grids and a local refinement, for estimating the best grasp at a rim point.

The grid is a super-Fibonacci spiral (Alexa, "Super-Fibonacci Spirals: Fast, Low-Discrepancy Sampling
of SO(3)", CVPR 2022): n points on S^3 that, read as rotations, cover SO(3) with no two of them close.
For n = 5000 its measured covering radius is about 13 degrees and its closest pair 8.6 degrees apart,
against the bound of 8.9 degrees that no n-point set can beat.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from quatgrasp.geometry.s3 import canonicalize, quat_multiply, rotate_vectors

#: Alexa's constants: sqrt(2) and the real root of x^4 = x + 4.
_PHI = np.sqrt(2.0)
_PSI = 1.533751168755204288118041


def super_fibonacci_rotations(n: int) -> np.ndarray:
    """n canonical unit quaternions (n, 4), w-first, spread near-uniformly over SO(3)."""
    if n < 1:
        raise ValueError(f"grid size must be at least 1, got {n}")
    s = np.arange(n) + 0.5
    fraction = s / n
    r, big_r = np.sqrt(fraction), np.sqrt(1.0 - fraction)
    alpha, beta = 2.0 * np.pi * s / _PHI, 2.0 * np.pi * s / _PSI
    return canonicalize(np.stack([r * np.sin(alpha), r * np.cos(alpha),
                                  big_r * np.sin(beta), big_r * np.cos(beta)], axis=-1))


def covering_radius_bound(n: int) -> float:
    """The smallest covering radius (radians) any n rotations can have: n balls must fill SO(3).

    A ball of rotation-angle radius r holds the share (r - sin r) / pi of SO(3)'s Haar measure; this
    solves n (r - sin r) / pi = 1 by Newton's method.
    """
    target = min(np.pi, np.pi / n)
    radius = min(np.pi, (6.0 * target) ** (1.0 / 3.0))
    for _ in range(50):
        radius -= (radius - np.sin(radius) - target) / max(1.0 - np.cos(radius), 1e-12)
    return float(radius)


def axis_angle_quaternions(axes: np.ndarray, angle: float) -> np.ndarray:
    """Rotations by `angle` about each unit axis (k, 3), as quaternions (k, 4)."""
    return np.concatenate([np.full((len(axes), 1), np.cos(angle / 2.0)), np.sin(angle / 2.0) * axes], axis=1)


def refine_locally(objective: Callable[[np.ndarray], float], starts: np.ndarray, start_values: np.ndarray,
                   budget: int, radius: float, rng: np.random.Generator) -> tuple[np.ndarray, float, int]:
    """Pattern search on SO(3) around the best starts; returns (best quaternion, best value, evaluations).

    Each round tries the current best rotated by `radius` about six directions (a randomly turned
    +-x, +-y, +-z, so rounds do not repeat one another), moves to any improvement, and halves the radius
    when none helps. The starts share `budget` in turns. The result is never worse than the best start.
    """
    points = np.array(starts, dtype=float, ndmin=2)  # a copy: the caller's starts stay as they were
    values = np.asarray(start_values, dtype=float).copy()
    radii = np.full(len(points), float(radius))
    directions = np.concatenate([np.eye(3), -np.eye(3)])
    used = 0
    while used < budget:
        for index in range(len(points)):
            turn = rng.standard_normal(4)
            turned = rotate_vectors(turn / np.linalg.norm(turn), directions)
            candidates = canonicalize(quat_multiply(points[index], axis_angle_quaternions(turned, radii[index])))
            improved = False
            for candidate in candidates:
                if used >= budget:
                    break
                value = float(objective(candidate))
                used += 1
                if value > values[index]:
                    points[index], values[index], improved = candidate, value, True
            if not improved:
                radii[index] /= 2.0
            if used >= budget:
                break
    best = int(np.argmax(values))
    return points[best], float(values[best]), used


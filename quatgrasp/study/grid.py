"""A local refinement on SO(3) around the best points of a rotation grid, for the best grasp at a rim point.

The grid itself (a super-Fibonacci spiral) and its covering-radius bound are `quatgrasp.geometry.so3`'s.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from quatgrasp.geometry.s3 import canonicalize, quat_multiply, rotate_vectors
from quatgrasp.geometry.so3 import axis_angle_quaternions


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


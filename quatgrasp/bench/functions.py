"""Test functions on SO(3) with known maxima: sums of antipodally symmetric bumps.

f(q) = sum_i h_i exp(kappa_i ((q . mu_i)^2 - 1)): equal for q and -q, a bump of angular width about
sqrt(2 / kappa_i) radians around rotation mu_i. The maxima are found by climbing from every bump centre
(BFGS in the tangent space), so the global maximum f*, and the best other local maximum (which a run must
beat to be in the global basin), are known to ~1e-12.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from scipy.optimize import minimize

from quatgrasp.errors import InputError
from quatgrasp.geometry.s3 import canonicalize, quat_multiply, random_quaternions, rotation_angle

# name -> description; the bump centres (and some heights and widths) are drawn per instance
FUNCTIONS: dict[str, str] = {
    "bumps3": "3 smooth bumps, heights 1 / 0.8 / 0.6, widths kappa 8 / 12 / 5",
    "bumps5": "5 smooth bumps, heights 1 and 0.5-0.85, kappa 4-20",
    "multimodal": "30 narrow bumps (kappa 60), heights 1 and 0.5-0.9: many local maxima",
    "needle": "a needle (height 1, kappa 800, ~3 degrees wide) on a broad decoy (height 0.6, kappa 2)",
}
SMOOTH_FUNCTIONS = ("bumps3", "bumps5")
SAME_MAXIMUM_ANGLE = 1e-3  # radians: two climbs ending closer than this found the same maximum


def _exp_map(v: np.ndarray) -> np.ndarray:
    """Tangent vector v (rotation vector, radians) -> unit quaternion exp(v / 2)."""
    angle = np.linalg.norm(v)
    if angle < 1e-12:
        return np.array([1.0, 0.5 * v[0], 0.5 * v[1], 0.5 * v[2]]) / np.sqrt(1.0 + 0.25 * angle**2)
    return np.concatenate([[np.cos(0.5 * angle)], np.sin(0.5 * angle) * v / angle])


@dataclass(frozen=True, eq=False)
class BumpFunction:
    """A sum of bumps h exp(kappa ((q . mu)^2 - 1)) on SO(3); call it with a unit quaternion (4,)."""

    name: str
    centres: np.ndarray
    kappas: np.ndarray
    heights: np.ndarray

    def __call__(self, q: np.ndarray) -> float:
        return float(self.heights @ np.exp(self.kappas * (np.square(self.centres @ q) - 1.0)))

    def values(self, q: np.ndarray) -> np.ndarray:
        """f at many rotations (..., 4) at once."""
        return np.exp(self.kappas * (np.square(np.asarray(q) @ self.centres.T) - 1.0)) @ self.heights

    @cached_property
    def local_maxima(self) -> tuple[np.ndarray, np.ndarray]:
        """Distinct local maxima (values descending, rotations): BFGS climbs from every bump centre."""
        values, points = [], []
        for centre in self.centres:
            result = minimize(
                lambda v, c=centre: -self(quat_multiply(c, _exp_map(v))), np.zeros(3), method="BFGS",
                options={"gtol": 1e-12, "xrtol": 1e-14},
            )
            climbed = canonicalize(quat_multiply(centre, _exp_map(result.x)))
            q = climbed if self(climbed) >= self(centre) else canonicalize(centre)
            value = self(q)
            if all(rotation_angle(q, p) > SAME_MAXIMUM_ANGLE for p in points):
                values.append(value)
                points.append(q)
        order = np.argsort(values)[::-1]
        return np.asarray(values)[order], np.asarray(points)[order]

    @property
    def maximum(self) -> float:
        """f*, the global maximum."""
        return float(self.local_maxima[0][0])

    @property
    def maximizer(self) -> np.ndarray:
        """The rotation where f* is attained (canonical quaternion)."""
        return self.local_maxima[1][0]

    @property
    def basin_threshold(self) -> float:
        """The best other local maximum: a value above it lies in the global maximum's basin."""
        values = self.local_maxima[0]
        return float(values[1]) if len(values) > 1 else -np.inf


@lru_cache(maxsize=64)
def make_function(name: str, instance: int = 0) -> BumpFunction:
    """Instance `instance` of the test function `name` (bump centres and heights drawn from it)."""
    if name not in FUNCTIONS:
        raise InputError(f"function: unknown test function '{name}' (expected one of {', '.join(FUNCTIONS)})")
    rng = np.random.default_rng([sum(map(ord, name)), instance])  # stable across processes and runs
    if name == "bumps3":
        kappas, heights = np.array([8.0, 12.0, 5.0]), np.array([1.0, 0.8, 0.6])
    elif name == "bumps5":
        kappas = rng.uniform(4.0, 20.0, 5)
        heights = np.concatenate([[1.0], rng.uniform(0.5, 0.85, 4)])
    elif name == "multimodal":
        kappas = np.full(30, 60.0)
        heights = np.concatenate([[1.0], rng.uniform(0.5, 0.9, 29)])
    else:
        kappas, heights = np.array([800.0, 2.0]), np.array([1.0, 0.6])
    centres = random_quaternions(len(kappas), rng)
    return BumpFunction(name, centres, kappas, heights)

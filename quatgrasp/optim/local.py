"""Trust regions on SO(3) for BaMSOO: local refinement interleaved with the global tree.

A region is a ball of rotations q0 exp(r), |r| <= L (r a rotation vector in the tangent space at its centre
q0, L an angle). Each local step draws `CANDIDATES` rotations uniformly in the ball and proposes the one of
highest GP upper confidence bound. The region follows TuRBO (Eriksson et al., NeurIPS 2019): its centre moves
to every improvement on its best value; `SUCCESSES` improvements in a row double L (up to `GROWTH` times
the initial length), `FAILURES` steps in a row without one halve it. When L falls below the initial length
/ `SHRINKAGE`, the region is spent: the next one starts at the best rotation the GP holds that is at least
`SEPARATION_DEG` from every spent centre, so that successive regions refine disjoint windows (the distance
was the answer stage's candidate separation when this option was measured; that default is now 10).
"""

from __future__ import annotations

import numpy as np

from quatgrasp.geometry.s3 import quat_multiply, rotation_angle
from quatgrasp.geometry.so3 import rotation_vector_quaternions

CANDIDATES = 64
SUCCESSES, FAILURES = 3, 4
GROWTH, SHRINKAGE = 4.0, 32.0
SEPARATION_DEG = 15.0


class TrustRegions:
    """The current region's centre, length and counters, and the centres of the spent regions (chart frame)."""

    def __init__(self, length_deg: float, seed: int) -> None:
        self.initial = np.deg2rad(length_deg)
        self.length = self.initial
        self.rng = np.random.default_rng(seed)
        self.centre: np.ndarray | None = None
        self.best = -np.inf
        self.successes = self.failures = 0
        self.spent: list[np.ndarray] = []
        self._points: list[np.ndarray] = []  # every value seen, to restart from
        self._values: list[float] = []

    def observe(self, point: np.ndarray, value: float) -> None:
        """A value of f anywhere (tree or local): remembered for restarts; a new centre if it beats the
        region's best and lies inside it (or no region has started)."""
        self._points.append(np.asarray(point, dtype=float))
        self._values.append(value)
        if self.centre is None:
            self._restart()
        elif value > self.best and rotation_angle(point, self.centre) <= self.length:
            self.centre, self.best = np.asarray(point, dtype=float), value

    def candidates(self) -> np.ndarray:
        """`CANDIDATES` chart quaternions uniform in the current ball (the region must have started)."""
        directions = self.rng.normal(size=(CANDIDATES, 3))
        directions /= np.linalg.norm(directions, axis=1, keepdims=True)
        radii = self.length * self.rng.uniform(size=(CANDIDATES, 1)) ** (1.0 / 3.0)
        return quat_multiply(self.centre[None, :], rotation_vector_quaternions(directions * radii))

    def told(self, value: float, improved: bool) -> None:
        """Count a local step's outcome (`improved`: it beat the region's best), then grow, shrink or restart."""
        if improved:
            self.successes, self.failures = self.successes + 1, 0
        else:
            self.successes, self.failures = 0, self.failures + 1
        if self.successes >= SUCCESSES:
            self.length, self.successes = min(2.0 * self.length, GROWTH * self.initial), 0
        elif self.failures >= FAILURES:
            self.length, self.failures = self.length / 2.0, 0
            if self.length < self.initial / SHRINKAGE:
                self.spent.append(self.centre)
                self._restart()

    def _restart(self) -> None:
        """A fresh region at the best value seen away from every spent centre (the best one if none is)."""
        order = sorted(range(len(self._values)), key=lambda i: (-self._values[i], i))
        separation = np.deg2rad(SEPARATION_DEG)
        start = next((i for i in order if all(rotation_angle(self._points[i], c) >= separation for c in self.spent)),
                     order[0])
        self.centre, self.best = self._points[start], self._values[start]
        self.length, self.successes, self.failures = self.initial, 0, 0

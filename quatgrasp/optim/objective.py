"""The objective as every optimiser sees it: budget, de-duplication, seeded rotation, history, callback.

All methods call f through `Objective`, so the guarantees of `maximize` hold for each of them: f is called
at most `budget` times, never twice on the same rotation (q and -q included), and every real evaluation is
recorded and reported to the callback in order.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from quatgrasp.errors import InputError
from quatgrasp.geometry.cells import Cell
from quatgrasp.geometry.s3 import canonicalize, quat_multiply, random_quaternions
from quatgrasp.optim.result import Evaluation

# Two rotations closer than this (|q1 - s q2|, about half the angle in radians) count as the same one.
SAME_ROTATION_TOLERANCE = 1e-9


class BudgetExhausted(Exception):
    """Raised by `Objective.__call__` when asked for a new evaluation after the budget is spent."""


def seed_rotation(seed: int) -> np.ndarray:
    """The global rotation applied to the partition for `seed`: the identity for 0, else uniform random."""
    if seed == 0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return random_quaternions(1, np.random.default_rng(seed))[0]


class Objective:
    """Budgeted, de-duplicating wrapper of f(q) on chart quaternions rotated by the seed's rotation."""

    def __init__(
        self,
        f: Callable[[np.ndarray], float],
        budget: int,
        rotation: np.ndarray,
        callback: Callable[[Evaluation], None] | None = None,
    ) -> None:
        self.f = f
        self.budget = budget
        self.rotation = np.asarray(rotation, dtype=float)
        # rotation * q as a matrix product: column j is rotation * e_j
        self._left_multiply = quat_multiply(self.rotation, np.eye(4)).T
        self.callback = callback
        self.history: list[Evaluation] = []
        self._seen = np.empty((max(budget, 1), 4))
        self.best_value = -np.inf

    @property
    def count(self) -> int:
        """Real evaluations so far."""
        return len(self.history)

    @property
    def exhausted(self) -> bool:
        """True once `budget` real evaluations have been made."""
        return self.count >= self.budget

    def world(self, chart_quaternion: np.ndarray) -> np.ndarray:
        """The canonical rotation that f sees for a quaternion of the (unrotated) chart."""
        return canonicalize(self._left_multiply @ chart_quaternion)

    def world_many(self, chart_quaternions: np.ndarray) -> np.ndarray:
        """`world` for a stack of chart quaternions (m, 4)."""
        return canonicalize(chart_quaternions @ self._left_multiply.T)

    def lookup_many(self, world_quaternions: np.ndarray) -> list[float | None]:
        """`lookup` for a stack of canonical rotations (m, 4), with one matrix product."""
        if not self.history:
            return [None] * len(world_quaternions)
        seen = self._seen[: self.count]
        closeness = seen @ world_quaternions.T
        nearest = np.argmax(np.abs(closeness), axis=0)
        signs = np.where(closeness[nearest, np.arange(len(nearest))] < 0.0, -1.0, 1.0)
        distances = np.linalg.norm(seen[nearest] - signs[:, None] * world_quaternions, axis=1)
        return [self.history[i].value if d < SAME_ROTATION_TOLERANCE else None
                for i, d in zip(nearest.tolist(), distances.tolist())]

    def lookup(self, world_quaternion: np.ndarray) -> float | None:
        """The value of an already evaluated rotation (q or -q), or None."""
        if not self.history:
            return None
        closeness = self._seen[: self.count] @ world_quaternion
        index = int(np.argmax(np.abs(closeness)))
        sign = 1.0 if closeness[index] >= 0 else -1.0
        distance = np.linalg.norm(self._seen[index] - sign * world_quaternion)
        return self.history[index].value if distance < SAME_ROTATION_TOLERANCE else None

    def __call__(self, chart_quaternion: np.ndarray, cell: Cell | None = None) -> tuple[float, bool]:
        """f at the rotated point: (value, True) for a new real evaluation, (value, False) for a repeat."""
        q = self.world(chart_quaternion)
        known = self.lookup(q)
        if known is not None:
            return known, False
        return self.evaluate_new(q, cell), True

    def evaluate_new(self, q: np.ndarray, cell: Cell | None = None) -> float:
        """f at the canonical rotation q, known not to be evaluated yet: record it and report it."""
        if self.exhausted:
            raise BudgetExhausted
        value = float(self.f(q.copy()))
        if not np.isfinite(value):
            raise InputError(f"objective: f returned a non-finite value ({value}) at quaternion {q.tolist()}")
        self._seen[self.count] = q
        evaluation = Evaluation(self.count + 1, q, value, cell)
        self.history.append(evaluation)
        self.best_value = max(self.best_value, value)
        if self.callback is not None:
            self.callback(evaluation)
        return value

    def best(self) -> Evaluation:
        """The best real evaluation so far (the first one on ties)."""
        return max(self.history, key=lambda e: e.value)

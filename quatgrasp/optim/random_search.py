"""Uniform random search on SO(3): the baseline every method must beat."""

from __future__ import annotations

import numpy as np

from quatgrasp.geometry.s3 import random_quaternions
from quatgrasp.optim.objective import Objective


def run_random(objective: Objective, seed: int = 0) -> None:
    """Evaluate `budget` uniformly random rotations (Haar measure), drawn from the seed's generator."""
    rng = np.random.default_rng(seed)
    while not objective.exhausted:
        for q in random_quaternions(objective.budget - objective.count, rng):
            objective(q)

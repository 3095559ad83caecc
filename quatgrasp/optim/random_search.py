"""Uniform random search on SO(3): the baseline every method must beat. A batch is the next draws."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from quatgrasp.geometry.s3 import random_quaternions
from quatgrasp.optim.registry import SpaceOptions, register
from quatgrasp.optim.state import SearchState
from quatgrasp.optim.tree import Expansion


@dataclass(frozen=True)
class RandomOptions(SpaceOptions):
    """`domain` is accepted and changes nothing: the draws are uniform over rotations either way."""


@register("random", RandomOptions, max_budget=200_000, batch="the next uniform draws")
def random_search(state: SearchState, options: RandomOptions, seed: int) -> Expansion:
    """Uniformly random rotations (Haar measure) from the seed's generator until the budget is spent."""
    rng = np.random.default_rng(seed)
    while not state.exhausted:
        for q in random_quaternions(state.budget - state.evaluations - len(state.pending), rng):
            if state.exhausted:
                break
            state.request(state.world(q))  # the seed rotation too, as for every method of the chart
            if state.full:
                yield
    if state.pending:
        yield

"""BaMSOO (Wang, Shakibi, Jin, de Freitas, AISTATS 2014): SOO that skips cells a GP says cannot win.

Each new child gets N += 1 (N counts every node value assigned). If its UCB mu + B_N sigma reaches the best
real value f+, f is evaluated there and the GP updated; otherwise the child keeps its LCB mu - B_N sigma as
a value without an evaluation. B_N = sqrt(2 log(pi^2 N^2 / (6 eta))). The middle child of a 3-way split
inherits a real parent value (never an LCB as if it were real); a child whose rotation was already
evaluated (antipodes in the s3 domain) takes that value. If `max_nodes_per_evaluation` nodes pass without
a real evaluation, the next expansion evaluates its best-UCB child, so the tree cannot grow without
evaluating. The GP prediction is vectorised over all children of a split (and redone after an evaluation).
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from quatgrasp.errors import InputError
from quatgrasp.geometry.cells import center_child_index
from quatgrasp.optim.gp import GaussianProcess
from quatgrasp.optim.objective import Objective
from quatgrasp.optim.tree import Node, check_split, optimistic_search


def confidence_width(nodes: int, eta: float) -> float:
    """B_N = sqrt(2 log(pi^2 N^2 / (6 eta))) for N assigned nodes."""
    return math.sqrt(2.0 * math.log(math.pi**2 * nodes**2 / (6.0 * eta)))


def run_bamsoo(
    objective: Objective,
    domain: str = "so3",
    split: str = "longest",
    kernel: str = "quaternion",
    eta: float = 0.05,
    h_max: str | int = "sqrt",
    kappa: float = 10.0,
    jitter: float = 1e-9,
    max_nodes_per_evaluation: int = 200,
) -> None:
    """BaMSOO on the chart partition with a GP on `kernel`; stops when the objective's budget is spent."""
    check_split(split)
    if not (isinstance(eta, (int, float)) and not isinstance(eta, bool) and 0 < eta < 1):
        raise InputError(f"eta: must be a number in (0, 1), got {eta!r}")
    if not (isinstance(max_nodes_per_evaluation, int) and max_nodes_per_evaluation > 0):
        raise InputError(f"max_nodes_per_evaluation: expected a positive integer, got {max_nodes_per_evaluation!r}")
    gp = GaussianProcess(kernel, kappa=kappa, jitter=jitter, capacity=objective.budget)
    center = center_child_index(split)
    counts = {"nodes": 1, "since_evaluation": 0}  # the root is node 1

    def expand(parent: Node) -> Iterator[Node]:
        cells = parent.cell.split(split)
        chart = np.stack([cell.quaternion for cell in cells])
        world = objective.world_many(chart)
        inherited = center if center is not None and parent.real else None
        known = objective.lookup_many(world)
        force = counts["since_evaluation"] >= max_nodes_per_evaluation
        mean, std = {}, {}
        for index, cell in enumerate(cells):
            counts["nodes"] += 1
            counts["since_evaluation"] += 1
            if index == inherited:
                yield Node(cell, parent.value, True)
                continue
            if known[index] is not None:
                yield Node(cell, known[index], True)
                continue
            remaining = [i for i in range(index, len(cells)) if i != inherited and known[i] is None]
            if index not in mean:
                predicted_mean, predicted_std = gp.predict(chart[remaining])
                mean, std = dict(zip(remaining, predicted_mean)), dict(zip(remaining, predicted_std))
            width = confidence_width(counts["nodes"], eta)
            forced = force and index == max(remaining, key=lambda i: mean[i] + width * std[i])
            if forced or mean[index] + width * std[index] >= objective.best_value:
                value = objective.evaluate_new(world[index], cell)
                gp.add(chart[index], value)
                counts["since_evaluation"] = 0
                force = False
                mean, std = {}, {}
                # a later sibling may be this rotation's antipode (the s3 domain's first split)
                known[index + 1:] = objective.lookup_many(world[index + 1:])
                yield Node(cell, value, True)
            else:
                yield Node(cell, mean[index] - width * std[index], False)

    optimistic_search(objective, domain, h_max, expand)

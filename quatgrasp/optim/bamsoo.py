"""BaMSOO (Wang, Shakibi, Jin, de Freitas, AISTATS 2014): SOO that skips cells a GP says cannot win.

Each new child gets N += 1 (N counts every node value assigned). If its UCB mu + B_N sigma reaches the best
real value f+, f is evaluated there and the GP updated; otherwise the child keeps its LCB mu - B_N sigma as
a value without an evaluation. B_N = sqrt(2 log(pi^2 N^2 / (6 eta))). The middle child of a 3-way split
inherits a real parent value (never an LCB as if it were real). If `max_nodes_per_evaluation` nodes pass
without a real evaluation, the next expansion evaluates its best-UCB child, so the tree cannot grow
without evaluating.
"""

from __future__ import annotations

import math
from collections.abc import Iterator

import numpy as np

from quatgrasp.errors import InputError
from quatgrasp.geometry.cells import Cell, center_child_index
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
    if not 0 < eta < 1:
        raise InputError(f"eta: must be in (0, 1), got {eta}")
    if not (isinstance(max_nodes_per_evaluation, int) and max_nodes_per_evaluation > 0):
        raise InputError(f"max_nodes_per_evaluation: expected a positive integer, got {max_nodes_per_evaluation!r}")
    gp = GaussianProcess(kernel, kappa=kappa, jitter=jitter, capacity=max(objective.budget, 1))
    center = center_child_index(split)
    state = {"nodes": 1, "since_evaluation": 0}

    def evaluate(cell: Cell) -> float:
        value, new = objective(cell.quaternion, cell)
        if new:
            gp.add(cell.quaternion, value)
            state["since_evaluation"] = 0
        return value

    def expand(parent: Node) -> Iterator[Node]:
        cells = parent.cell.split(split)
        inherited = {center} if center is not None and parent.real else set()
        pending = [i for i in range(len(cells)) if i not in inherited]
        force = state["since_evaluation"] >= max_nodes_per_evaluation
        predictions: dict[int, tuple[float, float]] = {}
        for index, cell in enumerate(cells):
            state["nodes"] += 1
            state["since_evaluation"] += 1
            if index in inherited:
                yield Node(cell, parent.value, True)
                continue
            known = objective.lookup(objective.world(cell.quaternion))
            if known is not None:
                yield Node(cell, known, True)
                continue
            if index not in predictions:
                rest = [i for i in pending if i >= index]
                mean, std = gp.predict(np.stack([cells[i].quaternion for i in rest]))
                predictions = {i: (m, s) for i, m, s in zip(rest, mean, std)}
            mean_i, std_i = predictions[index]
            width = confidence_width(state["nodes"], eta)
            best_real = objective.best_value
            forced = force and index == max(
                (i for i in pending if i >= index), key=lambda i: predictions[i][0] + width * predictions[i][1]
            )
            if forced or mean_i + width * std_i >= best_real:
                value = evaluate(cell)
                force = False
                predictions = {}
                yield Node(cell, value, True)
            else:
                yield Node(cell, mean_i - width * std_i, False)

    optimistic_search(objective, domain, h_max, expand)

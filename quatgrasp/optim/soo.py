"""SOO (Munos 2011): the optimistic tree search with every new cell centre evaluated, no model."""

from __future__ import annotations

from collections.abc import Iterator

from quatgrasp.geometry.cells import center_child_index
from quatgrasp.optim.objective import Objective
from quatgrasp.optim.tree import Node, check_split, optimistic_search


def run_soo(objective: Objective, domain: str = "so3", split: str = "longest", h_max: str | int = "sqrt") -> None:
    """SOO on the chart partition; the middle child of a 3-way split inherits its parent's value."""
    check_split(split)
    center = center_child_index(split)

    def expand(parent: Node) -> Iterator[Node]:
        for index, cell in enumerate(parent.cell.split(split)):
            if index == center:
                yield Node(cell, parent.value, True)
            else:
                value, _ = objective(cell.quaternion, cell)
                yield Node(cell, value, True)

    optimistic_search(objective, domain, h_max, expand)

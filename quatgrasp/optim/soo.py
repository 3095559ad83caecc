"""SOO (Munos 2011): the optimistic tree search with every new cell centre evaluated, no model.

A batch is the new cell centres of one or more sweeps' expansions.
"""

from __future__ import annotations

from dataclasses import dataclass

from quatgrasp.geometry.cells import center_child_index
from quatgrasp.optim.registry import SpaceOptions, register
from quatgrasp.optim.state import SearchState
from quatgrasp.optim.tree import Expansion, Node, PartitionTree, check_tree_options, optimistic_search


@dataclass(frozen=True)
class SooOptions(SpaceOptions):
    """The partition: `split` (`longest`: 3 along the longest arc, or `octree`) and the depth limit `h_max`."""

    split: str = "longest"
    h_max: str | int = "sqrt"

    def __post_init__(self) -> None:
        super().__post_init__()
        check_tree_options(self.split, self.h_max)


@register("soo", SooOptions, max_budget=200_000, batch="the new cell centres of one or more sweeps")
def soo_search(state: SearchState, options: SooOptions, seed: int) -> Expansion:
    """SOO on the chart partition; the middle child of a 3-way split inherits its parent's value."""
    center = center_child_index(options.split)

    def expand(tree: PartitionTree, parent: Node) -> Expansion:
        for index, cell in enumerate(parent.cell.split(options.split)):
            if index == center:
                tree.push(Node(cell, parent.value, True))
                continue
            ticket = state.request(state.world(cell.quaternion), cell)
            ticket.then(lambda value, cell=cell: tree.push(Node(cell, value, True)))
            if state.full:
                yield

    yield from optimistic_search(state, options.domain, options.h_max, expand)

"""The partition tree and the optimistic sweep shared by SOO and BaMSOO.

Leaves are kept in one heap per depth, keyed by value: a sweep only ever expands the best leaf of a depth,
and a leaf's value never changes, so the heap top is always the leaf to look at. The partition lives in the
chart's own frame; `SearchState.world` rotates each point by the seed's global rotation before f sees it.

Batches: a child whose value is pending joins the tree when its batch is told. Until then the sweeps go on
without it, so one batch holds the evaluations of one or more sweeps; with a batch of one every value is
known before the next decision, which is the sequential algorithm exactly.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Generator
from dataclasses import dataclass

from quatgrasp.geometry.cells import SPLITS, Cell, root_cell
from quatgrasp.optim.registry import BadOption
from quatgrasp.optim.state import BudgetExhausted, SearchState

Expansion = Generator[None, None, None]


@dataclass(eq=False)
class Node:
    """A leaf: its cell and value g; `real` is True when g is f itself (evaluated or inherited from f)."""

    cell: Cell
    value: float
    real: bool


def depth_limit(h_max: str | int) -> Callable[[int], int]:
    """h_max(n) after n expansions: `"sqrt"` (the usual n^0.5) or a fixed positive integer."""
    if h_max == "sqrt":
        return lambda n: math.isqrt(n)
    return lambda n: h_max  # type: ignore[return-value]


def check_tree_options(split: str, h_max: str | int) -> None:
    """BadOption naming `split` or `h_max` if either is not a known value."""
    if split not in SPLITS:
        raise BadOption("split", f"unknown split '{split}' (expected one of {', '.join(SPLITS)})")
    if not (h_max == "sqrt" or (isinstance(h_max, int) and not isinstance(h_max, bool) and h_max > 0)):
        raise BadOption("h_max", f"expected 'sqrt' or a positive integer, got {h_max!r}")


class PartitionTree:
    """Leaves grouped by depth in max-heaps (ties: the older leaf first, so the search is deterministic)."""

    def __init__(self) -> None:
        self._heaps: list[list[tuple[float, int, Node]]] = []
        self._order = 0
        self.node_count = 0
        self.leaf_count = 0

    def push(self, node: Node) -> None:
        """Add a leaf."""
        depth = node.cell.depth
        while len(self._heaps) <= depth:
            self._heaps.append([])
        heapq.heappush(self._heaps[depth], (-node.value, self._order, node))
        self._order += 1
        self.node_count += 1
        self.leaf_count += 1

    @property
    def depth(self) -> int:
        """The deepest level that has ever held a node."""
        return len(self._heaps) - 1

    def shallowest_leaf_depth(self) -> int:
        """The depth of the shallowest leaf (the tree must have one)."""
        return next(h for h, heap in enumerate(self._heaps) if heap)

    def best(self, depth: int) -> Node | None:
        """The leaf of best value at `depth`, or None."""
        heap = self._heaps[depth]
        return heap[0][2] if heap else None

    def pop(self, depth: int) -> Node:
        """Remove and return the best leaf at `depth` (it is being expanded)."""
        self.leaf_count -= 1
        return heapq.heappop(self._heaps[depth])[2]


def optimistic_search(state: SearchState, domain: str, h_max: str | int,
                      expand: Callable[[PartitionTree, Node], Expansion],
                      learn: Callable[[Cell, float, bool], None] | None = None) -> Expansion:
    """SOO-style sweeps until the budget is spent; `expand(tree, parent)` pushes the valued children, and
    `learn(cell, value, screened)` is told the root's value and whether the screen gave it (a model learns the
    children's in `expand`).

    Per sweep, from depth 0 to min(depth(T), h_max(n)), the best leaf of each depth is expanded if it beats
    every leaf expanded before it in this sweep. h_max(n) is never below the shallowest leaf's depth, so a
    sweep always expands at least one leaf (a slowly growing h_max can otherwise spin forever). When every
    leaf waits for a pending value, the batch is handed out early.
    """
    limit = depth_limit(h_max)
    tree = PartitionTree()
    root = root_cell(domain)
    try:
        ticket = state.request(state.world(root.quaternion), root)

        def arrived(value: float) -> None:
            if learn is not None:
                learn(root, value, ticket.screened)
            tree.push(Node(root, value, True))

        ticket.then(arrived)
        expansions = 0
        while not state.exhausted:
            if state.full or tree.leaf_count == 0:
                yield
                continue
            best_so_far = -math.inf
            deepest = min(tree.depth, max(limit(expansions), tree.shallowest_leaf_depth()))
            for depth in range(deepest + 1):
                leaf = tree.best(depth)
                if leaf is None or leaf.value <= best_so_far:
                    continue
                tree.pop(depth)
                yield from expand(tree, leaf)
                best_so_far = leaf.value
                expansions += 1
                if state.exhausted:
                    break
    except BudgetExhausted:
        pass
    if state.pending:
        yield

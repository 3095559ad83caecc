"""BaMSOO (Wang, Shakibi, Jin, de Freitas, AISTATS 2014): SOO that skips cells a GP says cannot win.

Each new child gets N += 1 (N counts every node value assigned). If its UCB mu + B_N sigma reaches the best
real value f+, f is evaluated there and the GP updated; otherwise the child keeps its LCB mu - B_N sigma as
a value without an evaluation. B_N = sqrt(2 log(pi^2 N^2 / (6 eta))). The middle child of a 3-way split
inherits a real parent value (never an LCB as if it were real); a child whose rotation already has a value
(antipodes in the s3 domain) takes that value. If `max_nodes_per_evaluation` nodes pass without a real
evaluation, the next expansion evaluates its best-UCB child, so the tree cannot grow without evaluating.
A screened rotation's value (the screen's, given free of the budget) enters the tree and f+ but not the GP
(from results version 4): on a pan most rotations collide, and their values would make the GP's cost, cubic
in what it holds, dwarf the simulations while telling the UCB test nothing a free screen would not.
The GP prediction covers the remaining children of a split at once (each child's triangular solve done when
the child is first looked at), and is redone after each value arrives.

A batch is the children that pass the UCB test in one or more sweeps, decided with the GP and f+ as they
were before the batch; each child's value enters the GP when the batch is told.

Beyond the paper (its configuration is `warp: none` with an empty `kappa_grid`): `warp: rank` runs the GP
on the normal scores of the values' ranks, so that the UCB test compares in those units (f+ mapped there,
an LCB mapped back to f for the tree), and a non-empty `kappa_grid` re-chooses the kernel's kappa by
marginal likelihood whenever the GP holds another `refit_every` points (see `quatgrasp.optim.gp`), and
`local_every` > 0 interleaves one local step of a trust region on SO(3) after every `local_every` tree
evaluations (see `quatgrasp.optim.local`), and `explore_every` > 0 one uniformly random rotation after
every `explore_every` (a floor of exploration, as random interleaving in SMAC); a local or random value
enters the GP and f+, never the tree.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from quatgrasp.geometry.cells import center_child_index
from quatgrasp.geometry.s3 import random_quaternions
from quatgrasp.optim.gp import KERNELS, WARPS, GaussianProcess
from quatgrasp.optim.local import TrustRegions
from quatgrasp.optim.registry import BadOption, SpaceOptions, is_number, is_positive_int, register
from quatgrasp.optim.state import SearchState
from quatgrasp.optim.tree import Expansion, Node, PartitionTree, check_tree_options, optimistic_search


#: The GP's buffers start at most this large and double as values arrive (its factor is capacity^2 floats,
#: so a budget of 20,000 would otherwise reserve 3.2 GB per kappa up front).
GP_INITIAL_CAPACITY = 1024
#: The random stream of `explore_every`'s rotations, beside the seed (so they differ from the partition's).
EXPLORE_STREAM = 7


_PI_SQUARED = math.pi**2


def confidence_width(nodes: int, eta: float) -> float:
    """B_N = sqrt(2 log(pi^2 N^2 / (6 eta))) for N assigned nodes."""
    return math.sqrt(2.0 * math.log(_PI_SQUARED * nodes**2 / (6.0 * eta)))


@dataclass(frozen=True)
class BamsooOptions(SpaceOptions):
    """The partition (`split`, `h_max`), the GP (`kernel`, `kappa`, `jitter`, `warp`, and `kappa_grid` with
    `refit_every` for a length chosen by marginal likelihood), the confidence `eta`, the guard against
    trees that grow without evaluating, the trust regions (`local_every`, 0 for none, and their initial
    `local_length_deg`) and the random rotations interleaved with the tree (`explore_every`, 0 for none)."""

    split: str = "longest"
    kernel: str = "quaternion"
    eta: float = 0.05
    h_max: str | int = "sqrt"
    kappa: float = 10.0
    jitter: float = 1e-9
    max_nodes_per_evaluation: int = 200
    warp: str = "none"
    kappa_grid: tuple[float, ...] = ()
    refit_every: int = 25
    local_every: int = 0
    local_length_deg: float = 8.0
    explore_every: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_tree_options(self.split, self.h_max)
        if self.kernel not in KERNELS:
            raise BadOption("kernel", f"unknown kernel '{self.kernel}' (expected one of {', '.join(KERNELS)})")
        if not (is_number(self.eta) and 0 < self.eta < 1):
            raise BadOption("eta", f"must be a number in (0, 1), got {self.eta!r}")
        if not (is_number(self.kappa) and self.kappa > 0):
            raise BadOption("kappa", f"must be a positive number, got {self.kappa!r}")
        if not (is_number(self.jitter) and 0 < self.jitter < 1):
            raise BadOption("jitter", f"must be a number in (0, 1), got {self.jitter!r}")
        if not is_positive_int(self.max_nodes_per_evaluation):
            raise BadOption("max_nodes_per_evaluation", f"expected a positive integer, "
                             f"got {self.max_nodes_per_evaluation!r}")
        if self.warp not in WARPS:
            raise BadOption("warp", f"unknown warp {self.warp!r} (expected one of {', '.join(WARPS)})")
        grid = self.kappa_grid
        if not (isinstance(grid, (list, tuple)) and all(is_number(k) and k > 0 for k in grid)):
            raise BadOption("kappa_grid", f"expected a list of positive numbers, got {grid!r}")
        object.__setattr__(self, "kappa_grid", tuple(float(k) for k in grid))  # a YAML list, hashable
        if not is_positive_int(self.refit_every):
            raise BadOption("refit_every", f"expected a positive integer, got {self.refit_every!r}")
        if not (self.local_every == 0 or is_positive_int(self.local_every)):
            raise BadOption("local_every", f"expected 0 (no trust regions) or a positive integer, "
                             f"got {self.local_every!r}")
        if not (self.explore_every == 0 or is_positive_int(self.explore_every)):
            raise BadOption("explore_every", f"expected 0 (no random rotations) or a positive integer, "
                             f"got {self.explore_every!r}")
        if not (is_number(self.local_length_deg) and 0 < self.local_length_deg <= 90):
            raise BadOption("local_length_deg", f"must be a number in (0, 90], got {self.local_length_deg!r}")


@register("bamsoo", BamsooOptions, max_budget=20_000,
          batch="the children that pass the UCB test in one or more sweeps, decided before the batch")
def bamsoo_search(state: SearchState, options: BamsooOptions, seed: int) -> Expansion:
    """BaMSOO on the chart partition with a GP on `kernel`; ends when the budget is spent."""
    gp = GaussianProcess(options.kernel, kappa=options.kappa, jitter=options.jitter, capacity=min(state.budget, GP_INITIAL_CAPACITY),
                         warp=options.warp, kappa_grid=options.kappa_grid)
    center = center_child_index(options.split)
    counts = {"nodes": 1, "since_evaluation": 0, "tree": 0}  # the root is node 1; tree: evaluations asked
    regions = TrustRegions(options.local_length_deg, seed) if options.local_every else None
    explorer = np.random.default_rng([seed, EXPLORE_STREAM]) if options.explore_every else None

    def learn(point: np.ndarray, value: float) -> None:
        gp.add(point, value)
        if options.kappa_grid and gp.size % options.refit_every == 0:
            gp.select_kappa()
        if regions is not None:
            regions.observe(point, value)

    def off_tree(point: np.ndarray, arrived) -> Expansion:
        """Request chart rotation `point` outside the tree (nothing if it already has a value); `arrived`
        gets its value."""
        world = state.world(point)
        if state.lookup_many(world[None, :])[0] is not None:
            return
        state.request(world, None).then(arrived)
        if state.full:
            yield

    def local_step() -> Expansion:
        """Propose the best-UCB rotation of the current trust region."""
        candidates = regions.candidates()
        candidate_mean, candidate_std = gp.predict(candidates)
        width = confidence_width(counts["nodes"], options.eta)
        point = candidates[int(np.argmax(candidate_mean + width * candidate_std))]

        def arrived(value: float) -> None:
            improved = value > regions.best
            learn(point, value)
            regions.told(value, improved)

        yield from off_tree(point, arrived)

    def explore_step() -> Expansion:
        """Propose one uniformly random rotation."""
        point = random_quaternions(1, explorer)[0]
        yield from off_tree(point, lambda value: learn(point, value))

    def expand(tree: PartitionTree, parent: Node) -> Expansion:
        cells, chart = parent.cell.children(options.split)
        world = state.world_many(chart)
        inherited = center if center is not None and parent.real else None
        known = state.lookup_many(world)
        force = counts["since_evaluation"] >= options.max_nodes_per_evaluation
        features = None  # the GP's inputs at the children, once per split
        prediction = None  # at the children of `slots` (child -> input), while the GP stays as it was
        slots: dict[int, int] = {}

        def ucb(i: int, width: float) -> float:
            mean, std = prediction.at(slots[i])
            return mean + width * std

        for index, cell in enumerate(cells):
            counts["nodes"] += 1
            counts["since_evaluation"] += 1
            if index == inherited:
                tree.push(Node(cell, parent.value, True))
                continue
            if known[index] is not None:
                known[index].then(lambda value, cell=cell: tree.push(Node(cell, value, True)))
                continue
            remaining = [i for i in range(index, len(cells)) if i != inherited and known[i] is None]
            if prediction is None or any(i not in slots for i in remaining):  # (a sibling may turn up unknown)
                if features is None:
                    features = gp.features(chart)
                prediction = gp.prediction(features[remaining])
                slots = {i: slot for slot, i in enumerate(remaining)}
                best = gp.model_value(state.best_value)
            width = confidence_width(counts["nodes"], options.eta)
            forced = force and index == max(remaining, key=lambda i: ucb(i, width))
            if forced or ucb(index, width) >= best:
                ticket = state.request(world[index], cell, unknown=True)  # known[index] is up to date

                def arrived(value: float, cell=cell, point=chart[index], screened=ticket.screened) -> None:
                    if not screened:
                        learn(point, value)
                    tree.push(Node(cell, value, True))

                ticket.then(arrived)
                counts["since_evaluation"] = 0
                force = False
                if state.full:
                    yield
                counts["tree"] += 1
                local = regions is not None and regions.centre is not None and counts["tree"] % options.local_every == 0
                if local:
                    yield from local_step()
                explore = explorer is not None and counts["tree"] % options.explore_every == 0
                if explore:
                    yield from explore_step()
                if (ticket.resolved and not ticket.screened) or local or explore:  # the GP has changed
                    prediction = None
                elif ticket.screened:  # the GP has not, but f+ may have
                    best = gp.model_value(state.best_value)
                # a later sibling may be this rotation's antipode (the s3 domain's first split), known or pending
                if index + 1 < len(cells):
                    known[index + 1:] = state.lookup_many(world[index + 1:])
            else:
                mean, std = prediction.at(slots[index])
                tree.push(Node(cell, gp.real_value(mean - width * std), False))

    # the root's value is data like every other: it enters the GP (it did not before results version 2),
    # unless the screen gave it
    def learn_root(cell, value: float, screened: bool) -> None:
        if not screened:
            learn(cell.quaternion, value)

    yield from optimistic_search(state, options.domain, options.h_max, expand, learn=learn_root)

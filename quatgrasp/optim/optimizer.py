"""Ask/tell optimisers over rotations, and `maximize`, the short loop over them.

    optimizer = create_optimizer("bamsoo", budget=300, seed=0)
    while proposals := optimizer.ask(4):        # up to 4 rotations that can be evaluated together
        for proposal in proposals:
            optimizer.tell(proposal, f(proposal.quaternion))
    optimizer.best

Guarantees, for every method: at most `budget` real evaluations; never the same rotation twice (q and -q
included); the same seed and batch sizes give the same proposals. A `screen` callable may reject a
rotation before it is evaluated: it returns None for a rotation worth evaluating, or the value to record
instead; screened rotations cost no budget, are told to the method as real values and appear in the history
with `screened=True`. A search whose screen rejects everything stops after `SCREENED_PER_BUDGET x budget`
screened rotations, plus as many per model value the guide told (`screen_limit_reached`). A `guide`
(`quatgrasp.optim.guide`) puts each rotation the screen lets through to a cheap model of f first and tells
the method the model's value, free of the budget, where the model says it is not worth a real evaluation
(`guided=True` in the history). A
`constraint` confines the search to a region: a rotation outside it is told the constraint's value at once,
with no iteration, no budget and no history entry (for grasps, an approach cone).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from quatgrasp.errors import InputError
from quatgrasp.optim.guide import Guide
from quatgrasp.optim.registry import build_options, check_budget, method_spec
from quatgrasp.optim.result import Evaluation, OptimizeResult, Proposal
from quatgrasp.optim.state import Constraint, Screen, SearchState, seed_rotation


class Optimizer:
    """One search: `ask(n)` for up to n proposals, `tell` each its value, `history` and `best` at any time.

    Every proposal of an ask must be told before the next ask (a batch is decided as a whole).
    """

    def __init__(self, method: str, budget: int, seed: int, screen: Screen | None = None,
                 callback: Callable[[Evaluation], None] | None = None, guide: Guide | None = None,
                 constraint: Constraint | None = None, **options: Any) -> None:
        spec = method_spec(method)
        self.method = method
        self.options = build_options(method, options)
        self.budget = check_budget(method, budget)
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
            raise InputError(f"seed: expected a non-negative integer, got {seed!r}")
        self.seed = int(seed)
        self.state = SearchState(self.budget, seed_rotation(self.seed), screen, guide, constraint)
        self.state.on_record = callback
        self._search = spec.search(self.state, self.options, self.seed)
        self._outstanding: dict[int, Proposal] = {}
        self._told: dict[int, float] = {}
        self._finished = False

    # ---- the interface -----------------------------------------------------------------------------
    def ask(self, n: int = 1) -> list[Proposal]:
        """Up to n distinct rotations not evaluated yet, to be evaluated together; [] once the search is over.

        Fewer than n only when the budget left is smaller, the space is exhausted, or the method needs the
        values it asked for before it can propose more (a tree method's first batch is its root alone).
        """
        if not (isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1):
            raise ValueError(f"ask: n must be a positive integer, got {n!r}")
        if self._outstanding:
            raise RuntimeError("ask: tell every proposal of the previous ask first")
        state = self.state
        if self._finished or state.exhausted:
            return []
        state.capacity = min(int(n), self.budget - state.evaluations)
        try:
            next(self._search)
        except StopIteration:
            self._finished = True
        proposals = [item.proposal for item in state.pending]
        self._outstanding = {p.iteration: p for p in proposals}
        return proposals

    def tell(self, proposal: Proposal, value: float) -> None:
        """The value of an outstanding proposal; the batch is committed once all of it is told."""
        if self._outstanding.get(proposal.iteration) is not proposal:
            raise ValueError(f"tell: iteration {proposal.iteration} is not an outstanding proposal")
        self._told[proposal.iteration] = self.state.checked_value(value, proposal.quaternion)
        del self._outstanding[proposal.iteration]
        if not self._outstanding:
            told, self._told = self._told, {}
            self.state.resolve_batch(told)

    @property
    def history(self) -> list[Evaluation]:
        """Every value recorded so far (real and screened), in the order it was recorded."""
        return self.state.history

    @property
    def best(self) -> Evaluation | None:
        """The best value of f so far, real or screened (the first one on ties), or None before any; the
        guide's model values are not values of f."""
        known = [e for e in self.state.history if not e.guided]
        return max(known, key=lambda e: e.value) if known else None

    @property
    def evaluations(self) -> int:
        """Real evaluations told so far (what the budget counts)."""
        return self.state.evaluations

    @property
    def screened(self) -> int:
        """Rotations the screen rejected so far (no budget spent)."""
        return self.state.screened

    @property
    def screen_limit_reached(self) -> bool:
        """True when the search stopped because the screen rejected `SCREENED_PER_BUDGET` rotations per unit
        of budget (and per model value the guide told)."""
        return self.state.screen_limit_reached

    def result(self) -> OptimizeResult:
        """The outcome so far as an OptimizeResult."""
        best = self.best
        if best is None:
            raise RuntimeError("result: nothing has been evaluated yet")
        guided = self.state.guide.told if self.state.guide is not None else 0
        return OptimizeResult(best.quaternion, best.value, self.state.evaluations, list(self.history), self.method,
                              self.options.__dict__.copy(), nscreened=self.state.screened, nguided=guided)


def create_optimizer(method: str = "bamsoo", budget: int = 300, seed: int = 0, screen: Screen | None = None,
                     callback: Callable[[Evaluation], None] | None = None, guide: Guide | None = None,
                     constraint: Constraint | None = None, **options: Any) -> Optimizer:
    """A fresh ask/tell optimiser; unknown methods, bad options or budgets raise InputError naming them."""
    return Optimizer(method, budget, seed, screen=screen, callback=callback, guide=guide, constraint=constraint,
                     **options)


def maximize(f: Callable[[np.ndarray], float], method: str = "bamsoo", budget: int = 300, seed: int = 0,
             callback: Callable[[Evaluation], None] | None = None, screen: Screen | None = None,
             guide: Guide | None = None, constraint: Constraint | None = None, batch: int = 1,
             **options: Any) -> OptimizeResult:
    """Maximise f over SO(3) with at most `budget` calls, `batch` proposals at a time; returns the outcome.
    `screen`, `guide` and `constraint` as in `Optimizer`."""
    optimizer = create_optimizer(method, budget, seed, screen=screen, callback=callback, guide=guide,
                                 constraint=constraint, **options)
    while proposals := optimizer.ask(batch):
        for proposal in proposals:
            optimizer.tell(proposal, f(proposal.quaternion.copy()))
    return optimizer.result()

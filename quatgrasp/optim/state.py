"""What every search method sees of the problem: the budget, the batch it may fill, de-duplication, screening.

A method is a generator (see `quatgrasp.optim.registry`). It asks for f at a rotation with `request`, which
returns a `Ticket`. A ticket is resolved at once when the rotation is already known (evaluated, pending in
the current batch, or screened: q and -q are the same rotation) or when the screen rejects it; otherwise it
is pending, and counts against the budget. When `full` says the batch is complete, the method yields; the
optimiser hands the pending rotations out through `ask`, and once every one of them is told, it resolves
their tickets in request order and resumes the method. With a batch of one this is exactly a sequential
search: each value is known before the next decision.

All rotations here are canonical unit quaternions (w, x, y, z) in the world frame, that is after the seed's
global rotation of the partition (`world`).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from quatgrasp.errors import InputError
from quatgrasp.geometry.cells import Cell
from quatgrasp.geometry.s3 import canonicalize, quat_multiply, random_quaternions
from quatgrasp.optim.guide import Guide
from quatgrasp.optim.result import Evaluation, Proposal

# Two rotations closer than this (|q1 - s q2|, about half the angle in radians) count as the same one.
SAME_ROTATION_TOLERANCE = 1e-9
# Known rotations are also bucketed by their first component w, in buckets this many per unit: a rotation
# within the tolerance of a known one (q or -q) has its w or -w in that one's bucket or a neighbour.
W_BUCKETS_PER_UNIT = 1e5
# A search that finds no free orientation stops after this many screened proposals per unit of budget (and,
# with a guide, per model value told in place of a real evaluation: those passed the screen too).
SCREENED_PER_BUDGET = 20
# A search whose constraint rejects everything stops after this many rejected proposals per unit of budget.
OUTSIDE_PER_BUDGET = 1000

Screen = Callable[[np.ndarray], "float | None"]
#: The search's region: None for a rotation inside it, else the value a rotation outside it is told.
Constraint = Callable[[np.ndarray], "float | None"]


def screen_limit(budget: int, told: int = 0) -> int:
    """Screened rotations after which a search stops: `SCREENED_PER_BUDGET` per unit of budget and per model
    value a guide told in place of a real evaluation. A guide that turns most free rotations away so does not
    end a search that still finds free ones, and where nothing is free the search stops at the budget's share."""
    return SCREENED_PER_BUDGET * (budget + told)


class BudgetExhausted(Exception):
    """Raised by `SearchState.request` when no new evaluation may be asked for (budget or screen limit)."""


def seed_rotation(seed: int) -> np.ndarray:
    """The global rotation applied to the partition for `seed`: the identity for 0, else uniform random."""
    if seed == 0:
        return np.array([1.0, 0.0, 0.0, 0.0])
    return random_quaternions(1, np.random.default_rng(seed))[0]


class Ticket:
    """A requested value of f: `value` once resolved; callbacks given to `then` run at resolution.
    `screened`: the value is the screen's, given at the request (a model of f may leave it out)."""

    __slots__ = ("value", "screened", "_callbacks")

    def __init__(self, value: float | None = None, screened: bool = False) -> None:
        self.value = value
        self.screened = screened
        self._callbacks: list[Callable[[float], None]] = []

    @property
    def resolved(self) -> bool:
        return self.value is not None

    def then(self, callback: Callable[[float], None]) -> None:
        """Run `callback(value)` now if resolved, else when the value arrives (in request order)."""
        if self.value is not None:
            callback(self.value)
        else:
            self._callbacks.append(callback)

    def resolve(self, value: float) -> None:
        self.value = value
        callbacks, self._callbacks = self._callbacks, []
        for callback in callbacks:
            callback(value)


class _Pending:
    """A rotation handed out for evaluation: its proposal, the ticket its value resolves, its known row."""

    __slots__ = ("proposal", "ticket", "row")

    def __init__(self, proposal: Proposal, ticket: Ticket, row: int) -> None:
        self.proposal, self.ticket, self.row = proposal, ticket, row


class SearchState:
    """Budget, batch, history and de-duplication of one search, shared by the optimiser and its method."""

    def __init__(self, budget: int, rotation: np.ndarray, screen: Screen | None = None,
                 guide: Guide | None = None, constraint: Constraint | None = None) -> None:
        self.budget = budget
        self.constraint = constraint
        self.outside = 0  # rotations outside the constraint's region (no iteration, no budget)
        # rotation * q as a matrix product: column j is rotation * e_j
        self._left_multiply = quat_multiply(np.asarray(rotation, dtype=float), np.eye(4)).T
        self.screen = screen
        self.guide = guide
        if guide is not None:
            guide.start(budget)
        self.history: list[Evaluation] = []
        self.evaluations = 0  # real (simulated) evaluations told so far
        self.screened = 0
        self.best_value = -np.inf  # f+: the best real value told (screened values included)
        self.capacity = 1  # how many pending rotations the current batch may hold
        self.on_record: Callable[[Evaluation], None] | None = None  # told of each value recorded
        self.pending: list[_Pending] = []
        self._known = np.empty((max(min(budget, 4096), 16), 4))  # every rotation with a value, grown as needed
        self._known_values: list[float | None] = []  # None while pending
        self._w_buckets: set[int] = set()  # floor(w * W_BUCKETS_PER_UNIT) of every known rotation
        self._bucketed = True  # False once a known rotation's w is not a finite number in [-2, 2]
        self._pending_rows: dict[int, _Pending] = {}  # row in _known -> its pending rotation
        self._next_iteration = 1

    # ---- what the method reads -------------------------------------------------------------------------
    @property
    def next_iteration(self) -> int:
        """The iteration the next recorded value will have (what a screen called now is deciding)."""
        return self._next_iteration

    def most_values(self) -> int:
        """The most values this search can record: the budget's real ones plus the screened, guided and
        outside-the-cone ones their limits allow (a method that counts every value uses it as its cap)."""
        guided = self.guide.settings.ratio * self.budget if self.guide is not None else 0
        outside = OUTSIDE_PER_BUDGET * self.budget if self.constraint is not None else 0
        return self.budget + SCREENED_PER_BUDGET * (self.budget + guided) + guided + outside + 1

    @property
    def screen_limit_reached(self) -> bool:
        """True once the screen has rejected `screen_limit(budget, model values told)` rotations."""
        return self.screened >= screen_limit(self.budget, self.guide.told if self.guide is not None else 0)

    @property
    def exhausted(self) -> bool:
        """True once the budget is taken by evaluations told or pending, or the screen limit is reached."""
        return (self.evaluations + len(self.pending) >= self.budget
                or self.screen_limit_reached
                or self.outside >= OUTSIDE_PER_BUDGET * self.budget)

    @property
    def full(self) -> bool:
        """True when the current batch holds `capacity` pending rotations or the budget is taken."""
        return bool(self.pending) and (len(self.pending) >= self.capacity or self.exhausted)

    def world(self, chart_quaternion: np.ndarray) -> np.ndarray:
        """The canonical rotation that f sees for a quaternion of the (unrotated) chart."""
        return canonicalize(self._left_multiply @ chart_quaternion)

    def world_many(self, chart_quaternions: np.ndarray) -> np.ndarray:
        """`world` for a stack of chart quaternions (m, 4)."""
        return canonicalize(chart_quaternions @ self._left_multiply.T)

    def lookup_many(self, world_quaternions: np.ndarray) -> list[Ticket | None]:
        """For canonical rotations (m, 4): the ticket of an already known one (q or -q), else None.

        The nearest known rotation by |q . k|, then |k - sign q| as np.linalg.norm computes it, on floats
        (m is a split's few children at most, where numpy's per-call cost would dominate).
        """
        count = len(self._known_values)
        if count == 0 or (self._bucketed and not any(map(self._may_be_known, world_quaternions[:, 0].tolist()))):
            return [None] * len(world_quaternions)
        known = self._known[:count]
        closeness = known @ world_quaternions.T
        nearest = np.abs(closeness).argmax(axis=0).tolist()
        found: list[Ticket | None] = []
        for j, (row, k, q) in enumerate(zip(nearest, known[nearest].tolist(), world_quaternions.tolist())):
            sign = -1.0 if closeness[row, j] < 0.0 else 1.0
            d0, d1, d2, d3 = k[0] - sign * q[0], k[1] - sign * q[1], k[2] - sign * q[2], k[3] - sign * q[3]
            distance = math.sqrt(((d0 * d0 + d1 * d1) + d2 * d2) + d3 * d3)
            found.append(self._ticket_of(row) if distance < SAME_ROTATION_TOLERANCE else None)
        return found

    def request(self, q: np.ndarray, cell: Cell | None = None, unknown: bool = False) -> Ticket:
        """Ask for f at the canonical rotation q: a resolved ticket if known or screened, else a pending one.
        `unknown`: the caller's `lookup_many` found q unknown, and nothing was requested since (no second look).

        Raises BudgetExhausted when q is new and the budget (or the screen limit) is used up.
        """
        if not unknown:
            known = self.lookup_many(q[None, :])[0]
            if known is not None:
                return known
        if self.exhausted:
            raise BudgetExhausted
        if self.constraint is not None:
            penalty = self.constraint(q)
            if penalty is not None:  # outside the region: told its value, neither recorded nor counted
                value = self.checked_value(penalty, q)
                self._remember(q, value)
                self.outside += 1
                return Ticket(value)
        if self.screen is not None:
            penalty = self.screen(q.copy())
            if penalty is not None:
                value = self.checked_value(penalty, q)
                self._remember(q, value)
                self.screened += 1
                self._record(Evaluation(self._take_iteration(), q, value, cell, screened=True))
                return Ticket(value, screened=True)
        if self.guide is not None:
            modelled = self.guide(q.copy())
            if modelled is not None:
                self._remember(q, modelled)
                self._record(Evaluation(self._take_iteration(), q, modelled, cell, guided=True))
                return Ticket(modelled)
        item = _Pending(Proposal(q, cell, self._take_iteration()), Ticket(), len(self._known_values))
        self._remember(q, None)
        self._pending_rows[item.row] = item
        self.pending.append(item)
        return item.ticket

    # ---- what the optimiser does -----------------------------------------------------------------------
    def resolve_batch(self, values: dict[int, float]) -> None:
        """Record the told values of every pending rotation, then resolve their tickets in request order."""
        batch, self.pending, self._pending_rows = self.pending, [], {}
        for item in batch:
            value = values[item.proposal.iteration]
            self._known_values[item.row] = value
            self.evaluations += 1
            self._record(Evaluation(item.proposal.iteration, item.proposal.quaternion, value, item.proposal.cell))
        for item in batch:
            item.ticket.resolve(values[item.proposal.iteration])

    @staticmethod
    def checked_value(value: float, q: np.ndarray) -> float:
        """`value` as a float; InputError if it is not finite (f must give every rotation a finite value)."""
        value = float(value)
        if not np.isfinite(value):
            raise InputError(f"objective: f returned a non-finite value ({value}) at quaternion {q.tolist()}")
        return value

    # ---- internals -------------------------------------------------------------------------------------
    def _take_iteration(self) -> int:
        iteration, self._next_iteration = self._next_iteration, self._next_iteration + 1
        return iteration

    def _may_be_known(self, w: float) -> bool:
        """False when no known rotation can be within the tolerance of one whose first component is w: a
        match has |k_w -+ w| <= |k -+ q| < 2e-9, far inside a bucket's width, so k_w lies in the bucket of w
        or -w or next to it (a quick test before the exact one, which alone decides)."""
        if not abs(w) <= 2.0:  # NaN too
            return True
        buckets = self._w_buckets
        plus, minus = math.floor(w * W_BUCKETS_PER_UNIT), math.floor(-w * W_BUCKETS_PER_UNIT)
        return (plus in buckets or plus - 1 in buckets or plus + 1 in buckets
                or minus in buckets or minus - 1 in buckets or minus + 1 in buckets)

    def _remember(self, q: np.ndarray, value: float | None) -> None:
        count = len(self._known_values)
        if count == len(self._known):
            self._known = np.concatenate([self._known, np.empty_like(self._known)])
        self._known[count] = q
        self._known_values.append(value)  # type: ignore[arg-type]
        w = float(self._known[count, 0])
        if abs(w) <= 2.0:
            self._w_buckets.add(math.floor(w * W_BUCKETS_PER_UNIT))
        else:
            self._bucketed = False

    def _ticket_of(self, row: int) -> Ticket:
        value = self._known_values[row]
        if value is not None:
            return Ticket(value)
        return self._pending_rows[row].ticket

    def _record(self, evaluation: Evaluation) -> None:
        self.history.append(evaluation)
        self.best_value = max(self.best_value, evaluation.value)
        if self.on_record is not None:
            self.on_record(evaluation)

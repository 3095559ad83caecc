"""The methods: each registered with a frozen options dataclass, validated when an optimiser is created.

A method is a generator function `search(state, options, seed)` over a `SearchState`: it requests values
with `state.request(q, cell)` and yields whenever `state.full` says its batch is complete (or it cannot go
on without the values it asked for). It never calls f itself, so the same code serves sequential searches
(batch 1), batches, and resumes. Options that belong to the search space (`domain`) are accepted by every
method, so a config can switch `optimizer.method` alone.
"""

from __future__ import annotations

import dataclasses
import importlib.util
from collections.abc import Callable, Generator
from dataclasses import dataclass
from typing import Any

import numpy as np

from quatgrasp.errors import InputError
from quatgrasp.geometry.cells import DOMAINS

Search = Callable[..., Generator[None, None, None]]


class BadOption(ValueError):
    """Raised by an options dataclass for a bad value: which option, and what is wrong with it."""

    def __init__(self, option: str, detail: str) -> None:
        super().__init__(f"{option}: {detail}")
        self.option, self.detail = option, detail


class OptionError(InputError):
    """A method option is unknown or has a bad value; `method` and `option` name it."""

    def __init__(self, method: str, option: str, detail: str) -> None:
        super().__init__(f"{method} option {option}: {detail}")
        self.method, self.option, self.detail = method, option, detail


@dataclass(frozen=True)
class SpaceOptions:
    """Options of the search space, shared by every method: `domain` is `so3` (every rotation once, the
    default) or `s3` (the full quaternion sphere of the paper, every rotation twice)."""

    domain: str = "so3"

    def __post_init__(self) -> None:
        if self.domain not in DOMAINS:
            raise BadOption("domain", f"unknown domain {self.domain!r} (expected one of {', '.join(DOMAINS)})")


@dataclass(frozen=True)
class MethodSpec:
    """A registered method: its search generator, options type, the largest budget it can hold, what one of
    its batches is, and the optional extra whose packages it needs (None: always available)."""

    name: str
    search: Search
    options: type[SpaceOptions]
    max_budget: int
    batch: str
    extra: str | None = None
    requires: tuple[str, ...] = ()

    def available(self) -> bool:
        """True when every package the method needs can be imported."""
        return all(importlib.util.find_spec(module) is not None for module in self.requires)


METHODS: dict[str, MethodSpec] = {}


def register(name: str, options: type[SpaceOptions], max_budget: int, batch: str, extra: str | None = None,
             requires: tuple[str, ...] = ()) -> Callable[[Search], Search]:
    """Decorator: register `search` as method `name`."""
    def decorator(search: Search) -> Search:
        METHODS[name] = MethodSpec(name, search, options, max_budget, batch, extra, requires)
        return search
    return decorator


def method_spec(method: str) -> MethodSpec:
    """The registered method `method`; InputError naming it if unknown, or if its extra is not installed."""
    if method not in METHODS:
        raise InputError(f"method: unknown optimiser '{method}' (expected one of {', '.join(sorted(METHODS))})")
    spec = METHODS[method]
    if not spec.available():
        raise InputError(f"method: '{method}' needs the optional '{spec.extra}' extra "
                         f"(pip install 'quatgrasp[{spec.extra}]')")
    return spec


def default_options(method: str) -> dict[str, Any]:
    """The options `method` accepts, with their defaults."""
    spec = METHODS.get(method) or method_spec(method)  # method_spec raises, naming the known methods
    return {f.name: f.default for f in dataclasses.fields(spec.options)}


def build_options(method: str, options: dict[str, Any]) -> SpaceOptions:
    """The validated options object of `method`; OptionError names the method and the first bad option."""
    spec = METHODS.get(method) or method_spec(method)
    known = [f.name for f in dataclasses.fields(spec.options)]
    for name in options:
        if name not in known:
            raise OptionError(method, name, f"unknown option '{name}' (expected one of {', '.join(known)})")
    try:
        return spec.options(**options)
    except BadOption as error:
        raise OptionError(method, error.option, error.detail) from None


def check_budget(method: str, budget: Any) -> int:
    """`budget` as an int if it is a positive integer the method can hold, else InputError naming the limit."""
    if not is_positive_int(budget):
        raise InputError(f"budget: expected a positive integer, got {budget!r}")
    budget = int(budget)
    limit = (METHODS.get(method) or method_spec(method)).max_budget
    if budget > limit:
        raise InputError(f"budget: {method} holds at most {limit} evaluations per search, got {budget}")
    return budget


# ---- validators the options dataclasses share ------------------------------------------------------------
def is_number(value: object) -> bool:
    """True for ints and floats (numpy's included), not for bools."""
    return isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, bool)


def is_positive_int(value: object) -> bool:
    """True for a positive int (numpy's included), not for bools."""
    return isinstance(value, (int, np.integer)) and not isinstance(value, bool) and value > 0

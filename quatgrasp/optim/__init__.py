"""Black-box maximisation of f(q) over rotations (unit quaternions, w-first): one entry point, `maximize`.

Methods: `bamsoo` (the default), `soo`, `random`, `direct`. Every method calls f at most `budget` times,
never twice on the same rotation (q and -q included), and is deterministic for a given seed; for the tree
methods the seed rotates the whole partition (seed 0 is the identity: the paper's cells).
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from typing import Any

import numpy as np

from quatgrasp.errors import InputError
from quatgrasp.optim.bamsoo import run_bamsoo
from quatgrasp.optim.direct import run_direct
from quatgrasp.optim.objective import Objective, seed_rotation
from quatgrasp.optim.random_search import run_random
from quatgrasp.optim.result import Evaluation, OptimizeResult
from quatgrasp.optim.soo import run_soo

METHODS: dict[str, Callable[..., None]] = {
    "bamsoo": run_bamsoo,
    "soo": run_soo,
    "random": run_random,
    "direct": run_direct,
}

__all__ = ["METHODS", "Evaluation", "OptimizeResult", "default_options", "maximize"]


def default_options(method: str) -> dict[str, Any]:
    """The options `method` accepts, with their defaults."""
    if method not in METHODS:
        raise InputError(f"method: unknown optimiser '{method}' (expected one of {', '.join(METHODS)})")
    parameters = inspect.signature(METHODS[method]).parameters
    return {name: p.default for name, p in parameters.items() if name not in ("objective", "seed")}


def maximize(
    f: Callable[[np.ndarray], float],
    method: str = "bamsoo",
    budget: int = 300,
    seed: int = 0,
    callback: Callable[[Evaluation], None] | None = None,
    **options: Any,
) -> OptimizeResult:
    """Maximise f over SO(3) with at most `budget` calls; unknown methods or options raise InputError."""
    resolved = default_options(method)
    unknown = sorted(set(options) - set(resolved))
    if unknown:
        raise InputError(
            f"{method} option: unknown option '{unknown[0]}' (expected one of {', '.join(resolved)})"
        )
    if not (isinstance(budget, (int, np.integer)) and budget >= 1):
        raise InputError(f"budget: expected a positive integer, got {budget!r}")
    if not (isinstance(seed, (int, np.integer)) and seed >= 0):
        raise InputError(f"seed: expected a non-negative integer, got {seed!r}")
    resolved.update(options)
    objective = Objective(f, int(budget), seed_rotation(int(seed)), callback)
    run = METHODS[method]
    if "seed" in inspect.signature(run).parameters:
        run(objective, seed=int(seed), **resolved)
    else:
        run(objective, **resolved)
    best = objective.best()
    return OptimizeResult(best.quaternion, best.value, objective.history, method, resolved)

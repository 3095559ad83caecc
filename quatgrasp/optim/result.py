"""What an optimiser hands out and keeps: proposals, evaluations in order, and the outcome of a search."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quatgrasp.geometry.cells import Cell


@dataclass(frozen=True, eq=False)
class Proposal:
    """A rotation to evaluate: canonical unit quaternion (w, x, y, z), its cell (tree methods) or None, and
    the 1-based iteration its evaluation will have in the history."""

    quaternion: np.ndarray
    cell: Cell | None
    iteration: int


@dataclass(frozen=True)
class Evaluation:
    """One value of the objective: its 1-based iteration, the rotation, the value, its cell if any, and
    whether it came from the screen (no simulation, no budget) rather than a real evaluation."""

    iteration: int
    quaternion: np.ndarray
    value: float
    cell: Cell | None = None
    screened: bool = False


@dataclass
class OptimizeResult:
    """Outcome of `maximize`: the best rotation found, its value, the full history and the settings used."""

    best_quaternion: np.ndarray
    best_value: float
    history: list[Evaluation] = field(default_factory=list)
    method: str = ""
    options: dict[str, Any] = field(default_factory=dict)

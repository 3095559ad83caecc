"""What an optimiser returns: every real evaluation in order, and the best one."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quatgrasp.geometry.cells import Cell


@dataclass(frozen=True)
class Evaluation:
    """One real call of the objective: its 1-based index, the rotation, the value, and its cell if any."""

    iteration: int
    quaternion: np.ndarray
    value: float
    cell: Cell | None = None


@dataclass
class OptimizeResult:
    """Outcome of `maximize`: the best rotation found, its value, the full history and the settings used."""

    best_quaternion: np.ndarray
    best_value: float
    history: list[Evaluation] = field(default_factory=list)
    method: str = ""
    options: dict[str, Any] = field(default_factory=dict)

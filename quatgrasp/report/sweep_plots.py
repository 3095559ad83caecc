"""The sweep's comparison plot: best epsilon per group of runs, and success rate against evaluations.

Runs are grouped by their matrix values other than seeds and objects (e.g. by optimiser), so each group
pools its seeds, objects and rim points; with no such axis all runs form one group.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - after choosing the non-interactive backend
import numpy as np  # noqa: E402

from quatgrasp.report.plots import figure_png  # noqa: E402
from quatgrasp.report.sweep_rows import BASE_AXIS, SweepRow  # noqa: E402

COMPARISON_PLOT = "comparison.png"
#: Axes pooled inside a group: repetitions (seeds) and the things a method is compared across.
_POOLED_LEAVES = ("seed",)
_POOLED_PREFIXES = ("object", "rim_points", BASE_AXIS)


def group_axes(axes: Sequence[str]) -> list[str]:
    """The matrix axes that define the compared groups (seeds, objects and rim-point settings are pooled)."""
    return [axis for axis in axes
            if axis.rpartition(".")[2] not in _POOLED_LEAVES and axis.split(".")[0] not in _POOLED_PREFIXES]


def group_rows(rows: Sequence[SweepRow], axes: Sequence[str]) -> dict[str, list[SweepRow]]:
    """Rows by group label (`bamsoo`, `bamsoo / 300`, or `all runs`), in first-seen order."""
    keys = group_axes(axes)
    groups: dict[str, list[SweepRow]] = {}
    for row in rows:
        label = " / ".join(str(row.values[key]) for key in keys) if keys else "all runs"
        groups.setdefault(label, []).append(row)
    return groups


def success_curve(rows: Sequence[SweepRow], max_evaluations: int) -> np.ndarray:
    """Share of the rows' rim points with a first success within n evaluations (simulated grasps, as
    `first_success` counts them), n = 1..max."""
    firsts = np.array([row.first_success for row in rows if row.first_success is not None], dtype=float)
    steps = np.arange(1, max_evaluations + 1)
    if not rows:
        return np.zeros(len(steps))
    return (firsts[None, :] <= steps[:, None]).sum(axis=1) / len(rows)


def comparison_figure(rows: Sequence[SweepRow], axes: Sequence[str], title: str) -> plt.Figure:
    """Two panels: best epsilon per rim point by group (points and median), success rate vs evaluations."""
    groups = group_rows(rows, axes)
    labels = list(groups)
    figure, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2), constrained_layout=True)
    rng = np.random.default_rng(0)
    for position, label in enumerate(labels):
        epsilons = np.array([row.best_epsilon for row in groups[label] if row.best_epsilon is not None],
                            dtype=float)
        if epsilons.size:
            jitter = rng.uniform(-0.15, 0.15, epsilons.size)
            left.scatter(position + jitter, epsilons, s=14, alpha=0.6, color=f"C{position % 10}")
            left.hlines(np.median(epsilons), position - 0.3, position + 0.3, color="black", linewidth=2)
    left.axhline(0.0, color="grey", linewidth=0.8, linestyle=":")
    left.set_xticks(range(len(labels)), labels, rotation=20 if len(labels) > 4 else 0, ha="right"
                    if len(labels) > 4 else "center")
    left.set_ylabel("best epsilon per rim point (bar: median)")
    left.set_title("Best grasp quality")
    max_evaluations = max((row.evaluations for row in rows), default=0)
    if max_evaluations:
        steps = np.arange(1, max_evaluations + 1)
        for position, label in enumerate(labels):
            right.step(steps, 100 * success_curve(groups[label], max_evaluations), where="post",
                       color=f"C{position % 10}", label=f"{label} ({len(groups[label])} rim points)")
        right.legend(fontsize="small", loc="best")
    right.set_xlabel("evaluations")
    right.set_ylabel("rim points with a successful grasp (%)")
    right.set_ylim(-2, 102)
    right.set_title("Success rate vs evaluations")
    figure.suptitle(title)
    return figure


def comparison_png(rows: Sequence[SweepRow], axes: Sequence[str], title: str) -> bytes:
    """The comparison figure as PNG bytes (the figure is closed afterwards)."""
    figure = comparison_figure(rows, axes, title)
    try:
        return figure_png(figure)
    finally:
        plt.close(figure)

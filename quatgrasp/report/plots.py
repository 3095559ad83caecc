"""Report plots as PNG bytes: convergence, best epsilon so far, evaluated orientations, status counts.

Figures are built with `matplotlib.figure.Figure` (no pyplot state), so reports can be written from
threads or worker processes without a display.
"""

from __future__ import annotations

import io
from collections import Counter

import numpy as np
from matplotlib.figure import Figure

from quatgrasp.geometry.s3 import rotate_vectors
from quatgrasp.records import EvaluationRecord
from quatgrasp.report.data import RunData

# One colour per simulator status (quatgrasp.sim.STATUSES), shared by every plot and the HTML table.
STATUS_COLORS = {
    "success": "#2e7d32",
    "object_slipped": "#f9a825",
    "object_dropped": "#ef6c00",
    "object_missed": "#6d4c41",
    "collision_initially": "#9e9e9e",
    "simulation_failure": "#c62828",
}
OTHER_STATUS_COLOR = "#5c6bc0"


def figure_png(figure: Figure, dpi: int = 110) -> bytes:
    """Encode a figure as PNG bytes."""
    buffer = io.BytesIO()
    figure.savefig(buffer, format="png", dpi=dpi, bbox_inches="tight")
    return buffer.getvalue()


def rim_label(run: RunData, rim_index: int) -> str:
    """A short legend label: the rim index and its coordinates when known."""
    point = run.rim_summary(rim_index).point
    if point is None:
        return f"rim {rim_index}"
    return f"rim {rim_index} ({', '.join(f'{c:.3f}' for c in point)})"


def _label_progress_axes(axes, ylabel: str, title: str) -> None:
    """Labels, grid and legend of a per-rim-point curve against the iteration."""
    axes.set_xlabel("iteration (per rim point)")
    axes.set_ylabel(ylabel)
    axes.set_title(title)
    axes.grid(alpha=0.3)
    if axes.lines:
        axes.legend(fontsize=8, loc="lower right")


def convergence_plot(run: RunData) -> bytes:
    """Best objective found so far against the iteration, one line per rim point."""
    figure = Figure(figsize=(7.5, 4.2))
    axes = figure.add_subplot()
    for rim_index in run.rim_indices:
        rows = run.rim_records(rim_index)
        if not rows:
            continue
        iterations = np.array([r.iteration for r in rows])
        best_so_far = np.maximum.accumulate(np.array([r.objective for r in rows]))
        (line,) = axes.step(iterations, best_so_far, where="post", label=rim_label(run, rim_index))
        at = next((index for index, record in enumerate(rows) if record.status == "success"), None)
        if at is not None:
            axes.plot(iterations[at], best_so_far[at], "o", color=line.get_color(), markersize=5)
    _label_progress_axes(axes, "best objective so far", "Convergence (dot: first successful grasp)")
    return figure_png(figure)


def best_so_far_epsilon(records: list[EvaluationRecord]) -> np.ndarray:
    """After each evaluation, the epsilon of the best grasp so far (highest objective, earliest on ties).

    NaN while that grasp is not a success. The value at the end is the rim point's best epsilon.
    """
    values, best_objective, best_epsilon = [], -np.inf, np.nan
    for record in records:
        if record.objective > best_objective:
            best_objective = record.objective
            best_epsilon = record.epsilon if record.status == "success" else np.nan
        values.append(best_epsilon)
    return np.array(values)


def epsilon_plot(run: RunData) -> bytes:
    """The epsilon of the best grasp so far against the iteration, one line per rim point.

    The objective bands its values (a successful grasp on the rim scores above every other outcome), so
    the convergence curve is nearly flat inside the band; this plot shows the grasp quality gained there.
    It may step down where the search first reaches a higher band with a weaker grasp.
    """
    figure = Figure(figsize=(7.5, 4.2))
    axes = figure.add_subplot()
    for rim_index in run.rim_indices:
        rows = run.rim_records(rim_index)
        epsilons = best_so_far_epsilon(rows)
        if not np.isfinite(epsilons).any():
            continue
        iterations = np.array([r.iteration for r in rows])
        axes.step(iterations, epsilons, where="post", label=rim_label(run, rim_index))
    _label_progress_axes(axes, "epsilon of the best grasp so far",
                         "Grasp quality of the best grasp so far (successful grasps)")
    if not axes.lines:
        axes.text(0.5, 0.5, "no successful grasp yet", ha="center", va="center", transform=axes.transAxes)
    return figure_png(figure)


def orientation_plot(run: RunData) -> bytes:
    """Where the hand came from at each evaluation: its approach direction on a map of the sphere.

    One Mollweide panel per rim point; the colour is the objective, the star the best orientation.
    The roll about the approach direction is not visible in this projection.
    """
    indices = [i for i in run.rim_indices if run.rim_records(i)] or run.rim_indices[:1]
    columns = min(3, len(indices))
    rows = int(np.ceil(len(indices) / columns))
    figure = Figure(figsize=(4.6 * columns, 2.6 * rows + 0.9), layout="constrained")
    objectives = np.array([r.objective for r in run.records]) if run.records else np.zeros(1)
    low, high = float(objectives.min()), float(objectives.max())
    scatter = None
    for panel, rim_index in enumerate(indices):
        axes = figure.add_subplot(rows, columns, panel + 1, projection="mollweide")
        records = run.rim_records(rim_index)
        axes.set_title(rim_label(run, rim_index), fontsize=9)
        axes.tick_params(labelsize=6)
        axes.grid(alpha=0.3)
        if not records:
            continue
        # the palm normal (flange z axis) of each evaluated orientation, in the object frame
        directions = rotate_vectors(np.array([r.quaternion for r in records]), np.array([0.0, 0.0, 1.0]))
        longitude = np.arctan2(directions[:, 1], directions[:, 0])
        latitude = np.arcsin(np.clip(directions[:, 2], -1.0, 1.0))
        values = np.array([r.objective for r in records])
        order = np.argsort(values)  # best drawn last, on top
        scatter = axes.scatter(
            longitude[order], latitude[order], c=values[order], s=10, cmap="viridis", vmin=low, vmax=high
        )
        best = int(np.argmax(values))
        axes.plot(longitude[best], latitude[best], "*", color="#d81b60", markersize=13, markeredgecolor="white")
    if scatter is not None:
        colorbar = figure.colorbar(scatter, ax=figure.axes, orientation="horizontal", fraction=0.06, aspect=40)
        colorbar.set_label("objective")
    figure.suptitle("Evaluated orientations: palm normal (approach direction) in the object frame", fontsize=10)
    return figure_png(figure)


def status_counts(run: RunData) -> dict[int, Counter[str]]:
    """How many evaluations ended in each status, per rim point."""
    return {i: Counter(r.status for r in run.rim_records(i)) for i in run.rim_indices}


def ordered_statuses(counts: dict[int, Counter[str]]) -> list[str]:
    """Statuses present in the counts: known ones in STATUS_COLORS order, then any others sorted."""
    present = set().union(*counts.values()) if counts else set()
    return [s for s in STATUS_COLORS if s in present] + sorted(present - STATUS_COLORS.keys())


def status_plot(run: RunData) -> bytes:
    """Stacked horizontal bars: evaluations per status for each rim point."""
    counts = status_counts(run)
    statuses = ordered_statuses(counts)
    indices = run.rim_indices
    figure = Figure(figsize=(7.5, 0.5 * len(indices) + 1.6))
    axes = figure.add_subplot()
    left = np.zeros(len(indices))
    for status in statuses:
        widths = np.array([counts[i][status] for i in indices], dtype=float)
        axes.barh(
            [f"rim {i}" for i in indices], widths, left=left, label=status,
            color=STATUS_COLORS.get(status, OTHER_STATUS_COLOR),
        )
        left += widths
    axes.invert_yaxis()
    axes.set_xlabel("evaluations")
    axes.set_title("Outcome of every evaluation, per rim point")
    if statuses:
        axes.legend(fontsize=8, loc="center left", bbox_to_anchor=(1.01, 0.5))
    return figure_png(figure)

"""The search statistics of a sweep folder: tables per object and method, and the best-so-far plot.

Everything is computed from the runs' own logs (every evaluation), so the tables also show how fast each
method gets there: evaluations to the first success and to the first rim grasp, and the best-so-far
curve. A *rim grasp* is the objective's top band (>= 3): a success whose contacts are local to the rim
point and that did not yank the object off its place; *success* is any held lift.
"""

from __future__ import annotations

import math
import operator
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - after choosing the non-GUI backend
import numpy as np  # noqa: E402

from quatgrasp.errors import InputError  # noqa: E402
from quatgrasp.experiment.folders import SweepFolder  # noqa: E402
from quatgrasp.experiment.run_state import run_results_version  # noqa: E402
from quatgrasp.geometry.s3 import rotation_angle  # noqa: E402
from quatgrasp.records import BestKnownPoint, EvaluationRecord  # noqa: E402
from quatgrasp.sim.objective import RIM_GRASP_OBJECTIVE, is_rim_grasp  # noqa: E402

#: How close a rim point of the sweep must be to the best-known file's to be the same point (metres).
RIM_POINT_TOLERANCE = 1e-6
#: Rim grasps closer than this are one window (the answer stage's candidate separation).
WINDOW_SEPARATION_DEG = 10.0


@dataclass(frozen=True)
class RimSearch:
    """One rim point's search in one run: who searched, and what every evaluation found."""

    run: str
    object: str
    method: str
    seed: int
    rim_index: int
    rim_point: tuple[float, ...]
    budget: int
    objectives: np.ndarray  # (evaluations,) in iteration order
    epsilons: np.ndarray
    statuses: tuple[str, ...]
    results_version: int  # of the run (quatgrasp.RESULTS_VERSION when it was made)
    local_success: float | None = None  # the recommended grasp's robustness study (summary.json), if any
    quaternions: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))  # (evaluations, 4), same order
    algorithm: str = ""  # the optimiser (config optimizer.method), whatever the sweep's label
    guided: bool = False  # whether the kinematic guide led it (config optimizer.guide)
    kinematic_evaluations: int = 0  # orientations the guide put to the kinematic model (summary.json)

    @property
    def complete(self) -> bool:
        """Whether the search used its whole budget (a sweep still running has incomplete ones)."""
        return self.objectives.size >= self.budget

    @property
    def best_so_far(self) -> np.ndarray:
        """The best objective after each evaluation."""
        return np.maximum.accumulate(self.objectives)

    @property
    def best_index(self) -> int:
        """The evaluation with the best objective (earliest on ties), as the run summaries pick it."""
        return int(np.argmax(self.objectives))

    def first(self, found: np.ndarray) -> int | None:
        """How many simulated grasps it took to the first True in `found` (1-based), or None; the run
        summaries' `first_success` counts the same way."""
        hits = np.flatnonzero(found)
        return int(hits[0]) + 1 if hits.size else None

    def windows(self, separation_deg: float = WINDOW_SEPARATION_DEG) -> int:
        """Distinct rim grasps: how many of them are at least `separation_deg` from each other, taken
        greedily from the best objective down (as the answer stage picks its candidates). One window of
        good orientations simulated many times counts once."""
        order = np.argsort(-self.objectives, kind="stable")
        kept: list[np.ndarray] = []
        limit = np.radians(separation_deg)
        for index in order[is_rim_grasp(self.objectives[order])]:
            q = self.quaternions[index]
            if not kept or float(np.min(rotation_angle(np.array(kept), q))) >= limit:
                kept.append(q)
        return len(kept)


def load_searches(sweep_dir: Path, method_axis: str = "optimizer") -> list[RimSearch]:
    """Every (run, rim point) search of a sweep folder, read from the runs' MCAP logs.

    The object is the run's config name, the method its `method_axis` matrix value (the optimiser's
    label in the study's sweep), followed by `@budget` when the sweep searches at several budgets (so
    `bamsoo@60` and `bamsoo@300` are compared as two methods). Runs without a log yet are left out. The
    local success of each rim point's recommended grasp comes from the run's summary.json (None when it has
    no study), as does its count of kinematic-model evaluations.
    """
    searches = []
    for entry in SweepFolder(sweep_dir).read().runs:
        folder = entry.run
        config = folder.read_config() if folder.has_log() else None
        if config is None:
            continue
        method = entry.matrix_values.get(method_axis, config["optimizer"]["method"])
        records, _ = folder.read_evaluations()
        results_version = run_results_version(folder.path)
        summary = folder.read_summary()
        points = summary.rim_points if summary is not None else ()
        local = {point.rim_index: point.robustness.local_success_rate for point in points
                 if point.robustness is not None}
        modelled = {point.rim_index: point.kinematic_evaluations for point in points}
        by_rim: dict[int, list[EvaluationRecord]] = {}
        for record in records:  # screened orientations cost no budget: the curves count simulated grasps
            if not record.screened:
                by_rim.setdefault(record.rim_index, []).append(record)
        for rim_index, rim_records in sorted(by_rim.items()):
            rim_records.sort(key=lambda record: record.iteration)
            searches.append(RimSearch(
                run=entry.name, object=config["name"], method=str(method), seed=int(config["optimizer"]["seed"]),
                rim_index=rim_index, rim_point=rim_records[0].rim_point,
                budget=int(config["optimizer"]["budget"]),
                objectives=np.array([record.objective for record in rim_records], dtype=float),
                epsilons=np.array([record.epsilon for record in rim_records], dtype=float),
                statuses=tuple(record.status for record in rim_records), results_version=results_version,
                local_success=local.get(rim_index),
                quaternions=np.array([record.quaternion for record in rim_records], dtype=float),
                algorithm=str(config["optimizer"]["method"]),
                guided=config["optimizer"].get("guide", "none") != "none",
                kinematic_evaluations=int(modelled.get(rim_index, 0))))
    if len({search.budget for search in searches}) > 1:
        searches = [replace(search, method=f"{search.method}@{search.budget}") for search in searches]
    return searches


def _median(values: Sequence[float]) -> float | None:
    finite = [value for value in values if value is not None and math.isfinite(value)]
    return float(np.median(finite)) if finite else None


def known_entry(search: RimSearch, best_known: dict[tuple[str, int], BestKnownPoint]) -> BestKnownPoint | None:
    """The best-known entry of a search's rim point; InputError when the files disagree on where it is."""
    entry = best_known.get((search.object, search.rim_index))
    if entry is None:
        return None
    if np.max(np.abs(np.subtract(entry.rim_point, search.rim_point))) > RIM_POINT_TOLERANCE:
        raise InputError(f"best-known file: {search.object} rim {search.rim_index} is at {list(entry.rim_point)} "
                         f"but the sweep searched {list(search.rim_point)}; it was made for other rim points")
    return entry


def comparison_rows(searches: Sequence[RimSearch], best_known: dict[tuple[str, int], BestKnownPoint],
                    group_by: str = "object") -> list[dict[str, Any]]:
    """One row per (object, method), or per method over every object with `group_by="all"`.

    Columns: searches (runs x rim points), evaluations, success rate, rim-grasp rate, median best epsilon
    (of the best-objective grasp, as the run summaries report), median evaluations to the first success
    and to the first rim grasp (over the searches that found one), and against the best-known file:
    `matched_best_known` (share of searches whose best objective reaches the best known one), median
    objective gap (best known minus found: negative when the method beat the yardstick) and median
    epsilon share (found / best known, over rim points whose best known epsilon is > 0).
    """
    groups: dict[tuple[str, str], list[RimSearch]] = {}
    for search in searches:
        key = ("all" if group_by == "all" else search.object, search.method)
        groups.setdefault(key, []).append(search)
    rows = []
    for (object_name, method), members in groups.items():
        success = [search.first(np.array(search.statuses) == "success") for search in members]
        rim_grasp = [search.first(is_rim_grasp(search.objectives)) for search in members]
        best_objectives = [float(search.objectives.max()) for search in members]
        best_epsilons = [float(search.epsilons[search.best_index]) for search in members]
        known = [known_entry(search, best_known) for search in members]
        gaps = [entry.best_objective - value for entry, value in zip(known, best_objectives) if entry]
        shares = [value / entry.best_epsilon for entry, value in zip(known, best_epsilons)
                  if entry and entry.best_epsilon > 0 and math.isfinite(value)]
        rows.append({
            "object": object_name, "method": method, "searches": len(members),
            "seeds": len({search.seed for search in members}),
            "evaluations": int(sum(search.objectives.size for search in members)),
            "success_rate": float(np.mean([hit is not None for hit in success])),
            "rim_grasp_rate": float(np.mean([hit is not None for hit in rim_grasp])),
            "median_best_epsilon": _median(best_epsilons),
            "median_best_objective": _median(best_objectives),
            "median_first_success": _median([hit for hit in success if hit is not None]),
            "median_first_rim_grasp": _median([hit for hit in rim_grasp if hit is not None]),
            "matched_best_known": float(np.mean([gap <= 1e-9 for gap in gaps])) if gaps else None,
            "median_objective_gap": _median(gaps),
            "median_epsilon_share": _median(shares),
        })
    rows.sort(key=lambda row: (row["object"], row["method"]))
    return rows


_COLUMNS = (("object", "object", "{}"), ("method", "method", "{}"), ("searches", "n", "{}"),
            ("success_rate", "success", "{:.0%}"), ("rim_grasp_rate", "rim grasp", "{:.0%}"),
            ("median_best_epsilon", "median eps", "{:.4f}"),
            ("median_first_success", "evals to 1st success", "{:.0f}"),
            ("median_first_rim_grasp", "evals to 1st rim grasp", "{:.0f}"),
            ("matched_best_known", "reached best known", "{:.0%}"),
            ("median_objective_gap", "objective gap", "{:.3f}"),
            ("median_epsilon_share", "eps share of best known", "{:.0%}"))


def markdown_table(rows: Sequence[dict[str, Any]]) -> str:
    """The rows as a Markdown table ('-' where a value does not exist, e.g. no success found)."""
    lines = ["| " + " | ".join(title for _, title, _ in _COLUMNS) + " |",
             "|" + "|".join("---" for _ in _COLUMNS) + "|"]
    for row in rows:
        cells = ["-" if row[key] is None else form.format(row[key]) for key, _, form in _COLUMNS]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def best_so_far_figure(searches: Sequence[RimSearch],
                       best_known: dict[tuple[str, int], BestKnownPoint] | None = None,
                       panel_of: Callable[[RimSearch], str] = operator.attrgetter("object")) -> plt.Figure:
    """Median best-so-far objective vs evaluations per method, one panel per object (complete searches).

    `panel_of` names a search's panel (its object by default; a pooled study passes the object without
    its folder, so that one panel gathers an object's searches from every split). With `best_known`, a
    last panel shows the median gap to the best known objective over every object (log scale; a search
    that beat the yardstick counts as a gap of 1e-3, the floor of the axis).
    """
    budget = min(search.budget for search in searches)
    objects = sorted({panel_of(search) for search in searches})
    methods = sorted({search.method for search in searches})
    panels = len(objects) + (best_known is not None)
    columns = min(3, panels)
    rows = math.ceil(panels / columns)
    figure, axes = plt.subplots(rows, columns, figsize=(3.6 * columns, 2.8 * rows), squeeze=False)
    evaluations = np.arange(1, budget + 1)
    for axis, object_name in zip(axes.flat, objects):
        for method in methods:
            curves = [search.best_so_far[:budget] for search in searches
                      if panel_of(search) == object_name and search.method == method and search.complete]
            if curves:
                axis.plot(evaluations, np.median(curves, axis=0), label=f"{method} ({len(curves)})", linewidth=1.2)
        axis.axhline(RIM_GRASP_OBJECTIVE, color="grey", linewidth=0.6, linestyle=":")
        axis.set_title(object_name, fontsize=9)
        axis.set_ylabel("median best objective", fontsize=8)
    if best_known is not None:
        axis = axes.flat[len(objects)]
        for method in methods:
            gaps = [np.maximum(entry.best_objective - search.best_so_far[:budget], 1e-3)
                    for search in searches if search.method == method and search.complete
                    and (entry := known_entry(search, best_known)) is not None]
            if gaps:
                axis.plot(evaluations, np.median(gaps, axis=0), label=method, linewidth=1.2)
        axis.set_yscale("log")
        axis.set_title("all objects: gap to best known", fontsize=9)
        axis.set_ylabel("median objective gap", fontsize=8)
    for axis in axes.flat[:panels]:
        axis.set_xscale("log")
        axis.set_xlabel("evaluations", fontsize=8)
        axis.tick_params(labelsize=7)
    for axis in axes.flat[panels:]:
        axis.set_visible(False)
    axes.flat[0].legend(fontsize=6, loc="lower right")
    figure.tight_layout()
    return figure

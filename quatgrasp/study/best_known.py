"""`quatgrasp best-known`: the best grasp a much larger search finds at each rim point of some configs.

Per (object, rim point): a super-Fibonacci grid of about N rotations over SO(3), then a pattern search
from its best few grid points with M more evaluations. The result is the yardstick of the comparison:
each optimiser's best at 300 evaluations is set against it (`quatgrasp.study.tables`). It is an
estimate from below: a method may beat it, and the tables say so.
"""

from __future__ import annotations

import json
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from quatgrasp import RESULTS_VERSION
from quatgrasp.errors import InputError
from quatgrasp.experiment.config import config_digest, load_config
from quatgrasp.experiment.execute import simulator_key
from quatgrasp.experiment.summary import git_hash, results_version_of
from quatgrasp.experiment.tasks import build_object, build_simulator, rim_points_of
from quatgrasp.geometry.so3 import covering_radius_bound, super_fibonacci_rotations
from quatgrasp.study.grid import refine_locally
from quatgrasp.workers import Worker, make_executor

BEST_KNOWN_KIND = "quatgrasp.best_known"
#: The config sections the simulator and the rim points depend on: configs equal in these share a target.
TARGET_SECTIONS = ("object", "rim_points", "gripper", "sim")


@dataclass(frozen=True)
class BestKnownTask:
    """One rim point of one config, with the search sizes; picklable for worker processes."""

    config: dict[str, Any]
    rim_index: int
    rim_point: tuple[float, ...]
    grid: int
    refine: int
    starts: int
    seed: int


def targets_of(paths: Sequence[Path]) -> list[dict[str, Any]]:
    """The distinct resolved configs (by object, rim points, gripper and sim) of run configs or sweep files.

    A sweep file contributes each of its runs; runs that differ only in the optimiser are one target.
    """
    from quatgrasp.sweep.spec import load_sweep

    targets: dict[str, dict[str, Any]] = {}
    for path in paths:
        path = Path(path)
        if not path.is_file():
            raise InputError(f"{path}: no such config or sweep file")
        raw = yaml.safe_load(path.read_text(encoding="utf-8"))
        if isinstance(raw, dict) and "matrix" in raw:
            configs = [plan.config.resolved() for plan in load_sweep(path).runs]
        else:
            configs = [load_config(path).resolved()]
        for config in configs:
            targets.setdefault(config_digest({key: config[key] for key in TARGET_SECTIONS}), config)
    names = [config["name"] for config in targets.values()]
    duplicated = sorted({name for name in names if names.count(name) > 1})
    if duplicated:
        raise InputError(f"configs named {', '.join(duplicated)} differ in object, rim points, gripper or sim; "
                         "give each a distinct name so their rim points can be told apart")
    return list(targets.values())


def tasks_of(targets: Sequence[dict[str, Any]], grid: int, refine: int, starts: int = 3,
             seed: int = 0) -> list[BestKnownTask]:
    """One task per rim point of every target (the same rim points its runs use)."""
    if grid < 1:
        raise InputError(f"--grid: must be at least 1, got {grid}")
    if refine < 0:
        raise InputError(f"--refine: must be 0 or more, got {refine}")
    tasks = []
    for config in targets:
        points = rim_points_of(config, build_object(config))
        tasks.extend(BestKnownTask(config, index, tuple(float(v) for v in point), grid, refine, starts, seed)
                     for index, point in enumerate(points))
    return tasks


def run_best_known_task(task: BestKnownTask, worker: Worker) -> dict[str, Any]:
    """Evaluate the grid at one rim point, refine around its best `starts` points, return the best found.

    The simulator is the worker's for this object, gripper and sim settings, reused across rim points.
    """
    started = time.perf_counter()
    simulator = worker.cached(simulator_key(task.config), lambda: build_simulator(task.config))
    point = np.asarray(task.rim_point)
    grid = super_fibonacci_rotations(task.grid)
    results = [simulator.evaluate(point, q) for q in grid]
    best = {"objective": -np.inf}
    best_success_epsilon = None

    def consider(q: np.ndarray, result) -> float:
        nonlocal best, best_success_epsilon
        if result.objective > best["objective"]:
            best = {"objective": float(result.objective), "epsilon": float(result.epsilon),
                    "status": result.status, "quaternion": [float(v) for v in q]}
        if result.status == "success" and (best_success_epsilon is None or result.epsilon > best_success_epsilon):
            best_success_epsilon = float(result.epsilon)
        return float(result.objective)

    values = np.array([consider(q, result) for q, result in zip(grid, results)])
    grid_best = best["objective"]
    order = np.argsort(-values, kind="stable")[: task.starts]
    _, _, refined = refine_locally(lambda q: consider(q, simulator.evaluate(point, q)), grid[order],
                                   values[order], task.refine, covering_radius_bound(task.grid),
                                   np.random.default_rng([task.seed, task.rim_index]))
    return {"object": task.config["name"], "rim_index": task.rim_index, "rim_point": list(task.rim_point),
            "best_objective": best["objective"], "best_epsilon": best["epsilon"], "status": best["status"],
            "best_quaternion": best["quaternion"], "best_success_epsilon": best_success_epsilon,
            "grid_best_objective": grid_best, "success_share_on_grid": float(
                np.mean([result.status == "success" for result in results])),
            "evaluations": task.grid + refined, "wall_time_s": time.perf_counter() - started}


def best_known(paths: Sequence[Path], out: Path, grid: int = 5000, refine: int = 300, starts: int = 3,
               jobs: int | None = None, echo=print) -> dict[str, Any]:
    """Run every rim point of the given configs in parallel processes and write the results file (JSON)."""
    tasks = tasks_of(targets_of(paths), grid, refine, starts)
    started = time.perf_counter()
    points: list[dict[str, Any] | None] = [None] * len(tasks)
    with make_executor(jobs) as executor:
        echo(f"best-known: {len(tasks)} rim points x ({grid} grid + {refine} refinement) evaluations "
             f"on {executor.workers} worker(s)")
        for done, (index, result) in enumerate(executor.map_unordered(run_best_known_task, tasks), start=1):
            points[index] = result
            echo(f"[{done}/{len(tasks)}] {result['object']} rim {result['rim_index']}: best objective "
                 f"{result['best_objective']:.4f}, epsilon {result['best_epsilon']:.4g} ({result['status']}) "
                 f"in {result['wall_time_s']:.0f} s")
    document = {"kind": BEST_KNOWN_KIND, "results_version": RESULTS_VERSION, "grid": grid, "refine": refine, "starts": starts,
                "grid_covering_radius_bound_deg": float(np.degrees(covering_radius_bound(grid))),
                "wall_time_s": time.perf_counter() - started, "git": git_hash(), "points": points}
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(document, indent=1) + "\n", encoding="utf-8")
    return document


def _read_document(path: Path) -> dict[str, Any]:
    """A best-known file's whole document; InputError naming the file when it is not one."""
    path = Path(path)
    try:
        document = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as error:
        raise InputError(f"{path}: cannot read a best-known file ({error})") from None
    if not isinstance(document, dict) or document.get("kind") != BEST_KNOWN_KIND:
        raise InputError(f"{path}: not a best-known file (written by `quatgrasp best-known`)")
    return document


def _entries(document: dict[str, Any]) -> dict[tuple[str, int], dict[str, Any]]:
    """A best-known document's entries by (object name, rim index)."""
    return {(entry["object"], int(entry["rim_index"])): entry for entry in document["points"]}


def read_best_known(path: Path) -> dict[tuple[str, int], dict[str, Any]]:
    """A best-known file as {(object name, rim index): entry}; InputError naming the file otherwise."""
    return _entries(_read_document(path))


def merge_best_known(paths: list[Path], results_version: int | None = None) -> dict[tuple[str, int], dict[str, Any]]:
    """Several best-known files as one yardstick: per rim point the entry with the highest best objective.

    Searches of different grids miss different narrow feasible windows (a 5,000-rotation grid is not a
    superset of a 1,500-rotation one), so the best known grasp of a rim point is the best any of them found.
    Entries for the same rim point must agree on where it is (InputError naming both files otherwise).
    With `results_version` (the compared runs'), a file made with another results version (1 when it does
    not say) is an InputError naming it: its objectives come from other physics or scoring.
    """
    if not paths:
        raise InputError("--best-known: give at least one best-known file")
    merged: dict[tuple[str, int], dict[str, Any]] = {}
    source: dict[tuple[str, int], Path] = {}
    for path in paths:
        document = _read_document(path)
        version = results_version_of(document, path)
        if results_version is not None and version != results_version:
            raise InputError(f"{path}: made with results version {version}, but the sweep's runs are results "
                             f"version {results_version}; make a new one with `quatgrasp best-known` (or compare "
                             "a sweep of the same version)")
        for key, entry in _entries(document).items():
            known = merged.get(key)
            if known is not None and np.max(np.abs(np.subtract(known["rim_point"], entry["rim_point"]))) > 1e-6:
                raise InputError(f"{path}: {key[0]} rim {key[1]} is at {entry['rim_point']}, but "
                                 f"{source[key]} has it at {known['rim_point']}")
            if known is None or entry["best_objective"] > known["best_objective"]:
                merged[key], source[key] = entry, Path(path)
    return merged

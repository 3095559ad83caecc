"""A run's summary (summary.json, written by `quatgrasp.experiment.folders`): per rim point the best grasp
found (what a robot needs), plus provenance of the run."""

from __future__ import annotations

import dataclasses
import platform
import subprocess
from collections.abc import Sequence
from importlib import metadata
from pathlib import Path
from typing import Any

from quatgrasp import RESULTS_VERSION, __version__
from quatgrasp.errors import InputError
from quatgrasp.experiment.config import config_digest
from quatgrasp.records import AnswerRecord, EvaluationRecord, RimSummary, RunSummary
_PACKAGES = ("mujoco", "numpy", "scipy", "trimesh", "mcap", "pydantic")


def _versions() -> dict[str, str | None]:
    """Versions of quatgrasp, Python and the packages that decide the numbers."""
    versions: dict[str, str | None] = {"quatgrasp": __version__, "python": platform.python_version()}
    for package in _PACKAGES:
        try:
            versions[package] = metadata.version(package)
        except metadata.PackageNotFoundError:
            versions[package] = None
    return versions


def git_hash() -> str | None:
    """The commit of the quatgrasp checkout (suffixed '-dirty' with local changes), or None if not a checkout."""
    source = Path(__file__).resolve().parent
    try:
        commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=source, capture_output=True, text=True,
                                timeout=5, check=True).stdout.strip()
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], cwd=source,
                               capture_output=True, text=True, timeout=5, check=True).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return None
    return f"{commit}-dirty" if dirty else commit


def results_version_of(document: dict[str, Any], source: Path | str) -> int:
    """The `results_version` a summary or best-known document records; 1 when it has none (every file made
    before the field existed is version 1). InputError naming `source` when it is not a positive integer."""
    version = document.get("results_version", 1)
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise InputError(f"{source}: results_version must be a positive integer, got {version!r}")
    return version


def best_record(records: Sequence[EvaluationRecord]) -> EvaluationRecord | None:
    """The evaluation of highest objective (the earliest iteration on ties), None if there is none."""
    ordered = sorted(records, key=lambda record: record.iteration)
    return max(ordered, key=lambda record: record.objective, default=None)


def made_for(answer: AnswerRecord, records: Sequence[EvaluationRecord]) -> bool:
    """Whether an answer was made for this search: each of its candidates (a turned one aside) is one of
    `records`, the same iteration at the same orientation."""
    orientations = {record.iteration: record.quaternion for record in records}
    return all(orientations.get(candidate.iteration) == candidate.quaternion
               for candidate in answer.candidates if candidate.turned_from is None)


def summarize_rim_point(rim_index: int, point: Sequence[float] | None, records: Sequence[EvaluationRecord],
                        wall_time_s: float, answer: AnswerRecord | None = None, budget: int | None = None,
                        kinematic_evaluations: int = 0) -> RimSummary:
    """The summary of one rim point's evaluations: best (earliest on ties), the simulated grasps it took to
    reach the first success (what the budget counts; iterations also number screened and model-answered
    orientations), simulated and screened counts (and whether the screen limit ended the search), how many
    orientations the guide put to the kinematic grasp model, and its answer: the raced candidates (without
    their trials), the recommended one and its study (none when the stage is off, not yet run, or made for
    another search)."""
    from quatgrasp.optim.state import screen_limit

    ordered = sorted(records, key=lambda record: record.iteration)
    screened = sum(1 for record in ordered if record.screened)
    told = (ordered[-1].iteration - len(ordered)) if ordered else 0  # iterations the guide's model answered
    best = best_record(ordered)
    if answer is not None and (best is None or not made_for(answer, ordered)):
        answer = None
    simulated = (record for record in ordered if not record.screened)
    first_success = next((count for count, record in enumerate(simulated, 1) if record.status == "success"), None)
    return RimSummary(
        rim_index=rim_index, point=tuple(float(value) for value in point) if point else None,
        best_quaternion=best.quaternion if best else None, best_objective=best.objective if best else None,
        best_epsilon=best.epsilon if best else None, best_volume=best.reported_volume() if best else None,
        status=best.status if best else None, best_iteration=best.iteration if best else None,
        evaluations=len(ordered) - screened, screened=screened,
        screen_limit_reached=budget is not None and screened >= screen_limit(budget, told),
        kinematic_evaluations=int(kinematic_evaluations), first_success=first_success,
        wall_time_s=float(wall_time_s), best_grasp=best.grasp() if best else None,
        robustness=answer.study.without_samples() if answer else None,
        candidates=tuple(dataclasses.replace(candidate, samples=()) for candidate in answer.candidates)
        if answer else (),
        recommended=answer.recommended if answer else None,
        answer_simulations=answer.simulations if answer else 0)


def summarize(config_resolved: dict[str, Any], records: Sequence[EvaluationRecord],
              rim_points: Sequence[Sequence[float]], complete: bool, wall_times: Sequence[float],
              elapsed_s: float | None = None, answers: dict[int, AnswerRecord] | None = None,
              kinematic: dict[int, int] | None = None) -> RunSummary:
    """The whole run's summary: one entry per rim point (in order) plus config digest, results version
    (quatgrasp.RESULTS_VERSION), package versions and git hash.

    `wall_times` are per rim point (they overlap when rim points run in parallel); `elapsed_s` is the
    run's own wall-clock time (the last session's, for a resumed run), their sum when not given.
    `answers` maps rim index to its answer (MCAP topic /quatgrasp/answer), `kinematic` to the number of its
    kinematic-model records (topic /quatgrasp/kinematic).
    """
    answers = answers or {}
    kinematic = kinematic or {}
    optimizer = config_resolved["optimizer"]
    by_rim: dict[int, list[EvaluationRecord]] = {index: [] for index in range(len(rim_points))}
    for record in records:
        by_rim.setdefault(record.rim_index, []).append(record)
    return RunSummary(
        name=config_resolved["name"], config_digest=config_digest(config_resolved), method=optimizer["method"],
        budget=optimizer["budget"], seed=optimizer["seed"], results_version=RESULTS_VERSION,
        complete=bool(complete), evaluations=sum(1 for record in records if not record.screened),
        screened=sum(1 for record in records if record.screened),
        kinematic_evaluations=sum(kinematic.values()),
        wall_time_s=float(sum(wall_times) if elapsed_s is None else elapsed_s),
        rim_points=tuple(summarize_rim_point(index, point, by_rim[index], wall_times[index], answers.get(index),
                                             budget=int(optimizer["budget"]),
                                             kinematic_evaluations=kinematic.get(index, 0))
                         for index, point in enumerate(rim_points)),
        versions=_versions(), git=git_hash())

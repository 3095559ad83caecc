"""Run a sweep: every (run, rim point) is one task on an executor; the parent writes every run folder.

Each run is a normal run folder (`config.yaml`, `evaluations.mcap`, `summary.json`), so `quatgrasp report`
and `quatgrasp run --resume` work on it. A run whose summary says `complete` is skipped; an interrupted run
is resumed: its salvaged evaluations are replayed (not simulated again) and the log is rewritten with the
salvaged plus the new records, renamed into place at the end, exactly as `quatgrasp run --resume` does.
A run folder made with another results version (quatgrasp.RESULTS_VERSION) is neither skipped nor resumed:
the sweep refuses it before writing anything.
"""

from __future__ import annotations

import json
import os
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from quatgrasp import RESULTS_VERSION
from quatgrasp.experiment.config import config_digest, location_free
from quatgrasp.experiment.execute import execute
from quatgrasp.experiment.folders import RunEntry, RunFolder, SweepFolder
from quatgrasp.experiment.run_state import RunSession, check_results_version, run_results_version
from quatgrasp.experiment.runner import prepare
from quatgrasp.sweep.spec import RunPlan, SweepSpec
from quatgrasp.workers import Executor

#: The config sections the rim points depend on (with the simulator's, for the up-front checks).
_PREPARE_SECTIONS = ("object", "rim_points", "gripper", "sim")


def check_results_versions(spec: SweepSpec, sweep_dir: Path) -> None:
    """InputError naming the first run folder of the sweep made with another results version.

    Its evaluations differ from what this quatgrasp would make for the same config and seed, so it can be
    neither skipped as finished nor resumed; checked before anything is written.
    """
    for plan in spec.runs:
        folder = Path(sweep_dir) / plan.name
        if folder.is_dir():
            check_results_version(folder, "move that folder away or choose another --out for the sweep")


def run_state(folder: Path, plan: RunPlan) -> str:
    """What a run's folder holds, in words: finished, partial (with its logged evaluations), new, or
    made with another results version (which the sweep refuses)."""
    version = run_results_version(folder) if folder.is_dir() else None
    if version is not None and version != RESULTS_VERSION:
        return (f"results version {version}, this quatgrasp makes {RESULTS_VERSION}: the sweep refuses it; "
                "move it away")
    run = RunFolder(folder)
    if run.is_finished():
        return "finished"
    if not run.has_log():
        return "new"
    logged = len(run.read_evaluations()[0])
    budget = plan.config.resolved()["optimizer"]["budget"]
    return f"partial: {logged} evaluations logged (budget {budget} per rim point); the next sweep resumes it"


@dataclass(frozen=True)
class SweepRun:
    """A run being executed: its plan and its session (replay, kept studies, outcomes, log, summary)."""

    plan: RunPlan
    session: RunSession


@dataclass(frozen=True)
class SweepProgress:
    """Counts of the sweep's runs by what this session did with them."""

    skipped: list[str]
    finished: list[str]
    incomplete: list[str]


def entries_of(spec: SweepSpec, sweep_dir: Path) -> list[RunEntry]:
    """The results' view of the sweep's runs (name, matrix values, folder)."""
    return [RunEntry(plan.name, plan.matrix_values, Path(sweep_dir) / plan.name) for plan in spec.runs]


def adopt_renamed_runs(spec: SweepSpec, sweep_dir: Path, echo: Callable[[str], None] = lambda line: None) -> list[str]:
    """Rename run folders that an earlier sweep named differently for the same config; return the new names.

    Run names end in the config digest, and the digest of quatgrasp before it became location-free hashed
    absolute paths. A run listed in the folder's sweep.yaml with the same matrix values as one of `spec`,
    whose config.yaml is the same config (paths compared by what they point to), is that run under its old
    name: it is renamed, so its work is kept instead of being done again. Call before `write_sweep_file`.
    """
    folder = SweepFolder(sweep_dir)
    if not folder.is_sweep():
        return []
    earlier = {json.dumps(entry.matrix_values, sort_keys=True): entry for entry in folder.read().runs}
    adopted = []
    for plan in spec.runs:
        entry = earlier.get(json.dumps(plan.matrix_values, sort_keys=True))
        target = folder.run(plan.name).path
        if entry is None or entry.name == plan.name or target.exists() or not entry.folder.is_dir():
            continue
        config = entry.run.read_config()
        if config is None or location_free(config) != location_free(plan.config.resolved()):
            continue
        os.replace(entry.folder, target)
        adopted.append(plan.name)
        echo(f"{entry.name}: the same run as {plan.name} under its earlier name; renamed")
    return adopted


def write_sweep_file(spec: SweepSpec, sweep_dir: Path, overrides: Sequence[str]) -> Path:
    """Record what this sweep folder holds: the sweep file, its expansion and every run's overrides.

    Sweep files that share a name and matrix axes are parts of one sweep (the fourth split's core, its peers,
    its lift check): the runs an earlier part left in the folder stay listed after this part's, so that a
    study or a report of the folder sees all of them (`runs_of_earlier_parts` names them). Refuses
    (InputError, nothing written) a folder whose runs were made with another results version.
    """
    check_results_versions(spec, sweep_dir)
    planned = {plan.name for plan in spec.runs}
    earlier = []
    folder = SweepFolder(sweep_dir)
    if folder.is_sweep():
        before = folder.read()
        if before.name == spec.name and before.axes == spec.axes:
            earlier = [run for run in before.document["runs"]
                       if run["run"] not in planned and folder.run(str(run["run"])).has_log()]
    document = {
        "name": spec.name,
        "sweep_file": str(spec.path),
        "bases": [str(base) for base in spec.bases],
        "matrix": spec.matrix,
        "set": spec.settings,
        "command_line_set": list(overrides),
        "axes": spec.axes,
        "runs": [{"run": plan.name, "matrix_values": plan.matrix_values, "base": str(plan.base),
                  "overrides": list(plan.overrides), "config_digest": plan.digest} for plan in spec.runs] + earlier,
    }
    if earlier:
        document["runs_of_earlier_parts"] = [str(run["run"]) for run in earlier]
    return folder.write(document)


def _prepare_runs(plans: Sequence[RunPlan], sweep_dir: Path) -> list[SweepRun]:
    """Check every pending run end to end (object, gripper, rim points) and load what it can replay.

    Runs sharing an object, gripper and rim-point settings are checked once. Nothing is written for a
    run until all of them passed, so a bad run fails the sweep before any work starts.
    """
    prepared: dict[str, np.ndarray] = {}
    runs = []
    for plan in plans:
        resolved = plan.config.resolved()
        key = config_digest({section: resolved[section] for section in _PREPARE_SECTIONS})
        if key not in prepared:
            prepared[key] = prepare(plan.config).rim_points
        run = SweepFolder(sweep_dir).run(plan.name)
        salvaged, studies = run.salvage()
        runs.append(SweepRun(plan, RunSession(run.path, resolved, prepared[key], salvaged, studies,
                                              resuming=run.has_log())))
    return runs


def run_sweep(spec: SweepSpec, sweep_dir: Path, executor: Executor,
              echo: Callable[[str], None] = lambda line: None) -> SweepProgress:
    """Run every unfinished run of `spec` inside `sweep_dir` on `executor`; finished runs are skipped.

    Tasks go out run by run, so runs finish (and their folders become complete) in order; `echo` gets one
    line per finished run. On an error or Ctrl-C every open log is closed and its summary written as
    incomplete before the exception propagates, so the next invocation resumes those runs. A run folder
    made with another results version stops the sweep (InputError) before any work starts.
    """
    sweep_dir = Path(sweep_dir)
    check_results_versions(spec, sweep_dir)
    skipped = [plan.name for plan in spec.runs if RunFolder(sweep_dir / plan.name).is_finished()]
    pending = [plan for plan in spec.runs if plan.name not in set(skipped)]
    runs = _prepare_runs(pending, sweep_dir)
    for run in runs:
        run.session.folder.mkdir(parents=True, exist_ok=True)
        RunFolder(run.session.folder).write_config(run.session.resolved)

    by_session = {id(run.session): run for run in runs}
    total = len(spec.runs) - len(skipped)
    finished: list[str] = []
    incomplete: list[str] = []
    started = time.perf_counter()

    def announce(units: int) -> None:
        echo(f"sweep {spec.name}: {len(spec.runs)} runs, {len(skipped)} already finished, {len(runs)} to run "
             f"({units} rim-point tasks on {executor.workers} worker(s))")

    try:
        execute([run.session for run in runs], executor, on_start=announce,
                on_done=lambda session: _finish(by_session[id(session)], finished, incomplete, total, started, echo))
    finally:
        for run in runs:
            if not run.session.done or run.session.is_open:
                run.session.finish()
                if run.plan.name not in finished + incomplete:
                    incomplete.append(run.plan.name)
    return SweepProgress(skipped=skipped, finished=finished, incomplete=incomplete)


def _finish(run: SweepRun, finished: list[str], incomplete: list[str], total: int, started: float,
            echo: Callable[[str], None]) -> None:
    """Finish one run's folder and report it."""
    summary = run.session.finish()
    (finished if summary.complete else incomplete).append(run.plan.name)
    epsilons = ", ".join("-" if rim.best_epsilon is None else f"{rim.best_epsilon:.3g}" for rim in summary.rim_points)
    echo(f"[{len(finished) + len(incomplete)}/{total}] {run.plan.name} after {time.perf_counter() - started:.1f} s: "
         f"best epsilon per rim point {epsilons}")

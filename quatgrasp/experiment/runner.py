"""Run an experiment: a fresh run folder, rim points searched in parallel processes, one writer of the log.

Everything that can fail on bad input (config, mesh, decomposition, gripper, rim points) is checked before
the run folder is created, so a bad run leaves nothing behind. The rim points run as a sweep's do
(`quatgrasp.experiment.execute` on a `quatgrasp.workers` executor): the parent holds every rim point's
search and alone writes `evaluations.mcap`, flushing after each record, while the workers simulate the
grasps it asks for; a request whose worker dies is simulated again. `resume_run` salvages
an interrupted log, replays it and writes salvaged plus new records to a new file, renamed into place.
Each rim point's robustness study (its best grasp under perturbation) follows its search, its parts
spread over the workers; the parent logs it on /quatgrasp/robustness, and a resume reuses the logged one.
"""

from __future__ import annotations

import contextlib
import secrets
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from quatgrasp.errors import InputError
from quatgrasp.experiment.config import Config, load_config
from quatgrasp.experiment.execute import execute, simulator_for
from quatgrasp.experiment.folders import CONFIG_FILE, LOG_FILE, RunFolder
from quatgrasp.experiment.pool import workers_for
from quatgrasp.experiment.run_state import RunSession, check_results_version, simulated_count
from quatgrasp.records import EvaluationRecord
from quatgrasp.workers import Executor


__all__ = ["CONFIG_FILE", "LOG_FILE", "Prepared", "RunInterrupted", "RunProgress", "new_run_dir",
           "prepare", "resume_run", "run_experiment"]


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run, raised after the log is closed; `run_dir` is the folder to resume."""

    def __init__(self, run_dir: Path) -> None:
        super().__init__(str(run_dir))
        self.run_dir = run_dir


class RunProgress(Protocol):
    """Receives progress of a run: its folder, the budget and done count per rim point, then each new record."""

    def start(self, run_dir: Path, totals: dict[int, int], done: dict[int, int]) -> None:
        """Called once before any work (the folder already holds config.yaml), with the run folder and the
        budget and already logged evaluations per rim point."""

    def update(self, record: dict[str, Any]) -> None:
        """Called for each new evaluation record, after it is in the log."""

    def close(self) -> None:
        """Called once at the end (also after errors and Ctrl-C)."""


@dataclass(frozen=True)
class Prepared:
    """A config checked end to end: its resolved dict, its object and the object's rim points."""

    resolved: dict[str, Any]
    grasp_object: Any
    rim_points: np.ndarray


def prepare(config: Config) -> Prepared:
    """Load the object (with its decomposition), the gripper and the rim points; InputError if any fails.

    The simulator built to check them stays in this thread's cache, where a run in this process finds it.
    """
    from quatgrasp.objects import object_from_config, rim_points_from_config

    resolved = config.resolved()
    grasp_object = object_from_config(resolved["object"])
    simulator_for(resolved, grasp_object)  # kept: a run in this process uses it
    return Prepared(resolved, grasp_object, rim_points_from_config(resolved["rim_points"], grasp_object))


def new_run_dir(out_dir: Path, name: str) -> Path:
    """Create `out_dir/<name>-<UTC time>-<6 hex>`; never an existing folder, even for runs in one second."""
    out_dir = Path(out_dir)
    try:
        out_dir.mkdir(parents=True, exist_ok=True)
    except OSError as error:
        raise InputError(f"--out {out_dir}: cannot create the folder ({error.strerror})") from error
    while True:
        run_dir = out_dir / f"{name}-{time.strftime('%Y%m%d-%H%M%S', time.gmtime())}-{secrets.token_hex(3)}"
        try:
            run_dir.mkdir()
            return run_dir
        except FileExistsError:
            continue


def _run(run_dir: Path, prepared: Prepared, salvaged: Sequence[dict[str, Any]], executor: Executor,
         progress: RunProgress | None, salvaged_robustness: Sequence[dict[str, Any]] = (),
         resuming: bool = False) -> None:
    """Search every rim point on `executor`, writing salvaged then new records to the log and then summary.json.

    The bookkeeping (what is replayed, which salvaged studies are kept, the `.resuming` copy when
    `resuming`, completeness, wall times) is `RunSession`'s, and the execution `execute`'s: both are the
    sweep's too.
    """
    started = time.perf_counter()
    session = RunSession(run_dir, prepared.resolved, prepared.rim_points, salvaged, salvaged_robustness, resuming)
    tasks = session.tasks()
    if progress is not None:
        progress.start(run_dir, {task.rim_index: session.budget for task in tasks},
                       {task.rim_index: simulated_count(task.replay) for task in tasks})
    def on_record(_session: RunSession, record: Any) -> None:
        if progress is not None and isinstance(record, EvaluationRecord):  # the bars count evaluations
            progress.update(record)

    try:
        session.open()
        execute([session], executor, on_record=on_record)
    finally:
        if progress is not None:
            progress.close()
        session.finish(time.perf_counter() - started)


def _workers(executor: Executor | None, jobs: int | None, scheduler: str | None):
    """`executor` as it is (its owner closes it), or new workers for `jobs` / `scheduler`, closed after the run."""
    return contextlib.nullcontext(executor) if executor is not None else workers_for(jobs, scheduler)


def run_experiment(config: Config, out_dir: Path, jobs: int | None = None,
                   progress: RunProgress | None = None, scheduler: str | None = None,
                   executor: Executor | None = None) -> Path:
    """Run `config` in a new folder inside `out_dir` and return that folder (also after Ctrl-C, via raise).

    The grasps are simulated on `executor` when given (workers the caller started early, see
    `quatgrasp.experiment.pool`), else on new workers for `jobs` or `scheduler`.
    """
    with _workers(executor, jobs, scheduler) as executor:
        prepared = prepare(config)
        run_dir = new_run_dir(out_dir, config.name)
        RunFolder(run_dir).write_config(prepared.resolved)
        try:
            _run(run_dir, prepared, (), executor, progress)
        except KeyboardInterrupt:
            raise RunInterrupted(run_dir) from None
    return run_dir


def resume_run(run_dir: Path, jobs: int | None = None, progress: RunProgress | None = None,
               scheduler: str | None = None, executor: Executor | None = None) -> Path:
    """Finish an interrupted run in place: replay the salvaged log, continue, rename the new log into place.

    A run made with another results version is refused before anything is written: its evaluations
    would differ from new ones for the same config and seed. `executor` as in `run_experiment`.
    """
    run = RunFolder(run_dir)
    if not run.config_file.is_file():
        raise InputError(f"--resume {run_dir}: not a run folder (no {CONFIG_FILE})")
    check_results_version(run.path, f"start it again as a new run: quatgrasp run {run.config_file}")
    config = load_config(run.config_file)
    # A resume killed in turn leaves its unfinished new file beside the old log: salvage both.
    salvaged, studies = run.salvage()
    with _workers(executor, jobs, scheduler) as executor:
        prepared = prepare(config)
        try:
            _run(run.path, prepared, salvaged, executor, progress, studies, resuming=True)
        except KeyboardInterrupt:
            raise RunInterrupted(run.path) from None
    return run.path

"""Run an experiment: a fresh run folder, rim points searched in parallel processes, one writer of the log.

Everything that can fail on bad input (config, mesh, decomposition, gripper, rim points) is checked before
the run folder is created, so a bad run leaves nothing behind. Workers send their evaluation records back
through a queue; the parent alone writes `evaluations.mcap`, flushing after each one. `resume_run` salvages
an interrupted log, replays it and writes salvaged plus new records to a new file, renamed into place.
Each rim point's robustness study (its best grasp under perturbation) runs in the same worker after the
search; the parent logs it on /quatgrasp/robustness, and a resume reuses the logged one.
"""

from __future__ import annotations

import json
import multiprocessing
import os
import queue
import secrets
import signal
import sys
import threading
import time
from collections import Counter
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import yaml

from quatgrasp.errors import InputError
from quatgrasp.experiment.config import Config, load_config
from quatgrasp.experiment.log import read_evaluations, read_robustness
from quatgrasp.experiment.run_state import LOG_FILE, RESUME_SUFFIX, RunSession, check_results_version
from quatgrasp.experiment.tasks import RimOutcome, RimTask, build_object, build_simulator, rim_points_of, run_rim_task

CONFIG_FILE = "config.yaml"
# How long the parent waits on the record queue before checking on its workers (seconds).
POLL_INTERVAL_S = 0.05
# prctl option: the signal a Linux process receives when its parent dies (<linux/prctl.h>).
PR_SET_PDEATHSIG = 1

__all__ = ["CONFIG_FILE", "LOG_FILE", "Prepared", "RunInterrupted", "RunProgress", "build_simulator", "new_run_dir",
           "prepare", "resume_run", "run_experiment"]


class RunInterrupted(KeyboardInterrupt):
    """Ctrl-C during a run, raised after the log is closed; `run_dir` is the folder to resume."""

    def __init__(self, run_dir: Path) -> None:
        super().__init__(str(run_dir))
        self.run_dir = run_dir


class RunProgress(Protocol):
    """Receives progress of a run: the budget and done count per rim point, then each new record."""

    def start(self, totals: dict[int, int], done: dict[int, int]) -> None:
        """Called once before any work, with budget and already logged evaluations per rim point."""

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
    """Load the object (with its decomposition), the gripper and the rim points; InputError if any fails."""
    resolved = config.resolved()
    grasp_object = build_object(resolved)
    build_simulator(resolved, grasp_object)
    return Prepared(resolved, grasp_object, rim_points_of(resolved, grasp_object))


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


def default_jobs() -> int:
    """One worker per core available to this process."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:
        return os.cpu_count() or 1


_worker_queue: Any = None
# The worker's simulator and the config it was built for: a pool worker runs several rim points of one run,
# and rebuilding (mesh, convex parts, scene, free-close recording: ~0.25 s) for each would be wasted.
_worker_simulator: tuple[str, Any] | None = None


def _start_worker(records: Any) -> None:
    """Pool initializer: keep the record queue; leave Ctrl-C to the parent; die with the parent (Linux).

    Without the parent-death signal a worker outlives a `kill -9` of the parent and simulates on for
    nobody; the parent alone writes the log, so nothing is lost by stopping it.
    """
    global _worker_queue
    _worker_queue = records
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    if sys.platform.startswith("linux"):
        import ctypes

        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM)


@contextmanager
def _sigint_ignored() -> Iterator[None]:
    """Ignore Ctrl-C while worker processes are spawned, so they inherit the ignore from birth."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _simulator_for(config: dict[str, Any]) -> Any:
    """This worker's simulator for `config`, built on its first rim task and reused by the next ones.

    Reuse changes no result: every episode starts from `mj_resetData` and the robustness study restores
    the frictions it perturbs (the records of the bundled example are identical either way).
    """
    global _worker_simulator
    key = json.dumps(config, sort_keys=True, default=str)
    if _worker_simulator is None or _worker_simulator[0] != key:
        _worker_simulator = (key, build_simulator(config))
    return _worker_simulator[1]


def _run_in_worker(task: RimTask) -> RimOutcome:
    """Run one rim task in a worker process, sending each new record to the parent as it is made."""
    return run_rim_task(task, emit=_worker_queue.put, simulator=_simulator_for(task.config))


def _execute(tasks: Sequence[RimTask], session: RunSession, jobs: int, progress: RunProgress | None,
             grasp_object: Any = None) -> None:
    """Run the tasks (in-process for one job, else a process pool); every new record goes to the session's log.

    `grasp_object`, the object already loaded for the run, spares the in-process path loading it again.
    """

    def accept(record: dict[str, Any]) -> None:
        session.log_record(record)
        if progress is not None:
            progress.update(record)

    if jobs <= 1 or len(tasks) <= 1:
        # the tasks of a run share one config
        simulator = build_simulator(tasks[0].config, grasp_object) if tasks else None
        for task in tasks:
            session.finish_rim(run_rim_task(task, emit=accept, simulator=simulator))
        return

    context = multiprocessing.get_context("spawn")
    records = context.Queue()
    with _sigint_ignored():
        pool = context.Pool(min(jobs, len(tasks)), initializer=_start_worker, initargs=(records,))
    with pool:
        running = {task.rim_index: (task, pool.apply_async(_run_in_worker, (task,))) for task in tasks}
        received: Counter[int] = Counter()

        def all_received() -> bool:
            return all(received[index] >= len(outcome.records) - len(running[index][0].replay)
                       for index, outcome in session.outcomes.items())

        while len(session.outcomes) < len(running) or not all_received():
            try:
                record = records.get(timeout=POLL_INTERVAL_S)
            except queue.Empty:
                pass
            else:
                accept(record)
                received[record["rim_index"]] += 1
            for index, (task, result) in running.items():
                if index not in session.outcomes and result.ready():
                    session.finish_rim(result.get())


def _run(run_dir: Path, prepared: Prepared, salvaged: Sequence[dict[str, Any]], jobs: int | None,
         progress: RunProgress | None, salvaged_robustness: Sequence[dict[str, Any]] = (),
         resuming: bool = False) -> None:
    """Search every rim point, writing salvaged then new records to the log and then summary.json.

    The bookkeeping (what is replayed, which salvaged studies are kept, the `.resuming` copy when
    `resuming`, completeness, wall times) is `RunSession`'s, shared with the sweep engine.
    """
    started = time.perf_counter()
    session = RunSession(run_dir, prepared.resolved, prepared.rim_points, salvaged, salvaged_robustness, resuming)
    tasks = session.tasks()
    if progress is not None:
        progress.start({task.rim_index: session.budget for task in tasks},
                       {task.rim_index: len(task.replay) for task in tasks})
    try:
        session.open()
        _execute(tasks, session, jobs or default_jobs(), progress, prepared.grasp_object)
    finally:
        if progress is not None:
            progress.close()
        session.finish(time.perf_counter() - started)


def run_experiment(config: Config, out_dir: Path, jobs: int | None = None,
                   progress: RunProgress | None = None) -> Path:
    """Run `config` in a new folder inside `out_dir` and return that folder (also after Ctrl-C, via raise)."""
    prepared = prepare(config)
    run_dir = new_run_dir(out_dir, config.name)
    partial_config = run_dir / (CONFIG_FILE + ".partial")
    partial_config.write_text(yaml.safe_dump(prepared.resolved, sort_keys=False), encoding="utf-8")
    os.replace(partial_config, run_dir / CONFIG_FILE)  # a resumable folder never holds half a config
    try:
        _run(run_dir, prepared, (), jobs, progress)
    except KeyboardInterrupt:
        raise RunInterrupted(run_dir) from None
    return run_dir


def resume_run(run_dir: Path, jobs: int | None = None, progress: RunProgress | None = None) -> Path:
    """Finish an interrupted run in place: replay the salvaged log, continue, rename the new log into place.

    A run made with another results version is refused before anything is written: its evaluations
    would differ from new ones for the same config and seed.
    """
    run_dir = Path(run_dir)
    config_path, log_path = run_dir / CONFIG_FILE, run_dir / LOG_FILE
    if not config_path.is_file():
        raise InputError(f"--resume {run_dir}: not a run folder (no {CONFIG_FILE})")
    check_results_version(run_dir, f"start it again as a new run: quatgrasp run {config_path}")
    config = load_config(config_path)
    partial = log_path.with_name(LOG_FILE + RESUME_SUFFIX)
    # A resume killed in turn leaves its unfinished new file beside the old log: salvage both.
    salvaged = [record for path in (log_path, partial) if path.is_file() for record in read_evaluations(path)[0]]
    studies = [record for path in (log_path, partial) for record in read_robustness(path)]
    prepared = prepare(config)
    try:
        _run(run_dir, prepared, salvaged, jobs, progress, studies, resuming=True)
    except KeyboardInterrupt:
        raise RunInterrupted(run_dir) from None
    return run_dir

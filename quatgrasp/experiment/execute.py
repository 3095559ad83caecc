"""Run the rim points of one or more runs on an executor: the one path under `quatgrasp run` and `sweep`.

Every rim point still to search becomes one unit of work (`run_rim_job`) on a `quatgrasp.workers`
executor: in this process, local worker processes or a Dask cluster. The unit reuses its worker's
simulator for the same object, gripper and sim settings (across rim points and runs), and streams each
new evaluation record to this process, which alone writes every run's log (`RunSession`). A rim point whose
whole budget was salvaged from the log is a unit too: it replays without simulating, which checks that
the log belongs to this config (the optimiser must ask for exactly the logged orientations).
"""

from __future__ import annotations

import copy
import dataclasses
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from quatgrasp.experiment.config import PATH_KEYS, config_digest
from quatgrasp.experiment.run_state import RunSession
from quatgrasp.experiment.tasks import RimOutcome, RimTask, build_simulator, run_rim_task
from quatgrasp.resources import models_dir
from quatgrasp.workers import Executor, Worker, cached

#: The config sections a simulator depends on: configs sharing them share one simulator per worker.
SIMULATOR_SECTIONS = ("object", "gripper", "sim")

__all__ = ["RimJob", "SIMULATOR_SECTIONS", "execute", "localize_paths", "run_rim_job", "simulator_for",
           "simulator_key"]


@dataclass(frozen=True)
class RimJob:
    """A rim task and where the submitting machine keeps the bundled models (a worker's may be elsewhere)."""

    task: RimTask
    bundled_models: str


def simulator_key(config: dict[str, Any]) -> str:
    """What defines a config's simulator (object, gripper, sim settings), as a location-free digest."""
    return config_digest({section: config[section] for section in SIMULATOR_SECTIONS})


def simulator_for(config: dict[str, Any], grasp_object: Any = None) -> Any:
    """This thread's simulator for a resolved config, built on first use (from `grasp_object` if given).

    Reuse changes no result: every episode starts from `mj_resetData` and the robustness study restores
    the frictions it perturbs.
    """
    return cached(simulator_key(config), lambda: build_simulator(config, grasp_object))


def localize_paths(config: dict[str, Any], bundled_models: str) -> dict[str, Any]:
    """The config with paths into the submitter's bundled models folder moved into this machine's.

    A cluster worker has quatgrasp installed in its own place, so a bundled mesh's absolute path from the
    submitting machine may not exist there. Other paths (a user's meshes) must be the same on every worker,
    e.g. on a shared file system.
    """
    local = models_dir()
    moved = copy.deepcopy(config)
    for dotted in PATH_KEYS:
        section, key = dotted.split(".")
        value = moved.get(section, {}).get(key)
        if not isinstance(value, str) or Path(value).exists():
            continue
        try:
            relative = Path(value).relative_to(bundled_models)
        except ValueError:
            continue
        if (local / relative).exists():
            moved[section][key] = str(local / relative)
    return moved


def run_rim_job(job: RimJob, worker: Worker) -> RimOutcome:
    """Search one rim point on a worker with its cached simulator, streaming each new record."""
    config = localize_paths(job.task.config, job.bundled_models)
    simulator = worker.cached(simulator_key(config), lambda: build_simulator(config))
    return run_rim_task(dataclasses.replace(job.task, config=config), emit=worker.emit, simulator=simulator)


def execute(sessions: Sequence[RunSession], executor: Executor,
            on_record: Callable[[RunSession, dict[str, Any]], None] | None = None,
            on_done: Callable[[RunSession], None] | None = None,
            on_start: Callable[[int], None] | None = None) -> None:
    """Search every rim point of `sessions` still to do on `executor`, writing records as they stream in.

    Units go out session by session, so runs finish in order. `on_record(session, record)` follows each
    new record into its log, `on_done(session)` each session once its rim points all have their outcome
    (the caller finishes it), `on_start(units)` says how many units go out. An error or
    Ctrl-C propagates at once; the caller finishes the sessions (their logs close incomplete).
    """
    jobs: list[RimJob] = []
    owners: list[RunSession] = []
    bundled = str(models_dir())
    for session in sessions:
        for task in session.tasks():
            jobs.append(RimJob(task, bundled))
            owners.append(session)
    if on_start is not None:
        on_start(len(jobs))

    def on_message(index: int, record: dict[str, Any]) -> None:
        owners[index].log_record(record)
        if on_record is not None:
            on_record(owners[index], record)

    for index, outcome in executor.map_unordered(run_rim_job, jobs, on_message):
        session = owners[index]
        session.accept(outcome)
        if session.done and on_done is not None:
            on_done(session)

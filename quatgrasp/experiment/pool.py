"""The workers a run or a sweep simulates on, made before anything heavy is imported.

A local worker process spends a second or more importing the simulator's modules. Started first thing,
its imports overlap the parent's own (the optimisers, the config schema, the object), instead of
beginning only once the parent is ready to hand out work. So this module imports nothing but the
executors: the command line imports it, starts the pool and only then loads the rest.
"""

from __future__ import annotations

from quatgrasp.workers import Executor, make_executor

#: What a worker process imports as it starts (`make_executor(preload=...)`): everything a unit needs to
#: build a simulator, so the imports overlap the parent's own set-up instead of delaying the first unit.
WORKER_MODULES = ("quatgrasp.experiment.execute", "quatgrasp.objects", "quatgrasp.sim")

__all__ = ["WORKER_MODULES", "workers_for"]


def workers_for(jobs: int | None, scheduler: str | None) -> Executor:
    """Where a run's or a sweep's grasps are simulated: this process for `jobs` 1, else local worker
    processes (default one per core) importing `WORKER_MODULES` as they start, or the Dask cluster at
    `scheduler`. Make it before loading the runs, so the workers start while this process loads them."""
    return make_executor(jobs, scheduler, preload=WORKER_MODULES)

"""Speed-up of the local executor: the same sweep of short runs with 1 worker and with 2 (or more).

    python -m quatgrasp.sweep.benchmark [--runs 8] [--budget 30] [--workers 1 2] [--repeat 3]

Each measurement runs into a fresh temporary folder, so nothing is skipped; the time covers the whole
sweep (worker start-up, every rim point, the parent writing the logs). The load average is printed beside
it because on a shared machine other processes take cores too.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

import yaml

from quatgrasp.resources import configs_dir
from quatgrasp.sweep.engine import run_sweep
from quatgrasp.sweep.spec import load_sweep
from quatgrasp.workers import LocalExecutor, Worker


@dataclass(frozen=True)
class Measurement:
    """Wall time of one sweep and the CPU time its parent and its worker processes used."""

    wall_s: float
    parent_cpu_s: float
    workers_cpu_s: float


def measure(runs: int, budget: int, workers: int, base: Path) -> Measurement:
    """Time a fresh sweep of `runs` seeds of `base` at `budget` on `workers` local processes."""
    children_before = resource.getrusage(resource.RUSAGE_CHILDREN)
    parent_before = time.process_time()
    with tempfile.TemporaryDirectory(prefix="quatgrasp-speedup-") as folder:
        started = time.perf_counter()
        sweep_file = Path(folder) / "speedup.yaml"
        sweep_file.write_text(yaml.safe_dump({
            "name": "speedup", "base": str(base), "matrix": {"optimizer.seed": list(range(runs))},
            "set": {"optimizer.budget": budget}}), encoding="utf-8")
        spec = load_sweep(sweep_file)
        with LocalExecutor(workers) as executor:
            run_sweep(spec, Path(folder) / "out", executor)
        wall = time.perf_counter() - started
    children_after = resource.getrusage(resource.RUSAGE_CHILDREN)
    workers_cpu = sum(getattr(children_after, key) - getattr(children_before, key) for key in ("ru_utime", "ru_stime"))
    return Measurement(wall, time.process_time() - parent_before, workers_cpu)


def spin(iterations: int, worker: Worker | None = None) -> int:
    """Pure CPU work in one process (no memory traffic, no I/O): the calibration task."""
    total = 0
    for step in range(iterations):
        total ^= step
    return total


def ideal_speedup(workers: int, iterations: int = 30_000_000) -> float:
    """What `workers` perfectly parallel processes gain on this machine right now (other load included)."""
    timings = []
    for count in (1, workers):
        with LocalExecutor(count) as executor:
            list(executor.map_unordered(spin, [1000] * count))          # workers started before timing
            started = time.perf_counter()
            list(executor.map_unordered(spin, [iterations] * workers))
            timings.append(time.perf_counter() - started)
    return timings[0] / timings[1]


def main() -> None:
    """Alternate the worker counts `--repeat` times; print each time and the speed-up of the fastest times.

    On a shared machine the fastest of several alternating measurements is the one least disturbed by other
    load; the spin-loop calibration beside each pair says how much parallelism the machine offered then.
    """
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--budget", type=int, default=30)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--base", type=Path, default=configs_dir() / "example.yaml")
    arguments = parser.parse_args()
    times: dict[int, list[float]] = {workers: [] for workers in arguments.workers}
    first = arguments.workers[0]
    for _ in range(arguments.repeat):
        for workers in arguments.workers:
            load = os.getloadavg()[0]
            result = measure(arguments.runs, arguments.budget, workers, arguments.base)
            times[workers].append(result.wall_s)
            print(f"{workers} worker(s): {result.wall_s:.1f} s wall for {arguments.runs} runs x budget "
                  f"{arguments.budget}; CPU: parent {result.parent_cpu_s:.1f} s, workers {result.workers_cpu_s:.1f} s "
                  f"(load average before: {load:.2f} on {os.cpu_count()} cores)", flush=True)
        for workers in arguments.workers[1:]:
            print(f"  spin loops on {workers} workers vs 1 right now: {ideal_speedup(workers):.2f}x", flush=True)
    for workers in arguments.workers[1:]:
        single, parallel = min(times[first]), min(times[workers])
        print(f"speed-up {workers} vs {first} worker(s), fastest of {arguments.repeat}: "
              f"{single / parallel:.2f}x ({single:.1f} s -> {parallel:.1f} s)")


if __name__ == "__main__":
    main()

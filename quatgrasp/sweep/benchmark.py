"""Speed-up of the local executor: the same sweep of short runs with 1 worker and with 2 (or more).

    python -m quatgrasp.sweep.benchmark [--runs 8] [--budget 30] [--workers 1 2]

Each measurement runs into a fresh temporary folder, so nothing is skipped; the time covers the whole
sweep (worker start-up, every rim point, the parent writing the logs). The load average is printed beside
it because on a shared machine other processes take cores too.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import yaml

from quatgrasp.resources import configs_dir
from quatgrasp.sweep.engine import ignore_interrupts, run_sweep
from quatgrasp.sweep.executors import LocalExecutor
from quatgrasp.sweep.spec import load_sweep


def measure(runs: int, budget: int, workers: int, base: Path) -> float:
    """Wall time (s) of a fresh sweep of `runs` seeds of `base` at `budget` on `workers` local processes."""
    with tempfile.TemporaryDirectory(prefix="quatgrasp-speedup-") as folder:
        sweep_file = Path(folder) / "speedup.yaml"
        sweep_file.write_text(yaml.safe_dump({
            "name": "speedup", "base": str(base), "matrix": {"optimizer.seed": list(range(runs))},
            "set": {"optimizer.budget": budget}}), encoding="utf-8")
        spec = load_sweep(sweep_file)
        started = time.perf_counter()
        with LocalExecutor(workers, initializer=ignore_interrupts) as executor:
            run_sweep(spec, Path(folder) / "out", executor)
        return time.perf_counter() - started


def main() -> None:
    """Print the wall time per worker count and the speed-up over the first."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=8)
    parser.add_argument("--budget", type=int, default=30)
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--base", type=Path, default=configs_dir() / "example.yaml")
    arguments = parser.parse_args()
    times = {}
    for workers in arguments.workers:
        load = os.getloadavg()[0]
        times[workers] = measure(arguments.runs, arguments.budget, workers, arguments.base)
        print(f"{workers} worker(s): {times[workers]:.1f} s for {arguments.runs} runs x budget {arguments.budget} "
              f"(load average before: {load:.2f})", flush=True)
    first = arguments.workers[0]
    for workers in arguments.workers[1:]:
        print(f"speed-up {workers} vs {first} worker(s): {times[first] / times[workers]:.2f}x")


if __name__ == "__main__":
    main()

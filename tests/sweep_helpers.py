"""Helpers shared by the sweep tests: tiny sweep files on the bundled goblet and a CLI runner."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import yaml
from typer.testing import CliRunner

from quatgrasp.cli import app
from quatgrasp.resources import model_path


def write_base_config(folder: Path, budget: int = 4, rim_count: int = 2) -> Path:
    """A base config on the bundled goblet (its convex parts ship precomputed): tiny budget, no approach."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / "base.yaml"
    path.write_text(yaml.safe_dump({
        "name": "tiny",
        "object": {"mesh": str(model_path("objects/goblet_tall.stl"))},
        "rim_points": {"count": rim_count, "seed": 0},
        "gripper": {"model": "sdh", "preset": "par", "approach": 0.0},
        "optimizer": {"method": "random", "budget": budget, "seed": 0},
        "robustness": {"trials": 3},
    }), encoding="utf-8")
    return path


def write_sweep(folder: Path, matrix: dict, settings: dict | None = None, name: str = "tiny",
                base: str = "base.yaml") -> Path:
    """A sweep file in `folder` (base config path relative to it)."""
    document = {"name": name, "base": base, "matrix": matrix}
    if settings:
        document["set"] = settings
    path = folder / f"{name}.yaml"
    path.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
    return path


def kill_sweep_after_its_first_run(sweep: Path, out: Path) -> Path:
    """Start `quatgrasp sweep` in its own process group (one job), SIGKILL it and its worker once the first
    run's summary says complete, and return that run's finished log."""
    from quatgrasp.sweep.spec import load_sweep

    command = [sys.executable, "-m", "quatgrasp", "sweep", str(sweep), "--out", str(out), "--jobs", "1"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, start_new_session=True)
    first = load_sweep(sweep).runs[0].name
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline and process.poll() is None:
            summary = out / "tiny" / first / "summary.json"
            if summary.is_file() and json.loads(summary.read_text())["complete"]:
                break
            time.sleep(0.05)
    finally:
        os.killpg(process.pid, signal.SIGKILL)
        process.wait(30)
    assert process.returncode == -signal.SIGKILL, "the sweep finished before it could be killed"
    return out / "tiny" / first / "evaluations.mcap"


def invoke(*args: str):
    """Run `quatgrasp ARGS` in-process; the result has exit_code, output (stdout + stderr) and stdout."""
    return CliRunner().invoke(app, [str(arg) for arg in args])


def comparable_rows(rows: list[dict]) -> list[tuple]:
    """The per-rim-point results that must not depend on where the work ran (wall times excluded)."""
    return sorted((row["run"], row["rim_index"], row["status"], row["best_objective"], row["best_epsilon"],
                   row["evaluations"], row["first_success"]) for row in rows)


def factorial(n: int, worker) -> int:
    """A unit that returns n!."""
    import math

    return math.factorial(n)


def die_once_then_double(task: tuple[str, int], worker) -> int:
    """A unit that kills its worker the first time its marker file is missing, then returns twice its value."""
    import os

    marker, value = Path(task[0]), task[1]
    if not marker.exists():
        marker.write_text("died once")
        os._exit(1)
    return 2 * value

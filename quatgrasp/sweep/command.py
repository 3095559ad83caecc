"""`quatgrasp sweep SWEEP.yaml`: run a matrix of experiments and give CI a verdict.

Progress goes to stderr; the last line of stdout is the sweep folder. Exit 0 when the verdict passes (or
none was asked for), 1 when `--fail-under` fails, 2 on bad input (sweep file, config keys, unreachable
scheduler), 130 on Ctrl-C after every open run log was closed.
"""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from quatgrasp.resources import configs_dir
from quatgrasp.experiment.pool import workers_for
from quatgrasp.experiment.folders import JUNIT_FILE, SweepFolder
from quatgrasp.sweep.engine import adopt_renamed_runs, entries_of, run_state, run_sweep, write_sweep_file
from quatgrasp.sweep.results import (check_thresholds, collect_rows, verdict, write_junit,
                                     write_summary_files)
from quatgrasp.sweep.spec import load_sweep


def bundled_sweep(sweep_file: Path) -> Path:
    """The sweep file itself, or a bundled one by name (`ci`, `paper`) when no such file exists."""
    bundled = configs_dir() / "sweeps" / f"{sweep_file.name}.yaml"
    if not sweep_file.is_file() and sweep_file.parent == Path(".") and not sweep_file.suffix and bundled.is_file():
        return bundled
    return sweep_file


def _echo(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def sweep_command(
    sweep_file: Annotated[Path, typer.Argument(
        help="A sweep file (base config(s), a matrix of dotted overrides), or a bundled sweep by name (configs/sweeps/: ci, fourth, ...).")],
    out: Annotated[Path, typer.Option(help="Parent folder of the sweep folder (OUT/<sweep name>).")] = Path("runs"),
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", help="Override for every run, KEY=VALUE (repeatable), after the sweep file's own `set:`.")] = None,
    jobs: Annotated[Optional[int], typer.Option(help="Local worker processes (default: one per core).")] = None,
    scheduler: Annotated[Optional[str], typer.Option(
        help="Dask scheduler address, e.g. tcp://10.0.0.5:8786 (needs pip install 'quatgrasp\\[cluster]').")] = None,
    fail_under: Annotated[Optional[float], typer.Option(
        help="Exit 1 when more than --fail-share of the rim points end with best epsilon below this.")] = None,
    fail_share: Annotated[float, typer.Option(
        help="Share of rim points allowed below --fail-under, in [0, 1).")] = 0.0,
    list_runs: Annotated[bool, typer.Option(
        "--list", help="Only list the sweep's runs and what each folder holds; run nothing.")] = False,
) -> None:
    """Run every combination of a sweep file's matrix, one run folder each, skipping finished runs.

    Work is split into (run, rim point) tasks for local processes or a Dask cluster.

    The sweep folder gets summary.csv, summary.json, junit.xml (one test case per run) and comparison.png.
    Exit 1 when the --fail-under verdict fails, 2 on bad input, 130 on Ctrl-C (run it again to resume).
    """
    check_thresholds(fail_under, fail_share)
    overrides = list(set_ or [])
    spec = load_sweep(bundled_sweep(sweep_file), overrides)
    sweep_dir = out / spec.name
    if list_runs:
        for plan in spec.runs:
            print(f"{plan.name}\t{run_state(sweep_dir / plan.name, plan)}")
        return
    with workers_for(jobs, scheduler) as executor, SweepFolder(sweep_dir).lock():
        adopt_renamed_runs(spec, sweep_dir, echo=_echo)
        write_sweep_file(spec, sweep_dir, overrides)
        try:
            progress = run_sweep(spec, sweep_dir, executor, echo=_echo)
        except KeyboardInterrupt:
            _echo(f"interrupted: open run logs closed; run the same command again to resume {sweep_dir}")
            raise typer.Exit(130) from None
    entries = entries_of(spec, sweep_dir)
    rows = collect_rows(entries)
    result = verdict(rows, fail_under, fail_share)
    sweep_info = {"name": spec.name, "sweep_file": str(spec.path), "runs_total": len(entries)}
    write_summary_files(sweep_dir, sweep_info, spec.axes, entries, rows, result)
    write_junit(sweep_dir / JUNIT_FILE, spec.name, entries, rows, result)
    from quatgrasp.report.sweep_plots import COMPARISON_PLOT, comparison_png  # matplotlib: not at CLI start-up

    (sweep_dir / COMPARISON_PLOT).write_bytes(comparison_png(rows, spec.axes, f"sweep {spec.name}"))
    _echo(f"sweep {spec.name}: {len(progress.finished)} runs finished now, {len(progress.skipped)} were already "
          f"finished, {len(progress.incomplete)} incomplete")
    _echo(result.message)
    print(sweep_dir)
    if result.failed:
        raise typer.Exit(1)

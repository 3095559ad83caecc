"""`quatgrasp report RUN_DIR`: the terminal table (or JSON) and RUN_DIR/report/index.html."""

from __future__ import annotations

import json
import sys
from enum import Enum
from pathlib import Path
from typing import Annotated

import typer
from rich import box
from rich.console import Console
from rich.table import Table

from quatgrasp.report.data import RunData, load_run, robustness_cell

# The plotting and rendering modules (matplotlib, MuJoCo scenes) are imported where they are used: this
# module loads with the CLI, and so in every spawned worker process of a run, which never reports.

class Renderer(str, Enum):
    """How grasp pictures are drawn: MuJoCo's renderer (needs GL), matplotlib, or MuJoCo when it works."""

    auto = "auto"
    mujoco = "mujoco"
    matplotlib = "matplotlib"


STATUS_STYLES = {"success": "green", "object_slipped": "yellow", "object_dropped": "dark_orange",
                 "collision_initially": "bright_black", "simulation_failure": "red"}
#: Under the candidates table when a grasp was turned: why a turned grasp is recommended over a better-looking study.
TURNED_CAPTION = ("centre of K: candidate K turned towards the side its trials held on, recommended while it stays a "
                  "rim grasp; each study has fresh trials, so a turned grasp's can come out below K's by the draws "
                  "alone (on common trials the turns gain on average; docs/search.md)")


def summary_table(run: RunData) -> Table:
    """Rim point, status of its best evaluation, best epsilon, evaluations to first success, wall time.

    "1st success" is how many simulated grasps it took to the first success, "-" when none succeeded;
    "robust" is how many perturbed re-simulations of the recommended grasp succeeded ("-": no study),
    marked "*" where that is a candidate other than the best grasp.
    """
    from quatgrasp.report.html import format_cell, studied_candidate

    state = "complete" if run.complete else "INCOMPLETE"
    table = Table(title=f"{run.name}: {state} ({run.summary_source})", title_justify="left",
                  box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True)
    # short headers and no wrapping: the table fits 80 columns (CI logs, pipes)
    for column in ("rim", "point (m)", "status", "epsilon", "robust", "1st success", "evals", "time (s)"):
        table.add_column(column, justify="left" if column in ("point (m)", "status") else "right", no_wrap=True)
    for row in run.summary.rim_points:
        status = row.status or "not started"
        table.add_row(
            str(row.rim_index),
            " ".join(f"{c:.3f}" for c in row.point) if row.point else "-",
            f"[{STATUS_STYLES.get(status, 'default')}]{status}[/]",
            format_cell(row.best_epsilon),
            format_cell(robustness_cell(row)) + ("" if studied_candidate(row) is None else "*"),
            format_cell(row.first_success),
            format_cell(row.evaluations),
            format_cell(row.wall_time_s, 3),
        )
    return table


def candidates_table(run: RunData) -> Table | None:
    """Every rim point's ranked candidates: evaluation, epsilon, success and local success under
    perturbation (hits/trials), the recommended one marked; None when the summary lists none."""
    from quatgrasp.report.html import evaluation_cell, format_cell, hits_text, is_recommended

    rows = [row for row in run.summary.rim_points if row.candidates]
    if not rows:
        return None
    turned = any(entry.turned_from is not None for row in rows for entry in row.candidates)
    table = Table(title="candidates (robust* above: the recommended one's study)",
                  title_justify="left",
                  caption=TURNED_CAPTION if turned else None, caption_justify="left",
                  box=box.SIMPLE_HEAD, pad_edge=False, collapse_padding=True)
    for column in ("rim", "cand", "iteration", "status", "epsilon", "success", "local", "race", "pick"):
        table.add_column(column, justify="left" if column in ("status", "race", "pick") else "right", no_wrap=True)
    for row in rows:
        for k, entry in enumerate(row.candidates):
            recommended = is_recommended(row, k)
            table.add_row(str(row.rim_index), str(k), evaluation_cell(entry),
                          f"[{STATUS_STYLES.get(entry.status, 'default')}]{entry.status}[/]",
                          format_cell(entry.epsilon), hits_text(entry.successes, entry.trials, percent=False),
                          hits_text(entry.local_successes, entry.trials, percent=False),
                          "-" if entry.dropped_after is None else f"out {entry.dropped_after + 1}",
                          "[bold green]recommended[/]" if recommended else "",
                          style="bold" if recommended else None)
    return table


def report_command(
    run_dir: Annotated[Path, typer.Argument(help="A run folder written by `quatgrasp run`, or a sweep folder of `quatgrasp sweep`.")],
    as_json: Annotated[bool, typer.Option("--json", help="Print the summary as JSON instead of the table.")] = False,
    renderer: Annotated[Renderer, typer.Option(help="How grasp pictures are drawn.")] = Renderer.auto,
    out: Annotated[Path | None, typer.Option(help="Report folder (default RUN_DIR/report).")] = None,
) -> None:
    """Summarise a run: a table of the best grasp per rim point, and RUN_DIR/report/index.html with pictures.

    A killed run (summary.json missing or stale) is reported from its logged evaluations, as INCOMPLETE.

    The last line of output is the path of index.html (with --json, stdout holds only the JSON).
    """
    from quatgrasp.report.sweep_page import is_sweep_folder, report_sweep
    from quatgrasp.report.writer import write_run_report

    renderer = Renderer(renderer).value

    if is_sweep_folder(run_dir):
        report_sweep(run_dir, as_json=as_json, renderer=renderer, out=out)
        return
    run = load_run(run_dir)
    errors = Console(stderr=True)
    if as_json:
        # the JSON goes to stdout alone, so `quatgrasp report RUN --json | jq` works
        index = write_run_report(run, out or run.run_dir / "report", renderer=renderer)
        json.dump(run.summary.to_dict(), sys.stdout, indent=2)
        sys.stdout.write("\n")
        errors.print(f"report: {index}", highlight=False)
        return
    # a pipe or CI log does not wrap: give the table room instead of rich's 80-column default
    console = Console(width=None if sys.stdout.isatty() else 110)
    console.print(summary_table(run))
    candidates = candidates_table(run)
    if candidates is not None:
        console.print(candidates)
    for note in run.notes:
        console.print(f"[dark_orange]incomplete:[/] {note}", highlight=False)
    index = write_run_report(run, out or run.run_dir / "report", renderer=renderer)
    print(index)

"""A sweep's results: one row per (run, rim point), `summary.csv` / `summary.json`, the CI verdict, JUnit XML.

Everything here reads the runs' own `summary.json` files, so it works the same on a finished sweep, on a
partly finished one and on a sweep folder copied from a cluster.
"""

from __future__ import annotations

import csv
import json
import math
import os
import xml.etree.ElementTree as ElementTree
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from quatgrasp.errors import InputError
from quatgrasp.experiment.folders import SWEEP_SUMMARY_CSV, SWEEP_SUMMARY_JSON, RunEntry, write_atomic
from quatgrasp.records import SweepVerdict
from quatgrasp.report.sweep_rows import ROW_FIELDS, SweepRow, run_rows


def collect_rows(runs: Iterable[RunEntry]) -> list[SweepRow]:
    """Every row of every run, in run order then rim order."""
    return [row for run in runs for row in run_rows(run, run.run.read_summary())]


def is_below(row: SweepRow, fail_under: float) -> bool:
    """Whether a row's best epsilon is missing or below the threshold."""
    epsilon = row.best_epsilon
    return epsilon is None or not math.isfinite(epsilon) or epsilon < fail_under


def check_thresholds(fail_under: float | None, fail_share: float) -> None:
    """InputError for thresholds that cannot mean anything (naming the option)."""
    if fail_under is not None and not math.isfinite(fail_under):
        raise InputError(f"--fail-under: must be a finite number, got {fail_under}")
    if not (math.isfinite(fail_share) and 0.0 <= fail_share < 1.0):
        raise InputError(f"--fail-share: must be a share in [0, 1), got {fail_share}")


def verdict(rows: Sequence[SweepRow], fail_under: float | None, fail_share: float = 0.0) -> SweepVerdict:
    """The CI verdict: failed when a threshold was given and more than `fail_share` of the rim points have
    best epsilon below `fail_under`, or there are none. A rim point without any epsilon (run not finished,
    no evaluation) counts as below, as do the rows of runs that never started (one point each)."""
    check_thresholds(fail_under, fail_share)
    below = sum(is_below(row, fail_under) for row in rows) if fail_under is not None else 0
    total = len(rows)
    failed = fail_under is not None and (total == 0 or below / total > fail_share)
    message = "no verdict requested (--fail-under not given)" if fail_under is None else (
        f"{'FAIL' if failed else 'PASS'}: {below} of {total} rim points ({below / total if total else 1.0:.0%}) have "
        f"best epsilon below {fail_under:g}; allowed share {fail_share:.0%}")
    return SweepVerdict(fail_under=fail_under, fail_share=fail_share, below=below, total=total, failed=failed,
                        message=message)


def _cell(value: Any) -> Any:
    """A CSV cell: empty for None, compact JSON for lists and mappings."""
    if value is None:
        return ""
    if isinstance(value, (list, dict)):
        return json.dumps(value, separators=(",", ":"))
    return value


def write_summary_files(sweep_dir: Path, sweep: dict[str, Any], axes: Sequence[str], runs: Sequence[RunEntry],
                        rows: Sequence[SweepRow], result: SweepVerdict) -> tuple[Path, Path]:
    """Write `summary.csv` (the rows) and `summary.json` (sweep, runs, rows, verdict); return both paths."""
    sweep_dir = Path(sweep_dir)
    columns = ["run", *axes, *ROW_FIELDS]
    csv_path = sweep_dir / SWEEP_SUMMARY_CSV
    partial = csv_path.with_name(csv_path.name + ".partial")
    with open(partial, "w", newline="", encoding="utf-8") as stream:
        writer = csv.DictWriter(stream, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows({key: _cell(flat.get(key)) for key in columns} for flat in (row.flat() for row in rows))
    os.replace(partial, csv_path)
    document = {
        "kind": "quatgrasp.sweep",
        **sweep,
        "axes": list(axes),
        "runs": [{"run": run.name, **run.matrix_values, "folder": run.folder.name} for run in runs],
        "rows": [row.flat() for row in rows],
        "verdict": result.to_dict(),
    }
    json_path = sweep_dir / SWEEP_SUMMARY_JSON
    write_atomic(json_path, json.dumps(document, indent=2) + "\n")
    return csv_path, json_path


def _format_number(value: Any) -> str:
    return "-" if value is None else f"{value:.4g}"


def write_junit(path: Path, sweep_name: str, runs: Sequence[RunEntry], rows: Sequence[SweepRow],
                result: SweepVerdict) -> Path:
    """A JUnit XML file with one test case per run, so CI systems list the runs.

    A run is an error when it did not finish. It is a failure when one of its rim points has best epsilon
    below the verdict's `fail_under` and the verdict failed; when the verdict passed (their share within
    `fail_share`) those rim points are named in its output instead, so the file never fails a passing sweep.
    Matrix values are test-case properties; each rim point is a line of output.
    """
    by_run: dict[str, list[SweepRow]] = {run.name: [] for run in runs}
    for row in rows:
        by_run.setdefault(row.run, []).append(row)
    suite = ElementTree.Element("testsuite", name=f"quatgrasp sweep {sweep_name}")
    failures = errors = 0
    total_time = 0.0
    for run in runs:
        run_rows_ = by_run[run.name]
        wall = sum(row.wall_time_s or 0.0 for row in run_rows_)
        total_time += wall
        case = ElementTree.SubElement(suite, "testcase", classname=f"quatgrasp.sweep.{sweep_name}",
                                      name=run.name, time=f"{wall:.3f}")
        properties = ElementTree.SubElement(case, "properties")
        for key, value in run.matrix_values.items():
            ElementTree.SubElement(properties, "property", name=key, value=str(value))
        lines = [f"rim {row.rim_index}: status {row.status}, best epsilon {_format_number(row.best_epsilon)}, "
                 f"best objective {_format_number(row.best_objective)}, {row.evaluations} evaluations, "
                 f"first success {row.first_success if row.first_success is not None else '-'}"
                 for row in run_rows_]
        below = [row for row in run_rows_ if result.fail_under is not None and is_below(row, result.fail_under)]
        if not all(row.complete for row in run_rows_):
            errors += 1
            error = ElementTree.SubElement(case, "error", type="incomplete",
                                           message="the run did not finish every rim point's budget")
            error.text = "\n".join(lines)
        elif below:
            message = f"{len(below)} of {len(run_rows_)} rim points have best epsilon below {result.fail_under:g}"
            if result.failed:
                failures += 1
                failure = ElementTree.SubElement(case, "failure", type="fail-under", message=message)
                failure.text = "\n".join(line for line, row in zip(lines, run_rows_) if row in below)
            else:
                lines.append(f"{message} (rim {', '.join(str(row.rim_index) for row in below)}), within the "
                             f"allowed share: {result.message}")
        ElementTree.SubElement(case, "system-out").text = "\n".join(lines)
    suite.set("tests", str(len(runs)))
    suite.set("failures", str(failures))
    suite.set("errors", str(errors))
    suite.set("time", f"{total_time:.3f}")
    root = ElementTree.Element("testsuites", name=f"quatgrasp sweep {sweep_name}", tests=str(len(runs)),
                               failures=str(failures), errors=str(errors), time=f"{total_time:.3f}")
    root.append(suite)
    ElementTree.indent(root)
    path = Path(path)
    write_atomic(path, ElementTree.tostring(root, encoding="unicode", xml_declaration=True) + "\n")
    return path

"""A sweep's rows (one per run and rim point) and how its matrix values read in names, tables and plots.

Light on purpose (no plotting): the sweep command imports it at start-up, and the sweep page builds on it.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml

from quatgrasp.experiment.folders import RunEntry

#: The matrix axis a sweep adds when it has several base configs (its values are the bases' file stems).
BASE_AXIS = "base"


def value_label(value: Any) -> str:
    """A short, folder-safe label for a matrix value (a path's stem for paths)."""
    if isinstance(value, str) and ("/" in value or "\\" in value):
        value = Path(value).stem
    text = value if isinstance(value, str) else yaml.safe_dump(value, default_flow_style=True).strip()
    text = text.removesuffix("...").strip()
    label = re.sub(r"[^A-Za-z0-9_.-]+", "_", text).strip("_.")
    return label[:40] or "value"


#: Status of a row whose run has no summary yet (never started, or interrupted before its first rim point).
NOT_RUN = "not_run"


def run_rows(run: RunEntry, summary: dict[str, Any] | None) -> list[dict[str, Any]]:
    """The rows of one run: one per rim point, or a single `not_run` row when it has no summary."""
    head = {"run": run.name, **run.matrix_values}
    if summary is None:
        return [{**head, "rim_index": None, "best_objective": None, "best_epsilon": None, "status": NOT_RUN,
                 "evaluations": 0, "first_success": None, "wall_time_s": None, "complete": False}]
    return [{**head, "rim_index": rim["rim_index"], "best_objective": rim["best_objective"],
             "best_epsilon": rim["best_epsilon"], "status": rim["status"], "evaluations": rim["evaluations"],
             "first_success": rim["first_success"], "wall_time_s": rim["wall_time_s"],
             "complete": bool(summary.get("complete"))}
            for rim in summary["rim_points"]]

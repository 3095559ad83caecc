"""The grasp-simulator benchmark behind `quatgrasp bench --grasp`: figures add up and files are written."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from typer.testing import CliRunner

from quatgrasp.cli import app
from quatgrasp.sim.bench import bench_bundled, write_grasp_bench


def test_bench_bundled_counts_every_evaluation_and_writes_csv_and_json(tmp_path):
    results = bench_bundled(["goblet_tall"], n=4, points=2)
    (result,) = results
    assert result["evaluations"] == 8 and len(result["points"]) == 2
    assert sum(result["share_by_status"].values()) == pytest.approx(1.0)
    assert 0.0 < result["time_share"]["mj_step"] < 1.0 or result["share_by_status"].get("collision_initially") == 1.0
    assert result["points_with_positive_epsilon_success"] == sum(
        p["success_with_positive_epsilon"] for p in result["points"])
    rows = write_grasp_bench(results, tmp_path, wall_time_s=1.0)
    with open(tmp_path / "grasp_summary.csv") as handle:
        (row,) = list(csv.DictReader(handle))
    assert row["object"] == "goblet_tall" and float(row["mean_cpu_ms"]) > 0
    saved = json.loads((tmp_path / "grasp_bench.json").read_text())
    assert saved["summary"] == rows and len(saved["machine"]["load_average_1_5_15"]) == 3
    assert np.isfinite(saved["objects"][0]["mean_ms"])


@pytest.mark.slow
def test_bench_grasp_quick_prints_every_goblet_and_pan(tmp_path):
    result = CliRunner().invoke(app, ["bench", "--grasp", "--quick", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    with open(tmp_path / "grasp_summary.csv") as handle:
        names = {row["object"] for row in csv.DictReader(handle)}
    assert {n for n in names if n.startswith("goblet")} and {n for n in names if n.startswith("pan")}

"""The benchmark: test functions with known maxima, run results, and the `quatgrasp bench` command."""

import json

import numpy as np
import pytest
from typer.testing import CliRunner

from quatgrasp.bench.functions import FUNCTIONS, BumpFunction, make_function
from quatgrasp.bench.runner import VARIANTS, run_one, select, summarise
from quatgrasp.cli import app
from quatgrasp.errors import InputError
from quatgrasp.geometry.s3 import random_quaternions, rotation_angle


def test_single_bump_maximum_is_its_height_at_its_centre():
    centre = random_quaternions(1, 2)
    f = BumpFunction("one", centre, np.array([7.0]), np.array([0.9]))
    assert f.maximum == pytest.approx(0.9, abs=1e-12)
    assert rotation_angle(f.maximizer, centre[0]) < 1e-6
    assert f(-centre[0]) == pytest.approx(0.9)  # antipodally symmetric
    assert f.basin_threshold == -np.inf


@pytest.mark.parametrize("name", list(FUNCTIONS))
def test_known_maximum_is_not_beaten_by_dense_sampling(name):
    f = make_function(name, 1)
    samples = random_quaternions(100000, 3)
    assert f.values(samples).max() <= f.maximum + 1e-12
    assert f.values(samples[:3])[1] == pytest.approx(f(samples[1]), rel=1e-14)
    assert f(f.maximizer) == pytest.approx(f.maximum, abs=1e-12)
    values, points = f.local_maxima
    assert np.all(np.diff(values) <= 0) and f.basin_threshold < f.maximum
    assert make_function(name, 1).maximum == f.maximum  # instances are reproducible
    assert not np.array_equal(make_function(name, 2).centres, f.centres)


def test_run_results_read_smaller_budgets_off_one_run():
    run = run_one("bumps3", "soo/so3/longest", 0, (20, 60))
    assert run.evaluations == 60
    assert run.regret[0] >= run.regret[1] >= 0.0
    assert all(o >= 0 for o in run.overhead_s + run.overhead_cpu_s)
    rows = summarise([run, run_one("bumps5", "soo/so3/longest", 0, (20, 60))])
    pooled = [r for r in rows if r["function"] == "smooth" and r["budget"] == 60]
    assert len(pooled) == 1 and pooled[0]["runs"] == 2


def test_unknown_names_are_input_errors():
    with pytest.raises(InputError, match="--methods.*'bamso'"):
        select(["bamso"], VARIANTS, "--methods")
    assert select(None, ("a", "b"), "x") == ["a", "b"]


def test_bench_command_writes_csv_and_json(tmp_path):
    result = CliRunner().invoke(app, ["bench", "--functions", "bumps3", "--methods", "random,soo/so3/octree",
                                      "--seeds", "2", "--budgets", "10,30", "--scaling", "", "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    assert str(tmp_path) in result.output.splitlines()[-1]
    header, *lines = (tmp_path / "summary.csv").read_text().splitlines()
    assert header.startswith("function,variant,budget,runs,median_regret")
    assert len(lines) == 2 * 2 * 2  # (bumps3 + smooth) x 2 variants x 2 budgets
    data = json.loads((tmp_path / "bench.json").read_text())
    assert len(data["runs"]) == 4 and data["settings"]["budgets"] == [10, 30]


def test_bench_command_rejects_bad_input_in_one_line(tmp_path):
    result = CliRunner().invoke(app, ["bench", "--functions", "banana", "--out", str(tmp_path)])
    assert result.exit_code == 2
    assert "--functions" in result.output and "banana" in result.output
    result = CliRunner().invoke(app, ["bench", "--budgets", "10,x", "--out", str(tmp_path)])
    assert result.exit_code == 2 and "--budgets" in result.output

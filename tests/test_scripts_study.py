"""The study's analysis script under scripts/ runs on a tiny input and computes what docs/study.md says it
computes: scripts/blind_sampling.py, the rim-grasp rate of unguided random search per rim point and what a
blind sampler at that rate would find."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from quatgrasp.experiment.log import read_evaluations
from quatgrasp.study.tables import RimSearch
from tests.script_helpers import SCRIPTS, load_script
from tests.sweep_helpers import invoke, write_base_config, write_sweep

SCRIPT = SCRIPTS / "blind_sampling.py"
blind_sampling = load_script("blind_sampling")


def _search(objective_values, object_name="goblet", rim_index=0, seed=0, algorithm="random", guided=False):
    objectives = np.asarray(objective_values, dtype=float)
    return RimSearch(run=f"{object_name}-{algorithm}-{seed}", object=object_name, method=algorithm, seed=seed,
                     rim_index=rim_index, rim_point=(0.0, 0.0, 0.1), budget=objectives.size, objectives=objectives,
                     epsilons=np.zeros(objectives.size), statuses=("success",) * objectives.size, results_version=3,
                     algorithm=algorithm, guided=guided)


def test_the_rates_pool_unguided_random_search_at_feasible_rim_points():
    searches = [
        _search([3.5, 1.0, 1.0, 1.0], seed=0), _search([1.0, 1.0, 1.0, 3.2], seed=1),   # 2 of 8
        _search([3.6, 3.6, 3.6, 3.6], seed=0, guided=True),                              # guided: not blind
        _search([1.0, 1.0], rim_index=1), _search([3.4, 1.0], rim_index=1, algorithm="bamsoo"),  # feasible by bamsoo
        _search([1.0, 2.0], rim_index=2),                                                # no rim grasp anywhere
        _search([3.1, 1.0, 1.0, 1.0, 1.0], object_name="pan_small"),
    ]
    counts = blind_sampling.window_rates(searches, {})
    assert counts == {("goblet", 0): (2, 8), ("goblet", 1): (0, 2), ("pan_small", 0): (1, 5)}
    result = blind_sampling.summary(counts, budgets=[2])
    assert result["rim_points"] == 3 and result["pan_rim_points"] == 1
    assert result["median_rate"] == pytest.approx(0.2) and result["median_pan_rate"] == pytest.approx(0.2)
    expected = np.mean([1 - 0.75 ** 2, 0.0, 1 - 0.8 ** 2])                         # 1 - (1 - r)^n, averaged
    assert result["found"]["2"] == {"all": pytest.approx(expected), "pans": pytest.approx(1 - 0.8 ** 2)}
    assert blind_sampling.expected_found([], 300) is None


def test_the_script_runs_on_a_tiny_sweep(tmp_path: Path):
    write_base_config(tmp_path, budget=12)
    sweep = write_sweep(tmp_path, {"optimizer.seed": [0, 1]}, {"optimizer.guide": "none", "robustness.trials": 0})
    assert invoke("sweep", sweep, "--out", tmp_path / "out", "--jobs", "1").exit_code == 0
    done = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "out" / "tiny"), "--json",
                           "--budgets", "12,300"], capture_output=True, text=True, cwd=tmp_path, timeout=120)
    assert done.returncode == 0, done.stderr
    result = json.loads(done.stdout)

    hits, simulated = {}, {}                                  # the same counts, read from the logs directly
    for log in (tmp_path / "out" / "tiny").glob("*/evaluations.mcap"):
        for record in read_evaluations(log)[0]:
            if not record.screened:
                hits[record.rim_index] = hits.get(record.rim_index, 0) + (record.objective >= 3)
                simulated[record.rim_index] = simulated.get(record.rim_index, 0) + 1
    feasible = sorted(rim for rim in hits if hits[rim])
    assert [(p["rim_index"], p["rim_grasps"], p["simulated"]) for p in result["points"]] == [
        (rim, hits[rim], simulated[rim]) for rim in feasible]
    assert result["points"], "the tiny sweep should find a rim grasp somewhere"
    rates = [hits[rim] / simulated[rim] for rim in feasible]
    assert result["found"]["12"]["all"] == pytest.approx(np.mean([1 - (1 - r) ** 12 for r in rates]))

    text = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "out" / "tiny")], capture_output=True,
                          text=True, cwd=tmp_path, timeout=120)
    assert text.returncode == 0 and "300: a blind search ends with a rim grasp on" in text.stdout
    missing = subprocess.run([sys.executable, str(SCRIPT), str(tmp_path / "nowhere")], capture_output=True,
                             text=True, cwd=tmp_path, timeout=120)
    assert missing.returncode == 2 and missing.stderr.startswith("error:")

"""scripts/replay_answers.py, which the search page's race figures come from: with a run's own settings it
repeats the logged answers exactly; another setting changes what the stage spends; two replays pair per
search; a bad setting is one line and exit status 2."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from quatgrasp.experiment.log import read_answers
from tests.script_helpers import SCRIPTS, load_script
from tests.sweep_helpers import invoke, write_base_config, write_sweep

SCRIPT = SCRIPTS / "replay_answers.py"
replay_answers = load_script("replay_answers")


@pytest.fixture(scope="module")
def sweep(tmp_path_factory) -> Path:
    folder = tmp_path_factory.mktemp("replay")
    write_base_config(folder, budget=30, rim_count=2)
    path = write_sweep(folder, {"optimizer.seed": [0, 1]},
                       {"optimizer.guide": "none", "robustness.trials": 6, "robustness.candidates": 3,
                        "robustness.race.trials": 9, "robustness.turn_trials": 8})
    assert invoke("sweep", path, "--out", folder / "out", "--jobs", "1").exit_code == 0
    return folder / "out" / "tiny"


def test_a_replay_with_the_runs_own_settings_repeats_the_logged_answers(sweep: Path):
    rows = replay_answers.replay(sweep, [], jobs=1)
    logged = {(answer.rim_index, json.loads((log.parent / "summary.json").read_text())["seed"]): answer
              for log in sweep.glob("*/evaluations.mcap") for answer in read_answers(log)}
    assert rows and len(rows) == len(logged)
    for row in rows:
        answer = logged[(row["rim_index"], row["seed"])]
        assert row["local_success"] == answer.study.local_success_rate
        assert row["simulations"] == answer.simulations
        assert row["quaternion"] == list(answer.chosen.quaternion)


def test_another_setting_changes_the_spend_and_two_replays_pair_per_search(sweep: Path, tmp_path: Path):
    base = replay_answers.replay(sweep, [], jobs=1)
    without = replay_answers.replay(sweep, ["robustness.turn_trials=0"], jobs=1)
    assert sum(r["simulations"] for r in without) < sum(r["simulations"] for r in base)  # no top-up
    result = replay_answers.compare(without, base)
    assert result["pairs"] == len(base)
    expected = sum(a["local_success"] - b["local_success"] for a, b in zip(without, base)) / len(base)
    assert result["mean"] == pytest.approx(expected)
    (tmp_path / "a.json").write_text(json.dumps(without))
    (tmp_path / "b.json").write_text(json.dumps(base))
    done = subprocess.run([sys.executable, str(SCRIPT), "--compare", str(tmp_path / "a.json"),
                           str(tmp_path / "b.json")], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and json.loads(done.stdout)["mean"] == pytest.approx(expected)
    one_seed = replay_answers.replay(sweep, [], jobs=1, runs="*seed-1*")
    assert one_seed and {r["seed"] for r in one_seed} == {1}


@pytest.mark.parametrize("setting", ["robustness.race.trials=1", "optimizer.budget=3", "robustness.turn_trials"])
def test_a_bad_setting_is_one_line_and_exit_status_2(sweep: Path, setting: str):
    done = subprocess.run([sys.executable, str(SCRIPT), str(sweep), "--set", setting], capture_output=True,
                          text=True, timeout=120)
    assert done.returncode == 2 and done.stderr.startswith("error: --set") and len(done.stderr.splitlines()) == 1

"""`quatgrasp run`, `--resume` and `validate` end to end on a bundled goblet with tiny budgets."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader
from typer.testing import CliRunner

from quatgrasp import RESULTS_VERSION
from quatgrasp.cli import app
from quatgrasp.experiment import run_state
from quatgrasp.experiment.log import (EVALUATION_SCHEMA, EVALUATION_TOPIC, KINEMATIC_TOPIC, EvaluationLog,
                                      read_evaluations, read_kinematic, read_answers)
from quatgrasp.experiment.runner import new_run_dir
from quatgrasp.quality import epsilon
from quatgrasp.records import EvaluationRecord, GraspPose, KinematicRecord
from quatgrasp.report.data import load_run
from quatgrasp.resources import model_path
from quatgrasp.sim import objective_for
from tests.record_helpers import evaluation

# Keys that measure time rather than the result: excluded when runs are compared.
TIMING_KEYS = ("wall_time_s", "timings")


@pytest.fixture
def goblet_config(tmp_path: Path) -> Path:
    """Two rim points of the bundled tall goblet, budget 6, the paper's fixed pose (approach 0)."""
    path = tmp_path / "goblet.yaml"
    path.write_text(f"name: goblet\nobject: {{mesh: {model_path('objects/goblet_tall.stl')}}}\n"
                    "rim_points: {count: 2, seed: 0}\ngripper: {approach: 0.0}\noptimizer: {budget: 6}\n",
                    encoding="utf-8")
    return path


def invoke(*args: str):
    """Run the CLI in-process; returns click's result (stdout and stderr kept apart)."""
    return CliRunner().invoke(app, list(args), catch_exceptions=False)


def in_rim_order(records: list) -> list:
    """Records in (rim, iteration) order: a log interleaves the rim points' searches, which run side by side."""
    return sorted(records, key=lambda record: (record.rim_index, record.iteration))


def comparable(records: list[EvaluationRecord]) -> list[dict]:
    """Records in (rim, iteration) order as logged, without their timings."""
    return [{key: value for key, value in record.to_dict().items() if key not in TIMING_KEYS}
            for record in in_rim_order(records)]


def test_run_logs_every_evaluation_readable_by_the_plain_reader(goblet_config: Path, tmp_path: Path) -> None:
    result = invoke("run", str(goblet_config), "--out", str(tmp_path / "runs"), "--set", "optimizer.budget=20",
                    "--jobs", "1")
    assert result.exit_code == 0, result.stderr
    run_dir = Path(result.stdout.strip().splitlines()[-1])
    assert run_dir.parent == tmp_path / "runs"
    assert {path.name for path in run_dir.iterdir()} == {"config.yaml", "evaluations.mcap", "summary.json"}
    with open(run_dir / "evaluations.mcap", "rb") as stream:
        messages = [(channel.topic, json.loads(message.data)) for _, channel, message
                    in make_reader(stream).iter_messages(topics=[EVALUATION_TOPIC, KINEMATIC_TOPIC])]
    records = [message for topic, message in messages if topic == EVALUATION_TOPIC]
    modelled = [message for topic, message in messages if topic == KINEMATIC_TOPIC]
    assert modelled and all(set(KinematicRecord.json_schema()["required"]) <= set(m) for m in modelled)
    for rim_index in (0, 1):
        mine = [record for record in records if record["rim_index"] == rim_index]
        told = [m for m in modelled if m["rim_index"] == rim_index and not m["simulated"]]
        # every iteration is an evaluation (simulated or screened) or an orientation the guide's model answered
        assert sorted(r["iteration"] for r in mine + told) == list(range(1, len(mine) + len(told) + 1))
        sent = {m["iteration"] for m in modelled if m["rim_index"] == rim_index and m["simulated"]}
        assert sent == {r["iteration"] for r in mine if not r.get("screened")}  # each simulated grasp was modelled
        simulated = [record for record in mine if not record.get("screened")]
        screened = [record for record in mine if record.get("screened")]
        assert len(simulated) == 20  # the budget counts simulated grasps only
        assert all(record["status"] == "collision_initially" and record["penetration"] > 0 for record in screened)
    assert all("contacts" in record and len(record["quaternion"]) == 4 for record in records)
    assert all(set(EVALUATION_SCHEMA["required"]) <= set(record) for record in records)
    assert all(set(GraspPose.json_schema()["required"]) <= set(record) for record in records)
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"] is True
    assert [row["evaluations"] for row in summary["rim_points"]] == [20, 20]
    assert [row["screened"] for row in summary["rim_points"]] == [
        sum(1 for r in records if r["rim_index"] == index and r.get("screened")) for index in (0, 1)]
    for row in summary["rim_points"]:
        best = max((r for r in records if r["rim_index"] == row["rim_index"]), key=lambda r: r["objective"])
        assert row["best_objective"] == best["objective"] and row["best_quaternion"] == best["quaternion"]


def test_logged_contacts_recompute_the_logged_epsilon(goblet_config: Path, tmp_path: Path) -> None:
    result = invoke("run", str(goblet_config), "--out", str(tmp_path), "--set", "optimizer.budget=20", "--jobs", "1")
    records, complete = read_evaluations(Path(result.stdout.splitlines()[-1]) / "evaluations.mcap")
    assert complete
    touching = [record for record in records if record.contacts]
    assert touching, "no evaluation touched the goblet"
    for record in touching:
        contacts = record.contacts
        recomputed = epsilon(np.array([c.point for c in contacts]), np.array([c.normal for c in contacts]),
                             np.array([c.mu for c in contacts]), np.array(record.center),
                             record.torque_scale, record.cone_edges, np.array([c.torsion for c in contacts]))
        assert recomputed == pytest.approx(record.epsilon, rel=1e-9, abs=1e-12)


def test_bad_config_exits_2_names_the_field_and_writes_nothing(goblet_config: Path, tmp_path: Path) -> None:
    out = tmp_path / "runs"
    result = invoke("run", str(goblet_config), "--out", str(out), "--set", "optimizer.budget=-3",
                    "--set", "gripper.prest=cyl")
    assert result.exit_code == 2
    assert "error: optimizer.budget: must be > 0" in result.stderr
    assert "error: gripper.prest: unknown key" in result.stderr
    assert "Traceback" not in result.output
    assert not out.exists()


def test_missing_mesh_or_bad_rim_point_names_it_before_any_folder(goblet_config: Path, tmp_path: Path) -> None:
    out = tmp_path / "runs"
    result = invoke("run", str(goblet_config), "--out", str(out), "--set", "object.mesh=no/such/cup.stl")
    assert result.exit_code == 2 and "no/such/cup.stl" in result.stderr and "object.mesh" in result.stderr
    result = invoke("run", str(goblet_config), "--out", str(out), "--set", "rim_points.points=[[1, 1, 1]]")
    assert result.exit_code == 2 and "rim_points.points" in result.stderr
    result = invoke("run", str(goblet_config), "--out", str(out), "--set", "gripper.preset=fist")
    assert result.exit_code == 2 and "fist" in result.stderr
    assert not out.exists()


@pytest.mark.parametrize("batch", ["1", "3"])
def test_same_config_and_seed_give_the_same_records(goblet_config: Path, tmp_path: Path, batch: str) -> None:
    folders = []
    for jobs in ("1", "2"):
        result = invoke("run", str(goblet_config), "--out", str(tmp_path), "--jobs", jobs,
                        "--set", f"optimizer.batch={batch}")
        assert result.exit_code == 0, result.stderr
        folders.append(Path(result.stdout.splitlines()[-1]))
    first, second = (comparable(read_evaluations(folder / "evaluations.mcap")[0]) for folder in folders)
    assert sum(not record.get("screened") for record in first) == 12 and first == second
    assert folders[0] != folders[1]


@pytest.mark.parametrize("method", ["random", "tpe", "cmaes", "soo", "direct"])
def test_the_example_runs_with_any_method_set_alone(method: str, tmp_path: Path) -> None:
    example = Path(__file__).resolve().parents[1] / "configs" / "example.yaml"
    result = invoke("run", str(example), "--out", str(tmp_path), "--jobs", "1", "--set", f"optimizer.method={method}",
                    "--set", "optimizer.budget=3", "--set", "rim_points.count=1", "--set", "robustness.trials=0")
    assert result.exit_code == 0, result.stderr
    summary = json.loads((Path(result.stdout.splitlines()[-1]) / "summary.json").read_text())
    assert summary["method"] == method and summary["complete"] and summary["rim_points"][0]["evaluations"] == 3


def test_a_budget_no_method_can_hold_is_refused_with_its_limit(goblet_config: Path, tmp_path: Path) -> None:
    result = invoke("run", str(goblet_config), "--out", str(tmp_path / "runs"), "--set",
                    "optimizer.budget=1000000000")
    assert result.exit_code == 2 and "Traceback" not in result.output
    assert "error: optimizer.budget: bamsoo holds at most 20000 evaluations per search, got 1000000000" in \
        result.stderr
    assert not (tmp_path / "runs").exists()


def test_screening_off_simulates_every_orientation_and_marks_none(goblet_config: Path, tmp_path: Path) -> None:
    runs = {}
    for screen in ("true", "false"):
        result = invoke("run", str(goblet_config), "--out", str(tmp_path / screen), "--jobs", "1",
                        "--set", f"optimizer.screen={screen}", "--set", "optimizer.budget=20")
        runs[screen] = read_evaluations(Path(result.stdout.splitlines()[-1]) / "evaluations.mcap")[0]
    assert not any(record.screened for record in runs["false"]) and len(runs["false"]) == 40
    screened = [record for record in runs["true"] if record.screened]
    assert screened and len(runs["true"]) == 40 + len(screened)
    for record in screened:  # the collision band of the objective, told to the optimiser as a real value
        assert record.status == "collision_initially" and record.steps == 0
        assert record.objective == objective_for("collision_initially", 0.0, False, record.penetration, 0.0)


def test_a_batched_screened_run_cut_anywhere_resumes_to_the_uninterrupted_one(goblet_config: Path,
                                                                              tmp_path: Path) -> None:
    options = ["--jobs", "1", "--set", "optimizer.batch=3", "--set", "optimizer.budget=14", "--set",
               "robustness.trials=0"]
    result = invoke("run", str(goblet_config), "--out", str(tmp_path), *options)
    run_dir = Path(result.stdout.splitlines()[-1])
    full, _ = read_evaluations(run_dir / "evaluations.mcap")
    modelled = read_kinematic(run_dir / "evaluations.mcap")
    assert any(record.screened for record in full) and any(not record.simulated for record in modelled)
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    for cut in (1, 5, 11, len(full) - 1):  # inside batches, between them, and with screened records around
        (run_dir / "summary.json").unlink()
        kept = [record for record in full if record.iteration <= cut or record.rim_index == 1]
        with EvaluationLog(run_dir / "evaluations.mcap", config) as log:
            for record in kept:
                log.write(record)
            for record in modelled:
                if record.iteration <= cut or record.rim_index == 1:
                    log.write_kinematic(record)
        result = invoke("run", "--resume", str(run_dir), "--jobs", "1")
        assert result.exit_code == 0, result.stderr
        records, complete = read_evaluations(run_dir / "evaluations.mcap")
        assert complete and comparable(records) == comparable(full)


def test_progress_counts_simulated_grasps_against_the_budget(capsys: pytest.CaptureFixture[str]) -> None:
    from quatgrasp.experiment.cli import PlainProgress

    progress = PlainProgress()
    progress.start(Path("runs/x-1"), {0: 2}, {0: 0})
    screened = evaluation(status="collision_initially", penetration=0.003, screened=True)
    dropped, success = evaluation(status="object_dropped", epsilon=-0.1), evaluation(epsilon=0.02)
    for record in (screened, dropped, screened, success):
        progress.update(record)
    lines = capsys.readouterr().err.splitlines()
    assert lines == [f"run folder: {Path('runs/x-1')}",
                     f"rim 0: 1/2 simulated, 1 screened, best objective {dropped.objective:.4g} (object_dropped)",
                     f"rim 0: 2/2 simulated, 2 screened, best objective {success.objective:.4g} (success)"]


def test_run_folders_never_collide(tmp_path: Path) -> None:
    folders = {new_run_dir(tmp_path, "same") for _ in range(50)}
    assert len(folders) == 50 and all(folder.is_dir() for folder in folders)


def _start_run(config: Path, out: Path, budget: int) -> subprocess.Popen:
    """A real `quatgrasp run` in its own process (as a user starts it)."""
    command = [sys.executable, "-m", "quatgrasp", "run", str(config), "--out", str(out), "--jobs", "1",
               "--set", f"optimizer.budget={budget}"]
    return subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            env={**os.environ, "CI": "1"})


def _wait_for_records(out: Path, process: subprocess.Popen, at_least: int) -> Path:
    """Poll the run's log until it holds `at_least` evaluations; returns the run folder."""
    deadline = time.monotonic() + 120
    while time.monotonic() < deadline:
        logs = list(out.glob("*/evaluations.mcap"))
        if logs and len(read_evaluations(logs[0])[0]) >= at_least:
            return logs[0].parent
        assert process.poll() is None, process.communicate()
        time.sleep(0.01)
    raise AssertionError("the run wrote no evaluations in time")


def test_killed_run_is_incomplete_and_resumes_to_the_uninterrupted_result(goblet_config: Path,
                                                                           tmp_path: Path) -> None:
    budget = 40
    reference = invoke("run", str(goblet_config), "--out", str(tmp_path / "reference"), "--jobs", "1",
                       "--set", f"optimizer.budget={budget}")
    reference_dir = Path(reference.stdout.splitlines()[-1])
    expected = comparable(read_evaluations(reference_dir / "evaluations.mcap")[0])

    out = tmp_path / "killed"
    process = _start_run(goblet_config, out, budget)
    run_dir = _wait_for_records(out, process, at_least=10)
    process.send_signal(signal.SIGKILL)  # at least 70 grasps and the robustness study are to come
    stdout, stderr = process.communicate()
    salvaged, complete = read_evaluations(run_dir / "evaluations.mcap")
    assert process.returncode == -signal.SIGKILL and not complete  # the kill, not the run's end, stopped it
    assert not stdout and f"run folder: {run_dir}" in stderr.splitlines()  # named as the run started
    assert len(salvaged) >= 10  # what was flushed before the kill is all there
    for rim in {record["rim_index"] for record in expected}:  # the rim points' searches run side by side
        salvaged_here = [record for record in comparable(salvaged) if record["rim_index"] == rim]
        expected_here = [record for record in expected if record["rim_index"] == rim]
        assert salvaged_here == expected_here[: len(salvaged_here)]

    result = invoke("run", "--resume", str(run_dir), "--jobs", "1")
    assert result.exit_code == 0, result.stderr
    assert Path(result.stdout.splitlines()[-1]) == run_dir
    records, complete = read_evaluations(run_dir / "evaluations.mcap")
    assert complete and comparable(records) == expected
    assert not list(run_dir.glob("*.resuming"))
    summary = json.loads((run_dir / "summary.json").read_text())
    reference_summary = json.loads((reference_dir / "summary.json").read_text())
    for row, reference_row in zip(summary["rim_points"], reference_summary["rim_points"], strict=True):
        for key in ("best_quaternion", "best_objective", "best_epsilon", "status", "evaluations", "first_success"):
            assert row[key] == reference_row[key]


def _worker_processes(parent: int) -> list[int]:
    """Process ids of the spawned worker processes of `parent` (Linux /proc)."""
    children = Path(f"/proc/{parent}/task/{parent}/children").read_text().split()
    return [int(pid) for pid in children
            if b"spawn_main" in Path(f"/proc/{pid}/cmdline").read_bytes()]


@pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="finds worker processes through /proc")
def test_a_worker_killed_during_a_run_costs_only_its_task(goblet_config: Path, tmp_path: Path) -> None:
    budget = 40
    reference = invoke("run", str(goblet_config), "--out", str(tmp_path / "reference"), "--jobs", "1",
                       "--set", f"optimizer.budget={budget}")
    expected = comparable(read_evaluations(Path(reference.stdout.splitlines()[-1]) / "evaluations.mcap")[0])

    out = tmp_path / "run"
    command = [sys.executable, "-m", "quatgrasp", "run", str(goblet_config), "--out", str(out), "--jobs", "2",
               "--set", f"optimizer.budget={budget}"]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               env={**os.environ, "CI": "1"})
    _wait_for_records(out, process, at_least=6)
    deadline = time.monotonic() + 60  # the parent logs screened orientations before the workers are up
    while len(workers := _worker_processes(process.pid)) < 2 and time.monotonic() < deadline:
        time.sleep(0.01)
    assert len(workers) == 2
    os.kill(workers[0], signal.SIGKILL)                                 # mid-search: both rim points running
    stdout, stderr = process.communicate(timeout=300)
    assert process.returncode == 0, stderr
    run_dir = Path(stdout.splitlines()[-1])
    records, complete = read_evaluations(run_dir / "evaluations.mcap")
    assert complete and comparable(records) == expected                # each evaluation once, as without the kill
    assert json.loads((run_dir / "summary.json").read_text())["complete"]


def test_ctrl_c_closes_the_log_and_exits_130(goblet_config: Path, tmp_path: Path) -> None:
    out = tmp_path / "interrupted"
    process = _start_run(goblet_config, out, budget=200)
    run_dir = _wait_for_records(out, process, at_least=3)
    process.send_signal(signal.SIGINT)
    stdout, stderr = process.communicate(timeout=60)
    assert process.returncode == 130, stderr
    assert stdout.strip().splitlines()[-1] == str(run_dir)
    assert f"--resume {run_dir}" in stderr
    with open(run_dir / "evaluations.mcap", "rb") as stream:  # finished: the seeking reader accepts it
        assert make_reader(stream).get_summary() is not None
    records, complete = read_evaluations(run_dir / "evaluations.mcap")
    assert not complete and records
    assert json.loads((run_dir / "summary.json").read_text())["complete"] is False


def test_resume_refuses_a_log_from_another_setup(goblet_config: Path, tmp_path: Path) -> None:
    result = invoke("run", str(goblet_config), "--out", str(tmp_path), "--jobs", "1")
    run_dir = Path(result.stdout.splitlines()[-1])
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    config["optimizer"]["seed"] = 5
    (run_dir / "config.yaml").write_text(yaml.safe_dump(config))
    result = invoke("run", "--resume", str(run_dir), "--jobs", "1")
    assert result.exit_code == 2
    assert "cannot be resumed" in result.stderr


def test_run_needs_exactly_one_of_config_and_resume(goblet_config: Path, tmp_path: Path) -> None:
    assert invoke("run").exit_code == 2
    result = invoke("run", str(goblet_config), "--resume", str(tmp_path))
    assert result.exit_code == 2 and "exactly one" in result.stderr
    result = invoke("run", "--resume", str(tmp_path))
    assert result.exit_code == 2 and "not a run folder" in result.stderr


def test_validate_prints_rim_points_and_writes_a_preview(goblet_config: Path, tmp_path: Path,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.chdir(tmp_path)
    result = invoke("validate", str(goblet_config))
    assert result.exit_code == 0, result.stderr
    lines = result.stdout.splitlines()
    assert sum(line.startswith("rim ") for line in lines) == 2
    preview = tmp_path / "runs" / "validate-goblet.png"
    assert lines[-1] == str(Path("runs") / "validate-goblet.png")
    assert preview.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_resume_salvages_the_file_of_a_killed_resume_too(goblet_config: Path, tmp_path: Path) -> None:
    result = invoke("run", str(goblet_config), "--out", str(tmp_path), "--jobs", "1")
    run_dir = Path(result.stdout.splitlines()[-1])
    full, _ = read_evaluations(run_dir / "evaluations.mcap")
    (run_dir / "evaluations.mcap").rename(run_dir / "evaluations.mcap.resuming")
    config = yaml.safe_load((run_dir / "config.yaml").read_text())
    with EvaluationLog(run_dir / "evaluations.mcap", config) as log:
        for record in full[:3]:
            log.write(record)
    result = invoke("run", "--resume", str(run_dir), "--jobs", "1")
    assert result.exit_code == 0, result.stderr
    records, complete = read_evaluations(run_dir / "evaluations.mcap")
    assert complete and comparable(records) == comparable(full)
    assert in_rim_order(records) == in_rim_order(full)  # timings too: every record was replayed, none re-simulated
    assert not (run_dir / "evaluations.mcap.resuming").exists()


def test_resume_of_a_run_killed_after_its_last_study_completes_the_log(goblet_config: Path, tmp_path: Path) -> None:
    result = invoke("run", str(goblet_config), "--out", str(tmp_path), "--jobs", "1", "--set", "robustness.trials=3")
    run_dir = Path(result.stdout.splitlines()[-1])
    log_path = run_dir / "evaluations.mcap"
    records, studies, modelled = read_evaluations(log_path)[0], read_answers(log_path), read_kinematic(log_path)
    assert sum(not record.screened for record in records) == 12 and len(studies) == 2
    # killed after the last study was flushed, before the log was marked complete and summary.json written
    (run_dir / "summary.json").unlink()
    with EvaluationLog(log_path, yaml.safe_load((run_dir / "config.yaml").read_text())) as log:
        for record in records:
            log.write(record)
        for record in modelled:
            log.write_kinematic(record)
        for study in studies:
            log.write_answer(study)
    assert not read_evaluations(log_path)[1]

    result = invoke("run", "--resume", str(run_dir), "--jobs", "1")
    assert result.exit_code == 0, result.stderr
    resumed, complete = read_evaluations(log_path)
    assert complete and in_rim_order(resumed) == in_rim_order(records)  # timings too: replayed
    assert read_answers(log_path) == studies and in_rim_order(read_kinematic(log_path)) == in_rim_order(modelled)
    summary = json.loads((run_dir / "summary.json").read_text())
    reported = load_run(run_dir)
    assert summary["complete"] and reported.complete and reported.summary.to_dict() == summary and not reported.notes


def test_resume_refuses_a_run_of_another_results_version_and_writes_nothing(goblet_config: Path, tmp_path: Path,
                                                                            monkeypatch: pytest.MonkeyPatch) -> None:
    result = invoke("run", str(goblet_config), "--out", str(tmp_path), "--jobs", "1", "--set", "optimizer.budget=2",
                    "--set", "robustness.trials=0")
    run_dir = Path(result.stdout.splitlines()[-1])
    (run_dir / "summary.json").unlink()                      # killed: only the log says which version made it

    def snapshot() -> dict[str, tuple[bytes, int]]:
        return {path.name: (path.read_bytes(), path.stat().st_mtime_ns) for path in run_dir.iterdir()}

    before = snapshot()
    monkeypatch.setattr(run_state, "RESULTS_VERSION", RESULTS_VERSION + 1)  # quatgrasp after an upgrade
    result = invoke("run", "--resume", str(run_dir), "--jobs", "1")
    assert result.exit_code == 2
    assert (f"error: {run_dir}: made with results version {RESULTS_VERSION}, but this quatgrasp makes results "
            f"version {RESULTS_VERSION + 1}") in result.stderr
    assert f"quatgrasp run {run_dir / 'config.yaml'}" in result.stderr and "Traceback" not in result.output
    assert snapshot() == before

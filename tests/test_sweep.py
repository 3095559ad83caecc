"""`quatgrasp sweep`: sweep files, naming, verdict, JUnit, and tiny real sweeps on local processes."""

from __future__ import annotations

import dataclasses
import json
import xml.etree.ElementTree as ElementTree
from pathlib import Path

import numpy as np
import yaml
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quatgrasp.errors import InputError
from quatgrasp.resources import configs_dir
from quatgrasp.experiment.config import apply_overrides
from quatgrasp.experiment.log import read_evaluations, read_kinematic, read_answers
from quatgrasp.experiment.summary import summarize_rim_point
from quatgrasp.report.sweep_plots import group_axes, success_curve
from quatgrasp.report.sweep_rows import SweepRow
from quatgrasp.experiment.folders import RunEntry
from quatgrasp.sweep.results import verdict, write_junit
from quatgrasp.sweep.spec import format_override, load_sweep
from tests.record_helpers import evaluation
from sweep_helpers import comparable_rows, invoke, kill_sweep_after_its_first_run, write_base_config, write_sweep

SCALARS = st.one_of(st.integers(-10**6, 10**6), st.floats(allow_nan=False, allow_infinity=False), st.booleans(),
                    st.none(), st.text(alphabet=st.characters(blacklist_categories=("Cs", "Cc")), max_size=12))


@settings(max_examples=200, deadline=None)
@given(value=st.one_of(SCALARS, st.lists(SCALARS, max_size=4)))
def test_override_text_reads_back_as_the_same_value(value):
    """Matrix values travel as `key=value` text through the config's YAML override parser, unchanged."""
    parsed = apply_overrides({}, [format_override("a.b", value)])["a"]["b"]
    assert parsed == value and type(parsed) is type(value)


def test_matrix_expands_to_the_product_with_stable_names(tmp_path: Path):
    write_base_config(tmp_path)
    sweep = write_sweep(tmp_path, {"optimizer.method": ["random", "soo"], "optimizer.seed": [0, 1, 2]})
    spec = load_sweep(sweep)
    names = [run.name for run in spec.runs]
    assert len(names) == len(set(names)) == 6
    assert names[0].startswith("method-random_seed-0_") and names[-1].startswith("method-soo_seed-2_")
    assert [run.config.optimizer.seed for run in spec.runs] == [0, 1, 2, 0, 1, 2]
    assert [run.name for run in load_sweep(sweep).runs] == names          # a re-run finds the same folders
    grown = write_sweep(tmp_path, {"optimizer.method": ["random", "soo"], "optimizer.seed": [0, 1, 2, 3]})
    grown_names = [run.name for run in load_sweep(grown).runs]
    assert set(names) < set(grown_names) and len(grown_names) == 8       # a bigger matrix only adds runs


def test_set_and_command_line_overrides_apply_to_every_run(tmp_path: Path):
    write_base_config(tmp_path)
    sweep = write_sweep(tmp_path, {"optimizer.seed": [0, 1]}, settings={"optimizer.budget": 7})
    spec = load_sweep(sweep, ["rim_points.count=3"])
    assert {(run.config.optimizer.budget, run.config.rim_points.count) for run in spec.runs} == {(7, 3)}
    assert load_sweep(sweep).runs[0].name != spec.runs[0].name            # the digest sees the override


def test_mapping_values_set_several_keys_and_name_the_run(tmp_path: Path):
    write_base_config(tmp_path)
    sweep = write_sweep(tmp_path, {"optimizer": [
        {"method": "bamsoo"},
        {"label": "paper", "method": "bamsoo", "options.domain": "s3", "options.split": "octree"}]})
    plain, paper = load_sweep(sweep).runs
    assert plain.name.startswith("optimizer-bamsoo_") and paper.name.startswith("optimizer-paper_")
    assert paper.matrix_values == {"optimizer": "paper"}
    options = paper.config.resolved()["optimizer"]["options"]
    assert (options["domain"], options["split"]) == ("s3", "octree")
    assert plain.config.resolved()["optimizer"]["budget"] == paper.config.resolved()["optimizer"]["budget"] == 4


def test_paths_are_relative_to_the_sweep_file(tmp_path: Path):
    base = write_base_config(tmp_path / "configs")
    mesh = tmp_path / "meshes" / "cup.stl"
    mesh.parent.mkdir()
    mesh.write_bytes(Path(yaml_mesh(base)).read_bytes())
    sweep = write_sweep(tmp_path / "configs", {"object.mesh": ["../meshes/cup.stl"]})
    (run,) = load_sweep(sweep).runs
    assert Path(run.config.object.mesh) == mesh.resolve()
    assert run.name.startswith("mesh-cup_")


def yaml_mesh(config: Path) -> str:
    import yaml

    return yaml.safe_load(config.read_text())["object"]["mesh"]


def test_several_bases_become_a_matrix_axis(tmp_path: Path):
    write_base_config(tmp_path / "a")
    write_base_config(tmp_path / "b", budget=5)
    (tmp_path / "a" / "base.yaml").rename(tmp_path / "a" / "goblet.yaml")
    (tmp_path / "b" / "base.yaml").rename(tmp_path / "b" / "goblet_short.yaml")
    sweep = tmp_path / "both.yaml"
    sweep.write_text("base: [a/goblet.yaml, b/goblet_short.yaml]\nmatrix: {optimizer.seed: [0, 1]}\n")
    spec = load_sweep(sweep)
    assert spec.axes == ["base", "optimizer.seed"]
    assert [run.matrix_values["base"] for run in spec.runs] == ["goblet", "goblet", "goblet_short", "goblet_short"]
    assert [run.config.optimizer.budget for run in spec.runs] == [4, 4, 5, 5]


@pytest.mark.parametrize("text, expected", [
    ("base: base.yaml\nmatrix: {optimizer.budgt: [1, 2]}\n", "optimizer.budgt: unknown key"),
    ("base: base.yaml\nmatrix: {}\n", "matrix: is empty"),
    ("base: base.yaml\n", "matrix: is empty"),
    ("base: base.yaml\nmatrix: {optimizer.seed: 3}\n", "matrix.optimizer.seed: must be a non-empty list"),
    ("base: base.yaml\nmatrix: {optimizer.seed: [1, 1]}\n", "matrix.optimizer.seed: two values share"),
    ("base: nowhere.yaml\nmatrix: {optimizer.seed: [1]}\n", "base: config file not found: nowhere.yaml"),
    ("base: base.yaml\nmatrix: {optimizer.seed: [0]}\nrepeat: 2\n", "unknown key 'repeat'"),
    ("base: base.yaml\nmatrix: {optimizer.method: [random, annealing]}\n", "unknown optimiser 'annealing'"),
    ("base: base.yaml\nmatrix: [optimizer.seed]\n", "matrix: is empty"),
    ("base: base.yaml\nmatrix: {gripper.approach: [0.0, 0]}\n", "same resolved config"),
    ("base: [base.yaml\n", "invalid YAML"),
])
def test_bad_sweep_files_exit_2_naming_the_problem(tmp_path: Path, text: str, expected: str):
    write_base_config(tmp_path)
    sweep = tmp_path / "bad.yaml"
    sweep.write_text(text, encoding="utf-8")
    result = invoke("sweep", sweep, "--out", tmp_path / "out")
    assert result.exit_code == 2, result.output
    assert expected in result.output and result.output.startswith("error: ")
    assert not (tmp_path / "out").exists()                                # nothing written for bad input


def test_unreachable_scheduler_and_bad_options_exit_2(tmp_path: Path):
    import socket

    write_base_config(tmp_path)
    sweep = write_sweep(tmp_path, {"optimizer.seed": [0]})
    with socket.socket() as probe:                                        # a port nobody listens on
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    result = invoke("sweep", sweep, "--out", tmp_path / "out", "--scheduler", f"tcp://127.0.0.1:{port}")
    assert result.exit_code == 2 and "cannot reach the Dask scheduler" in result.output
    assert invoke("sweep", sweep, "--jobs", "0").exit_code == 2
    result = invoke("sweep", sweep, "--fail-under", "0", "--fail-share", "1.5")
    assert result.exit_code == 2 and "--fail-share" in result.output


def test_a_second_sweep_into_a_busy_folder_exits_2(tmp_path: Path):
    from quatgrasp.experiment.folders import SweepFolder

    write_base_config(tmp_path)
    sweep = write_sweep(tmp_path, {"optimizer.seed": [0]})
    with SweepFolder(tmp_path / "out" / "tiny").lock():
        result = invoke("sweep", sweep, "--out", tmp_path / "out")
    assert result.exit_code == 2 and "another quatgrasp sweep is running" in result.output


def _rows(epsilons, first_success=None, complete=True) -> list[SweepRow]:
    return [SweepRow(run=f"r{index // 2}", values={}, rim_index=index % 2, best_epsilon=epsilon, best_objective=epsilon,
                     status="success", evaluations=3, first_success=first_success, wall_time_s=0.5, complete=complete)
            for index, epsilon in enumerate(epsilons)]


def test_verdict_fails_only_when_more_than_the_share_is_below():
    rows = _rows([0.1, 0.0, None, -1.0])                                   # 3 of 4 below 0.05 (None counts)
    assert verdict(rows, 0.05).below == 3
    assert verdict(rows, 0.05, 0.74).failed and not verdict(rows, 0.05, 0.75).failed
    assert verdict(rows, -2.0).below == 1 and verdict(rows, 0.0).below == 2   # None is below; 0.0 is not below 0.0
    assert not verdict(rows[:2], -2.0).failed
    assert not verdict(rows, None).failed
    assert verdict([], 0.0).failed                                         # nothing ran: no pass
    with pytest.raises(InputError, match="--fail-share"):
        verdict(rows, 0.0, 1.0)


def test_junit_has_one_case_per_run_with_failures_and_errors(tmp_path: Path):
    rows = _rows([0.1, 0.2, 0.1, -0.3]) + _rows([0.4, 0.5], complete=False)
    rows[4:] = [dataclasses.replace(row, run="r2") for row in rows[4:]]
    runs = [RunEntry(f"r{index}", {"optimizer.seed": index}, tmp_path / f"r{index}") for index in range(3)]
    root = ElementTree.parse(write_junit(tmp_path / "junit.xml", "s", runs, rows, verdict(rows, 0.0))).getroot()
    cases = root.findall("./testsuite/testcase")
    assert [case.get("name") for case in cases] == ["r0", "r1", "r2"]
    assert [case.find("failure") is not None for case in cases] == [False, True, False]
    assert [case.find("error") is not None for case in cases] == [False, False, True]
    assert (root.get("tests"), root.get("failures"), root.get("errors")) == ("3", "1", "1")
    assert cases[1].find("properties/property").attrib == {"name": "optimizer.seed", "value": "1"}
    assert "rim 1" in cases[1].find("failure").text and "rim 0" not in cases[1].find("failure").text


def test_success_curve_and_groups_have_known_answers():
    rows = [row for first in (1, 3, None, 3) for row in _rows([0.1], first_success=first)]
    assert success_curve(rows, 4).tolist() == [0.25, 0.25, 0.75, 0.75]
    assert group_axes(["base", "optimizer.method", "optimizer.seed", "object.mesh", "optimizer.budget"]) == [
        "optimizer.method", "optimizer.budget"]



def test_junit_agrees_with_a_verdict_that_allows_a_share_below(tmp_path: Path):
    """1 of 4 rim points below 0 passes with --fail-share 0.25: no failed test case, the rim point named in
    the run's output; without the share it fails, and so does that run's test case."""
    rows = _rows([0.1, 0.2, 0.1, -0.3])
    runs = [RunEntry(f"r{index}", {}, tmp_path / f"r{index}") for index in range(2)]
    passed = verdict(rows, 0.0, 0.25)
    root = ElementTree.parse(write_junit(tmp_path / "junit.xml", "s", runs, rows, passed)).getroot()
    assert not passed.failed and root.get("failures") == "0" and not root.findall(".//failure")
    output = [case.find("system-out").text for case in root.findall(".//testcase")]
    assert "below" not in output[0] and "1 of 2 rim points have best epsilon below 0 (rim 1)" in output[1]
    assert passed.message in output[1]
    failed = verdict(rows, 0.0, 0.0)
    root = ElementTree.parse(write_junit(tmp_path / "junit.xml", "s", runs, rows, failed)).getroot()
    assert failed.failed and root.get("failures") == "1" and "rim 1" in root.find(".//failure").text
    unjudged = ElementTree.parse(write_junit(tmp_path / "junit.xml", "s", runs, rows, verdict(rows, None))).getroot()
    assert unjudged.get("failures") == "0" and "below" not in ElementTree.tostring(unjudged, encoding="unicode")

def test_a_method_that_succeeded_everywhere_reaches_100_percent_at_its_budget():
    """The curve's axis counts simulated grasps: a success on the last of 4, logged at iteration 9 after
    screened and model-answered orientations, is within the budget."""
    screened = dict(status="collision_initially", penetration=0.002, screened=True)
    records = [evaluation(iteration=1, **screened), *(evaluation(iteration=i, status="object_missed",
                                                                 miss_distance=0.01) for i in (3, 5, 7)),
               evaluation(iteration=8, **screened), evaluation(iteration=9, epsilon=0.04)]
    rim = summarize_rim_point(0, None, records, 1.0, kinematic_evaluations=3)
    rows = [dataclasses.replace(row, evaluations=rim.evaluations, first_success=rim.first_success)
            for row in _rows([0.04, 0.04])]
    assert success_curve(rows, rim.evaluations).tolist() == [0.0, 0.0, 0.0, 1.0]

def test_worker_finds_bundled_meshes_under_its_own_install(tmp_path: Path):
    from quatgrasp.resources import models_dir
    from quatgrasp.experiment.execute import localize_paths

    user_mesh = tmp_path / "cup.stl"
    user_mesh.write_text("solid cup\nendsolid cup\n")
    config = {"object": {"mesh": "/elsewhere/site-packages/quatgrasp/_data/models/objects/goblet_tall.stl"},
              "gripper": {"model": "sdh"}}
    moved = localize_paths(config, "/elsewhere/site-packages/quatgrasp/_data/models")
    assert moved["object"]["mesh"] == str(models_dir() / "objects" / "goblet_tall.stl")
    assert moved["gripper"]["model"] == "sdh" and config["object"]["mesh"].startswith("/elsewhere")
    for unchanged in (str(user_mesh), "/data/not/bundled.stl"):
        assert localize_paths({"object": {"mesh": unchanged}}, "/elsewhere")["object"]["mesh"] == unchanged


def _run_folders(sweep_dir: Path) -> list[Path]:
    return sorted(path for path in sweep_dir.iterdir() if (path / "config.yaml").is_file())


def test_local_sweep_writes_run_folders_summary_junit_and_skips_finished_runs(tmp_path: Path):
    write_base_config(tmp_path)
    sweep = write_sweep(tmp_path, {"optimizer.method": ["random", "soo"]})
    result = invoke("sweep", sweep, "--out", tmp_path / "out", "--jobs", "2")
    assert result.exit_code == 0, result.output
    sweep_dir = tmp_path / "out" / "tiny"
    assert result.stdout.strip().splitlines()[-1] == str(sweep_dir)
    folders = _run_folders(sweep_dir)
    assert len(folders) == 2
    for folder in folders:
        records, complete = read_evaluations(folder / "evaluations.mcap")
        simulated = [record for record in records if not record.screened]
        assert complete and len(simulated) == 8                             # 2 rim points x budget 4
        told = [r for r in read_kinematic(folder / "evaluations.mcap") if not r.simulated]  # the model answered
        logged = sorted((record.rim_index, record.iteration) for record in [*records, *told])
        per_rim = {rim: sum(1 for index, _ in logged if index == rim) for rim in (0, 1)}
        assert logged == [(rim, iteration) for rim in (0, 1) for iteration in range(1, per_rim[rim] + 1)]
        run_summary = json.loads((folder / "summary.json").read_text())
        assert run_summary["complete"] is True
        # each rim point's best grasp was re-simulated under perturbation, logged and summarised
        assert [len(answer.study.samples) for answer in read_answers(folder / "evaluations.mcap")] == [3, 3]
        assert all(point["robustness"]["trials"] == 3 for point in run_summary["rim_points"])
    document = json.loads((sweep_dir / "summary.json").read_text())
    assert len(document["rows"]) == 4 and {row["optimizer.method"] for row in document["rows"]} == {"random", "soo"}
    header = (sweep_dir / "summary.csv").read_text().splitlines()[0].split(",")
    assert header[:2] == ["run", "optimizer.method"] and {"best_epsilon", "first_success"} <= set(header)
    assert len(ElementTree.parse(sweep_dir / "junit.xml").getroot().findall(".//testcase")) == 2
    assert (sweep_dir / "comparison.png").stat().st_size > 1000

    stamps = {folder: (folder / "evaluations.mcap").stat().st_mtime_ns for folder in folders}
    best = max(row["best_epsilon"] for row in document["rows"])
    again = invoke("sweep", sweep, "--out", tmp_path / "out", "--jobs", "2", "--fail-under", best + 1.0)
    assert again.exit_code == 1 and "2 already finished, 0 to run" in again.output and "FAIL" in again.output
    assert {folder: (folder / "evaluations.mcap").stat().st_mtime_ns for folder in folders} == stamps
    assert comparable_rows(json.loads((sweep_dir / "summary.json").read_text())["rows"]) == comparable_rows(
        document["rows"])
    listed = invoke("sweep", sweep, "--out", tmp_path / "out", "--list")
    assert listed.exit_code == 0 and listed.stdout.count("\tfinished") == 2
    passing = invoke("sweep", sweep, "--out", tmp_path / "out", "--fail-under", "-1000")
    assert passing.exit_code == 0 and "PASS" in passing.output
    # below the best, within the allowed share: the verdict passes, and so does every JUnit test case
    below_runs = {row["run"] for row in document["rows"] if row["best_epsilon"] < best}
    assert below_runs, "the tiny sweep's rim points should not all tie"
    allowed = invoke("sweep", sweep, "--out", tmp_path / "out", "--fail-under", best, "--fail-share", "0.75")
    assert allowed.exit_code == 0 and "PASS" in allowed.output
    cases = ElementTree.parse(sweep_dir / "junit.xml").getroot().findall(".//testcase")
    assert not [case for case in cases if case.find("failure") is not None]
    assert {case.get("name") for case in cases if "within the allowed share" in case.find("system-out").text} == \
        below_runs
    strict = invoke("sweep", sweep, "--out", tmp_path / "out", "--fail-under", best, "--fail-share", "0")
    assert strict.exit_code == 1 and "FAIL" in strict.output
    root = ElementTree.parse(sweep_dir / "junit.xml").getroot()
    assert {case.get("name") for case in root.findall(".//testcase") if case.find("failure") is not None} == \
        below_runs and root.get("failures") == str(len(below_runs))


def test_report_on_a_sweep_folder_links_every_run(tmp_path: Path):
    write_base_config(tmp_path, budget=3, rim_count=1)
    sweep = write_sweep(tmp_path, {"optimizer.seed": [0, 1]})
    assert invoke("sweep", sweep, "--out", tmp_path / "out", "--jobs", "1").exit_code == 0
    sweep_dir = tmp_path / "out" / "tiny"
    result = invoke("report", sweep_dir, "--renderer", "matplotlib")
    assert result.exit_code == 0, result.output
    index = sweep_dir / "report" / "index.html"
    assert result.stdout.strip().splitlines()[-1] == str(index)
    page = index.read_text()
    for folder in _run_folders(sweep_dir):
        assert f'href="../{folder.name}/report/index.html"' in page
        assert (folder / "report" / "index.html").is_file()
    as_json = invoke("report", sweep_dir, "--json", "--renderer", "matplotlib")
    assert len(json.loads(as_json.stdout)["rows"]) == 2
    recorded = json.loads((sweep_dir / "summary.json").read_text())["verdict"]   # the sweep command's verdict
    assert f"verdict of the last sweep: {recorded['message']}" in result.stdout and recorded["message"] in page
    assert json.loads(as_json.stdout)["verdict"] == recorded


def test_killed_sweep_rerun_finishes_without_repeating_completed_runs(tmp_path: Path):
    write_base_config(tmp_path)
    # The first run is short, the others long enough to be killed mid-way (one worker runs them in order).
    sweep = write_sweep(tmp_path, {"optimizer.budget": [4, 40, 41]})
    out = tmp_path / "out"
    finished_log = kill_sweep_after_its_first_run(sweep, out)
    first = finished_log.parent.name
    stamp = finished_log.stat().st_mtime_ns
    report = invoke("report", out / "tiny", "--json", "--renderer", "matplotlib")     # a killed sweep reports
    assert report.exit_code == 0, report.output
    reported = json.loads(report.stdout)["rows"]
    assert {row["run"] for row in reported if row["complete"]} == {first}
    assert any(row["status"] == "not_run" for row in reported)                # the last run never started
    listed = invoke("sweep", sweep, "--out", out, "--list").stdout.splitlines()
    states = dict(line.split("\t") for line in listed)
    assert states.pop(first) == "finished" and "finished" not in states.values()

    result = invoke("sweep", sweep, "--out", out, "--jobs", "1")
    assert result.exit_code == 0, result.output
    assert "1 already finished, 2 to run" in result.output
    assert finished_log.stat().st_mtime_ns == stamp
    budgets = {run.name: run.config.optimizer.budget for run in load_sweep(sweep).runs}
    for name, budget in budgets.items():
        records, complete = read_evaluations(out / "tiny" / name / "evaluations.mcap")
        assert complete and sum(not record.screened for record in records) == 2 * budget
        iterations = np.array(sorted((r.rim_index, r.iteration) for r in records))
        assert len(np.unique(iterations, axis=0)) == len(records)             # nothing logged twice


@pytest.mark.slow
def test_the_bundled_ci_sweep_gives_a_verdict_and_a_junit_case_per_run(tmp_path: Path):
    result = invoke("sweep", "ci", "--out", tmp_path, "--fail-under", "0", "--fail-share", "0.25")
    assert result.exit_code in (0, 1), result.output
    sweep_dir = tmp_path / "ci"
    spec = load_sweep(Path(json.loads((sweep_dir / "summary.json").read_text())["sweep_file"]))
    rows = json.loads((sweep_dir / "summary.json").read_text())["rows"]
    assert len(rows) == sum(run.config.rim_points.count for run in spec.runs)
    assert all(row["complete"] and row["evaluations"] == 40 for row in rows)
    below = sum(row["best_epsilon"] < 0 for row in rows)
    assert (result.exit_code == 1) == (below / len(rows) > 0.25)
    assert len(ElementTree.parse(sweep_dir / "junit.xml").getroot().findall(".//testcase")) == len(spec.runs)


def _killed_log(folder: Path, records: list[dict], studies: list[dict]) -> None:
    """Rewrite a run's log as a sweep killed after these were flushed: not marked complete, no summary.json."""
    import yaml

    from quatgrasp.experiment.log import EvaluationLog

    modelled = read_kinematic(folder / "evaluations.mcap")  # the guide's records of these searches, kept too
    (folder / "summary.json").unlink(missing_ok=True)
    with EvaluationLog(folder / "evaluations.mcap", yaml.safe_load((folder / "config.yaml").read_text())) as log:
        for record in records:
            log.write(record)
        for record in modelled:
            log.write_kinematic(record)
        for study in studies:
            log.write_answer(study)


def in_rim_order(records: list) -> list:
    """Records in (rim, iteration) order: a log interleaves the rim points' searches, which run side by side."""
    return sorted(records, key=lambda record: (record.rim_index, record.iteration))


def test_a_sweep_resuming_fully_salvaged_runs_completes_their_logs(tmp_path: Path):
    from quatgrasp.report.data import load_run

    write_base_config(tmp_path, budget=3, rim_count=2)
    sweep = write_sweep(tmp_path, {"optimizer.seed": [0]})
    assert invoke("sweep", sweep, "--out", tmp_path / "out", "--jobs", "1").exit_code == 0
    (folder,) = _run_folders(tmp_path / "out" / "tiny")
    log_path = folder / "evaluations.mcap"
    records, studies = read_evaluations(log_path)[0], read_answers(log_path)
    assert sum(not record.screened for record in records) == 6 and len(studies) == 2

    _killed_log(folder, records, studies)        # killed after the last study: nothing is left to do
    result = invoke("sweep", sweep, "--out", tmp_path / "out", "--jobs", "1")
    assert result.exit_code == 0, result.output
    resumed, complete = read_evaluations(log_path)
    by_rim = lambda studies: sorted(studies, key=lambda study: study.rim_index)  # noqa: E731
    assert complete and in_rim_order(resumed) == in_rim_order(records)
    assert by_rim(read_answers(log_path)) == by_rim(studies)  # kept, in rim order
    summary = json.loads((folder / "summary.json").read_text())
    reported = load_run(folder)
    assert summary["complete"] and reported.complete and reported.summary.to_dict() == summary

    _killed_log(folder, records, studies[:1])    # killed before rim 1's study: it is made, not skipped
    assert invoke("sweep", sweep, "--out", tmp_path / "out", "--jobs", "1").exit_code == 0
    resumed, complete = read_evaluations(log_path)
    assert complete and in_rim_order(resumed) == in_rim_order(records)
    untimed = lambda answers: [dataclasses.replace(answer, wall_time_s=0.0) for answer in answers]  # noqa: E731
    assert untimed(read_answers(log_path)) == untimed(studies)
    assert all(rim["robustness"] for rim in json.loads((folder / "summary.json").read_text())["rim_points"])


def test_a_sweep_refuses_run_folders_of_another_results_version_before_writing(tmp_path: Path,
                                                                                monkeypatch: pytest.MonkeyPatch):
    from quatgrasp import RESULTS_VERSION
    from quatgrasp.experiment import run_state
    from quatgrasp.sweep import engine

    write_base_config(tmp_path, budget=2, rim_count=1)
    sweep = write_sweep(tmp_path, {"optimizer.seed": [0, 1]})
    assert invoke("sweep", sweep, "--out", tmp_path / "out", "--jobs", "1").exit_code == 0
    sweep_dir = tmp_path / "out" / "tiny"
    first = _run_folders(sweep_dir)[0]

    def snapshot() -> dict[Path, tuple[bytes, int]]:
        return {path: (path.read_bytes(), path.stat().st_mtime_ns) for path in sweep_dir.rglob("*")
                if path.is_file() and path.name != ".sweep.lock"}

    before = snapshot()
    upgraded = RESULTS_VERSION + 1                                        # quatgrasp after a physics change
    monkeypatch.setattr(run_state, "RESULTS_VERSION", upgraded)
    monkeypatch.setattr(engine, "RESULTS_VERSION", upgraded)
    result = invoke("sweep", sweep, "--out", tmp_path / "out", "--jobs", "1")
    assert result.exit_code == 2 and result.output.startswith(f"error: {first}: made with results version "
                                                              f"{RESULTS_VERSION}, but this quatgrasp makes "
                                                              f"results version {upgraded}")
    assert "move that folder away or choose another --out" in result.output
    assert snapshot() == before
    listed = invoke("sweep", sweep, "--out", tmp_path / "out", "--list")
    assert listed.stdout.count(f"\tresults version {RESULTS_VERSION}, this quatgrasp makes {upgraded}") == 2

    monkeypatch.undo()                                                   # back to this quatgrasp's version
    summary = json.loads((first / "summary.json").read_text())
    del summary["results_version"]                                       # as every run made before the field
    (first / "summary.json").write_text(json.dumps(summary))
    again = invoke("sweep", sweep, "--out", tmp_path / "out", "--jobs", "1")
    if RESULTS_VERSION == 1:                                              # missing means 1
        assert again.exit_code == 0 and "2 already finished, 0 to run" in again.output
    else:                                                                 # its log still says which version
        assert again.exit_code == 2 and "summary.json says 1" in again.output
        assert f"evaluations.mcap says {RESULTS_VERSION}" in again.output


@pytest.mark.parametrize("name", sorted(path.stem for path in (configs_dir() / "sweeps").glob("*.yaml")))
def test_every_bundled_sweep_file_plans_its_runs(name: str):
    """A bundled sweep file whose keys or values went stale would fail only when someone runs it: each one
    must expand to runs of valid configs with distinct folders."""
    runs = load_sweep(configs_dir() / "sweeps" / f"{name}.yaml").runs
    assert runs and len({run.name for run in runs}) == len(runs)


def test_the_fourth_splits_partial_sweeps_are_runs_of_the_full_one():
    """fourth_core and fourth_peers are parts of fourth.yaml: the same folders, so the full sweep resumes from
    them (fourth_lift adds a method of its own to the same folder)."""
    full = {run.name for run in load_sweep(configs_dir() / "sweeps" / "fourth.yaml").runs}
    for part in ("fourth_core", "fourth_peers"):
        names = {run.name for run in load_sweep(configs_dir() / "sweeps" / f"{part}.yaml").runs}
        assert names <= full, f"{part}: {sorted(names - full)[:3]}"
    lift = load_sweep(configs_dir() / "sweeps" / "fourth_lift.yaml")
    assert lift.name == "fourth" and not {run.name for run in lift.runs} & full


def test_parts_of_one_sweep_accumulate_in_its_folder(tmp_path: Path):
    """Sweep files with the same name and axes are parts of one sweep: writing the second part's sweep.yaml
    keeps the first part's runs that have a log (a study of the folder sees both), not the ones never started;
    a sweep of another name describes the folder afresh."""
    from quatgrasp.experiment.folders import SweepFolder
    from quatgrasp.sweep.engine import write_sweep_file

    write_base_config(tmp_path)
    parts = {}
    for label, seeds, name in (("first", [0, 1], "tiny"), ("second", [2], "tiny"), ("other", [5], "other")):
        path = tmp_path / f"{label}.yaml"
        path.write_text(yaml.safe_dump({"name": name, "base": "base.yaml", "matrix": {"optimizer.seed": seeds}}))
        parts[label] = load_sweep(path)
    sweep_dir = tmp_path / "out"
    sweep_dir.mkdir()
    write_sweep_file(parts["first"], sweep_dir, [])
    started = parts["first"].runs[0].name
    (sweep_dir / started).mkdir()
    (sweep_dir / started / "evaluations.mcap").write_bytes(b"")
    write_sweep_file(parts["second"], sweep_dir, [])
    listed = [entry.name for entry in SweepFolder(sweep_dir).read().runs]
    assert listed == [parts["second"].runs[0].name, started]
    assert SweepFolder(sweep_dir).read().document["runs_of_earlier_parts"] == [started]
    write_sweep_file(parts["other"], sweep_dir, [])
    assert [entry.name for entry in SweepFolder(sweep_dir).read().runs] == [parts["other"].runs[0].name]

"""`quatgrasp show`: replaying a logged evaluation as a picture, choosing it, and refusing bad choices."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml
from PIL import Image
from typer.testing import CliRunner

from quatgrasp.cli import app
from quatgrasp.report.grasps import IMAGE_SIZE
from quatgrasp.report.render import near_white_fraction
from tests.record_helpers import candidate, evaluation


@pytest.fixture(scope="module")
def real_run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A real tiny run of the bundled goblet: 2 rim points, 4 evaluations each, through `quatgrasp run`."""
    from quatgrasp.objects import bundled_object

    folder = tmp_path_factory.mktemp("show")
    config = folder / "tiny.yaml"
    config.write_text(yaml.safe_dump({"name": "tiny", "object": {"mesh": str(bundled_object("goblet_tall"))},
                                      "rim_points": {"count": 2}, "optimizer": {"budget": 4},
                                      "robustness": {"trials": 0}}))
    result = CliRunner().invoke(app, ["run", str(config), "--out", str(folder / "runs"), "--jobs", "1"])
    assert result.exit_code == 0, result.output
    return Path(result.stdout.strip().splitlines()[-1])


def show(*args: str):
    return CliRunner().invoke(app, ["show", *args])


def picture(path: Path) -> np.ndarray:
    return np.asarray(Image.open(path).convert("RGB"))


def test_image_is_a_readable_picture_of_the_logged_evaluation(real_run: Path, tmp_path: Path) -> None:
    target = tmp_path / "best.png"
    result = show(str(real_run), "--image", str(target))
    assert result.exit_code == 0, result.output
    assert result.stdout.strip().splitlines()[-1] == str(target)
    summary = json.loads((real_run / "summary.json").read_text())["rim_points"][0]
    assert f"iteration {summary['best_iteration']}" in result.stderr  # the best of rim point 0 by default
    image = picture(target)
    assert image.shape == (IMAGE_SIZE[1], IMAGE_SIZE[0], 3)
    assert image.std() > 10 and near_white_fraction(image) <= 0.5  # a picture, not a blank or washed-out frame


def test_without_a_display_it_writes_the_png_into_the_run_folder(real_run: Path,
                                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    result = show(str(real_run), "--rim", "1", "--iteration", "2", "--stage", "initial")
    assert result.exit_code == 0, result.output
    path = Path(result.stdout.strip().splitlines()[-1])
    assert path == real_run / "report" / "show_rim1_it2_initial.png" and path.is_file()
    assert picture(path).std() > 10


def test_stages_show_different_moments_of_one_episode(real_run: Path, tmp_path: Path) -> None:
    from quatgrasp.experiment.log import read_evaluations

    closing = [r for r in read_evaluations(real_run / "evaluations.mcap")[0]
               if r.status not in ("collision_initially", "object_missed")]
    assert closing, "the tiny run should have an evaluation whose fingers closed"
    rim, iteration = str(closing[0].rim_index), str(closing[0].iteration)
    images = {}
    for stage in ("initial", "closed"):
        result = show(str(real_run), "--rim", rim, "--iteration", iteration, "--stage", stage,
                      "--image", str(tmp_path / f"{stage}.png"))
        assert result.exit_code == 0, result.output
        images[stage] = picture(tmp_path / f"{stage}.png")
    assert np.abs(images["initial"].astype(int) - images["closed"].astype(int)).mean() > 1.0


@pytest.mark.parametrize(("args", "named"), [
    (["--rim", "2"], "--rim 2"),
    (["--rim", "-1"], "--rim -1"),
    (["--iteration", "9999"], "--iteration 9999"),  # screened records count too: far beyond any log
    (["--iteration", "0"], "--iteration 0"),
    (["--candidate", "0"], "--candidate 0"),
    (["--iteration", "1", "--candidate", "0"], "--iteration and --candidate"),
])
def test_bad_choices_are_one_error_line_and_exit_2(real_run: Path, tmp_path: Path, args: list[str],
                                                   named: str) -> None:
    result = show(str(real_run), *args, "--image", str(tmp_path / "never.png"))
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and named in lines[0]
    assert not (tmp_path / "never.png").exists()


@pytest.fixture
def gapped_run(tmp_path: Path) -> Path:
    """A logged search of 5 iterations: 1 and 5 simulated, 2 screened, 3 and 4 answered by the kinematic
    model (logged on its own topic, not as evaluations)."""
    from quatgrasp.experiment.log import EvaluationLog
    from quatgrasp.records import KinematicRecord

    run = tmp_path / "gapped"
    run.mkdir()
    config = {"name": "gapped", "rim_points": {"count": 1}, "optimizer": {"method": "bamsoo", "budget": 4}}
    (run / "config.yaml").write_text(yaml.safe_dump(config))
    with EvaluationLog(run / "evaluations.mcap", config) as log:
        log.write(evaluation(iteration=1, status="object_missed", miss_distance=0.01))
        log.write(evaluation(iteration=2, status="collision_initially", penetration=0.002, screened=True))
        for iteration in (3, 4):
            log.write_kinematic(KinematicRecord(rim_index=0, iteration=iteration, quaternion=(1.0, 0.0, 0.0, 0.0),
                                                score=1.2, band="touch", fingers=1, rim_local=False, simulated=False))
        log.write(evaluation(iteration=5, epsilon=0.03))
    return run


@pytest.mark.parametrize(("iteration", "says"), [
    (3, "iteration 3 of rim point 0 is an orientation the kinematic model answered, not simulated"),
    (0, "rim point 0 has no evaluation at iteration 0"),
    (99, "rim point 0 has no evaluation at iteration 99"),
])
def test_an_iteration_without_an_evaluation_names_the_logged_ones(gapped_run: Path, iteration: int,
                                                                   says: str) -> None:
    result = show(str(gapped_run), "--iteration", str(iteration))
    assert result.exit_code == 2, result.output
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith(f"error: --iteration {iteration}: {says}; ")
    assert "its 3 logged evaluations are at iterations 1-2, 5" in lines[0] and "not simulated" in lines[0]


def test_iteration_ranges_stay_one_short_line_around_the_asked_iteration() -> None:
    from quatgrasp.report.show import iteration_ranges

    assert iteration_ranges([1, 2, 3, 7, 9, 10], near=5) == "1-3, 7, 9-10"
    odd = list(range(1, 200, 2))  # 100 ranges of one iteration
    assert iteration_ranges(odd, near=101, shown=4) == "1, ..., 97, 99, 101, 103, ..., 199"
    assert iteration_ranges(odd, near=0, shown=4) == "1, 3, 5, 7, ..., 199"
    assert iteration_ranges(odd, near=500, shown=4) == "1, ..., 193, 195, 197, 199"

@pytest.mark.parametrize("kind", ["missing", "file", "empty"])
def test_bad_folders_are_one_error_line_and_exit_2(tmp_path: Path, kind: str) -> None:
    target = tmp_path / "target"
    if kind == "file":
        target.write_text("not a run")
    elif kind == "empty":
        target.mkdir()
    result = show(str(target))
    assert result.exit_code == 2
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: ") and str(target) in lines[0]


def test_candidates_of_the_summary_are_replayed(real_run: Path, tmp_path: Path) -> None:
    """A summary with ranked candidates: one naming a logged iteration replays that evaluation exactly;
    one that is only an orientation is simulated and scored again."""
    run = tmp_path / "with_candidates"
    shutil.copytree(real_run, run, ignore=shutil.ignore_patterns("report"))
    summary = json.loads((run / "summary.json").read_text())
    from quatgrasp.experiment.log import read_evaluations

    records = {(r.rim_index, r.iteration): r for r in read_evaluations(run / "evaluations.mcap")[0]}
    turned = evaluation(0, None, quaternion=(1.0, 0.0, 0.0, 0.0))
    summary["rim_points"][0]["candidates"] = [candidate(records[(0, 3)]).to_dict(),
                                              candidate(turned, turned_from=0).to_dict()]
    (run / "summary.json").write_text(json.dumps(summary))
    by_candidate, by_iteration = show(str(run), "--candidate", "0", "--image", str(tmp_path / "c0.png")), \
        show(str(run), "--iteration", "3", "--image", str(tmp_path / "it3.png"))
    assert by_candidate.exit_code == 0 and by_iteration.exit_code == 0, by_candidate.output + by_iteration.output
    np.testing.assert_array_equal(picture(tmp_path / "c0.png"), picture(tmp_path / "it3.png"))
    unlogged = show(str(run), "--candidate", "1", "--image", str(tmp_path / "c1.png"))
    assert unlogged.exit_code == 0, unlogged.output
    assert "candidate 1 of rim point 0" in unlogged.stderr and picture(tmp_path / "c1.png").std() > 10
    beyond = show(str(run), "--candidate", "2")
    assert beyond.exit_code == 2 and "candidates 0-1" in beyond.stderr


def test_the_reports_candidate_close_up_is_what_show_replays(real_run: Path, tmp_path: Path) -> None:
    """`report` draws candidate K of a rim point as `show --candidate K` replays it: one replay, two doors
    (up to a few edge pixels: one GL renderer drawing one scene twice differs there)."""
    from quatgrasp.experiment.log import read_evaluations

    run = tmp_path / "ranked"
    shutil.copytree(real_run, run, ignore=shutil.ignore_patterns("report"))
    summary = json.loads((run / "summary.json").read_text())
    records = [r for r in read_evaluations(run / "evaluations.mcap")[0] if r.rim_index == 1]
    turned = evaluation(1, None, quaternion=(0.0, 1.0, 0.0, 0.0))
    summary["rim_points"][1]["candidates"] = [candidate(r).to_dict() for r in records[:2]] + \
        [candidate(turned, turned_from=0).to_dict()]
    summary["rim_points"][1]["recommended"] = 1
    (run / "summary.json").write_text(json.dumps(summary))
    report = CliRunner().invoke(app, ["report", str(run)])
    assert report.exit_code == 0, report.output
    for k in range(3):
        replayed = show(str(run), "--rim", "1", "--candidate", str(k), "--image", str(tmp_path / f"c{k}.png"))
        assert replayed.exit_code == 0, replayed.output
        drawn = picture(run / "report" / f"grasp_rim1_cand{k}.png").astype(int)
        assert np.abs(drawn - picture(tmp_path / f"c{k}.png").astype(int)).mean() < 0.05
    assert np.abs(picture(tmp_path / "c0.png").astype(int) - picture(tmp_path / "c2.png").astype(int)).mean() > 1.0

"""Robustness under perturbation: known grasps, determinism, the model restored, config, log, summary, report."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_sim import PALM_DOWN, UPRIGHT, box_object

from quatgrasp.analysis.robustness import perturbation_trials, perturbed_geoms, uniform_ball
from quatgrasp.errors import InputError
from quatgrasp.geometry.s3 import rotation_angle
from quatgrasp.geometry.so3 import rotation_vector_quaternions
from quatgrasp.resources import model_path
from quatgrasp.sim import GraspSimulator, load_gripper
from tests.record_helpers import evaluation, logged

SQUARE = ((0.0, 0.0, 0.10), PALM_DOWN)  # a PAR pinch across a 40 mm box: succeeds with force closure


@pytest.fixture(scope="module")
def sdh_box() -> GraspSimulator:
    return GraspSimulator(box_object(), load_gripper("sdh", "par"))


@pytest.fixture(scope="module")
def square_study(sdh_box):
    return perturbation_trials(sdh_box, *SQUARE, trials=12, seed=3)


def test_a_square_box_grasp_holds_under_perturbation(square_study):
    assert square_study.trials == 12 and len(square_study.statuses) == 12
    assert square_study.success_rate >= 0.9
    study = square_study.study()
    assert study.success_rate == square_study.success_rate and len(study.samples) == 12
    assert sum(study.status_counts.values()) == 12
    assert study.epsilon_q10 <= study.epsilon_median <= study.epsilon_q90


def test_an_orientation_in_collision_never_succeeds(sdh_box):
    study = perturbation_trials(sdh_box, (0.0, 0.0, 0.06), UPRIGHT, trials=6)
    assert study.success_rate == 0.0 and study.status_counts == {"collision_initially": 6}


def test_a_grasp_that_closes_on_air_never_succeeds(sdh_box):
    study = perturbation_trials(sdh_box, (0.0, 0.0, 0.16), PALM_DOWN, trials=4)
    assert study.success_rate == 0.0 and study.status_counts == {"object_missed": 4}


def test_same_seed_same_study_other_seed_other_perturbations(sdh_box, square_study):
    again = perturbation_trials(sdh_box, *SQUARE, trials=12, seed=3)
    assert again.study() == square_study.study()
    other = perturbation_trials(sdh_box, *SQUARE, trials=2, seed=4)
    assert not np.allclose(other.position_offsets, square_study.position_offsets[:2])


def test_perturbations_stay_within_their_limits_and_vary(square_study):
    offsets, rotations = square_study.position_offsets, square_study.rotation_vectors
    assert np.all(np.linalg.norm(offsets, axis=1) <= 0.005 + 1e-15)
    assert np.all(np.linalg.norm(rotations, axis=1) <= np.deg2rad(5.0) + 1e-15)
    assert np.all((square_study.friction_factors >= 0.7) & (square_study.friction_factors <= 1.3))
    assert np.ptp(square_study.friction_factors) > 0.1 and np.ptp(offsets) > 0.002


def test_the_model_is_restored_bit_for_bit(sdh_box):
    before = logged(sdh_box.evaluate(*SQUARE), timings=False)
    friction = sdh_box.model.geom_friction.copy()
    perturbation_trials(sdh_box, *SQUARE, trials=3, seed=1)
    assert np.array_equal(sdh_box.model.geom_friction, friction)
    after = logged(sdh_box.evaluate(*SQUARE), timings=False)
    assert json.dumps(before) == json.dumps(after)


def test_friction_perturbation_reaches_the_contacts(sdh_box):
    """Zero pose noise: only friction changes, and the logged contact mu follows the factor."""
    nominal_mu = {round(c.mu, 9) for c in sdh_box.evaluate(*SQUARE).contacts}
    study = perturbation_trials(sdh_box, *SQUARE, trials=1, position_noise=0.0, angle_noise_deg=0.0, seed=2)
    sdh_box.model.geom_friction[perturbed_geoms(sdh_box)] *= study.friction_factors[0]
    try:
        scaled_mu = {round(c.mu, 9) for c in sdh_box.evaluate(*SQUARE).contacts}
    finally:
        sdh_box.model.geom_friction[perturbed_geoms(sdh_box)] /= study.friction_factors[0]
    assert {round(mu * study.friction_factors[0], 6) for mu in nominal_mu} == {round(mu, 6) for mu in scaled_mu}
    assert len(perturbed_geoms(sdh_box)) > 1


def test_a_gripper_with_collision_geoms_in_group_0_gets_its_friction_perturbed(tmp_path: Path):
    """The contract leaves a user gripper's collision group open: the hand's geoms come from the scene."""
    source = model_path("parallel_jaw")
    for name in ("gripper.yaml", "parallel_jaw.xml"):
        text = (source / name).read_text(encoding="utf-8")
        (tmp_path / name).write_text(text.replace('group="3"', 'group="0"'), encoding="utf-8")
    sim = GraspSimulator(box_object(), load_gripper(tmp_path / "gripper.yaml", "par"))
    hand = sim.index.hand_collision_geoms
    assert len(hand) >= 2 and set(sim.model.geom_group[hand]) == {0}
    nominal = sim.model.geom_friction.copy()
    seen = []
    original = sim.evaluate

    def evaluate(*args, **kwargs):
        seen.append(sim.model.geom_friction.copy())
        return original(*args, **kwargs)

    sim.evaluate = evaluate
    study = perturbation_trials(sim, *SQUARE, trials=2, seed=5)
    for friction, factor in zip(seen, study.friction_factors):
        assert np.allclose(friction[hand], nominal[hand] * factor) and abs(factor - 1.0) > 1e-6
        others = np.setdiff1d(np.arange(sim.model.ngeom), hand)
        assert np.array_equal(friction[others], nominal[others])
    assert len(seen) == 2 and np.array_equal(perturbed_geoms(sim), hand)


def test_no_trials_is_an_empty_study(sdh_box):
    study = perturbation_trials(sdh_box, *SQUARE, trials=0)
    assert np.isnan(study.success_rate) and study.study().to_dict()["success_rate"] is None


@pytest.mark.parametrize(("options", "field"), [
    ({"trials": -1}, "robustness.trials"), ({"trials": 2.5}, "robustness.trials"),
    ({"position_noise": -0.001}, "robustness.position_noise"),
    ({"angle_noise_deg": float("nan")}, "robustness.angle_noise_deg"),
    ({"angle_noise_deg": 200.0}, "robustness.angle_noise_deg"),
    ({"friction_scale": 1.0}, "robustness.friction_scale"),
])
def test_bad_settings_name_the_field(sdh_box, options, field):
    with pytest.raises(InputError, match=field):
        perturbation_trials(sdh_box, *SQUARE, **options)


@settings(max_examples=50, deadline=None)
@given(st.integers(0, 2**32 - 1), st.floats(1e-6, 3.0))
def test_ball_samples_lie_inside_and_rotations_have_the_vector_angle(seed, radius):
    rng = np.random.default_rng(seed)
    points = uniform_ball(rng, 16, radius)
    assert np.all(np.linalg.norm(points, axis=1) <= radius * (1 + 1e-12))
    quaternions = rotation_vector_quaternions(points)
    assert np.allclose(np.linalg.norm(quaternions, axis=1), 1.0)
    identity = np.broadcast_to([1.0, 0.0, 0.0, 0.0], quaternions.shape)
    assert np.allclose(rotation_angle(identity, quaternions), np.linalg.norm(points, axis=1), atol=1e-9)


def test_ball_samples_are_uniform_by_volume():
    """Radii of uniform points in a ball: P(r < R/2) = 1/8."""
    radii = np.linalg.norm(uniform_ball(np.random.default_rng(0), 40_000, 1.0), axis=1)
    assert np.mean(radii < 0.5) == pytest.approx(0.125, abs=0.01)


# ----------------------------------------------------------------------------- in a run
TIMING_KEYS = ("wall_time_s", "timings")


def _untimed(answer) -> dict:
    return {key: value for key, value in answer.to_dict().items() if key not in TIMING_KEYS}


@pytest.fixture(scope="module")
def goblet_run(tmp_path_factory) -> Path:
    """Two rim points of the bundled goblet, budget 6, 4 perturbation trials each, one job."""
    from quatgrasp.experiment.config import load_config
    from quatgrasp.experiment.runner import run_experiment
    from quatgrasp.resources import model_path

    folder = tmp_path_factory.mktemp("robust")
    config = folder / "goblet.yaml"
    config.write_text(f"name: goblet\nobject: {{mesh: {model_path('objects/goblet_tall.stl')}}}\n"
                      "rim_points: {count: 2, seed: 0}\noptimizer: {budget: 6}\n"
                      "robustness: {trials: 4, angle_noise_deg: 3}\n", encoding="utf-8")
    return run_experiment(load_config(config), folder / "runs", jobs=1)


def test_a_run_logs_and_summarises_each_best_grasps_robustness(goblet_run):
    from mcap.reader import make_reader

    from quatgrasp.experiment.log import ANSWER_SCHEMA_NAME, ANSWER_TOPIC, read_evaluations

    with open(goblet_run / "evaluations.mcap", "rb") as stream:
        messages = list(make_reader(stream).iter_messages(topics=[ANSWER_TOPIC]))
    assert [schema.name for schema, _channel, _message in messages] == [ANSWER_SCHEMA_NAME] * 2
    logged = {answer["rim_index"]: answer for answer in (json.loads(m.data) for _s, _c, m in messages)}
    records, complete = read_evaluations(goblet_run / "evaluations.mcap")
    summary = json.loads((goblet_run / "summary.json").read_text())
    assert complete and summary["complete"]
    for row in summary["rim_points"]:
        study, log = row["robustness"], logged[row["rim_index"]]
        assert row["candidates"][row["recommended"]]["quaternion"] == log["candidates"][log["recommended"]]["quaternion"]
        assert (study["trials"], study["angle_noise_deg"], study["position_noise"]) == (4, 3.0, 0.005)
        assert len(log["study"]["samples"]) == 4 and "samples" not in study
        successes = sum(sample["status"] == "success" for sample in log["study"]["samples"])
        assert study["success_rate"] == successes / 4 == log["study"]["success_rate"]


def test_report_shows_success_under_perturbation(goblet_run):
    from rich.console import Console

    from quatgrasp.report.command import summary_table as terminal_table
    from quatgrasp.report.data import load_run
    from quatgrasp.report.html import Picture, ReportPictures, build_html
    from quatgrasp.report.html import summary_table as html_table

    run = load_run(goblet_run)
    console = Console(width=120, record=True)
    console.print(terminal_table(run))
    text = console.export_text()
    successes = [row.robustness.status_counts.get("success", 0) for row in run.summary.rim_points]
    assert "robust" in text and all(f"{count}/4" in text for count in successes)
    page = html_table(run)
    assert "success under perturbation" in page and f"{successes[0]}/4 (" in page
    blank = Picture(b"", "")
    assert "re-simulated 4 times" in build_html(run, ReportPictures(blank, blank, blank))


def test_resume_keeps_a_finished_rim_points_study_and_makes_the_missing_one(goblet_run, tmp_path):
    """Rim 0 finished with its study, rim 1 cut after 3 evaluations: resume reuses one, computes the other."""
    from quatgrasp.experiment.config import load_config
    from quatgrasp.experiment.log import EvaluationLog, read_evaluations, read_kinematic, read_answers
    from quatgrasp.experiment.runner import resume_run
    from quatgrasp.report.data import load_run

    records, _ = read_evaluations(goblet_run / "evaluations.mcap")
    studies = {answer.rim_index: answer for answer in read_answers(goblet_run / "evaluations.mcap")}
    run_dir = tmp_path / "cut"
    run_dir.mkdir()
    (run_dir / "config.yaml").write_text((goblet_run / "config.yaml").read_text())
    resolved = load_config(run_dir / "config.yaml").resolved()
    with EvaluationLog(run_dir / "evaluations.mcap", resolved) as log:
        for record in records:
            if record.rim_index == 0 or record.iteration <= 3:
                log.write(record)
        for record in read_kinematic(goblet_run / "evaluations.mcap"):
            if record.rim_index == 0 or record.iteration <= 3:
                log.write_kinematic(record)
        log.write_answer(studies[0])
    cut = load_run(run_dir)  # killed before summary.json: recomputed, with the logged study
    assert not cut.complete
    assert cut.rim_summary(0).robustness.success_rate == studies[0].study.success_rate
    assert cut.rim_summary(1).robustness is None

    resume_run(run_dir, jobs=1)
    resumed = {answer.rim_index: answer for answer in read_answers(run_dir / "evaluations.mcap")}
    assert resumed[0] == studies[0]  # timings included: reused, not re-simulated
    assert _untimed(resumed[1]) == _untimed(studies[1])  # recomputed, identical (seeded)
    assert resumed[1].wall_time_s != studies[1].wall_time_s
    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["complete"]
    assert [row["robustness"]["success_rate"] for row in summary["rim_points"]] == \
        [studies[0].study.success_rate, studies[1].study.success_rate]


def _stage_here(section, records, simulator):
    """Run an answer stage's requests on `simulator` in this process; its answer."""
    from quatgrasp.analysis.answer import AnswerSettings, AnswerStage
    from quatgrasp.analysis.work import answer

    stage = AnswerStage(AnswerSettings.from_config(section), 0, np.array(SQUARE[0]), records, seed=0).run()
    answers = None
    try:
        while True:
            answers = [answer(request, simulator) for request in stage.send(answers)]
    except StopIteration as stop:
        return stop.value


def test_one_candidate_is_studied_without_a_race(sdh_box):
    from quatgrasp.experiment.config import RobustnessConfig
    from quatgrasp.experiment.tasks import answer_settings

    section = RobustnessConfig(trials=2, candidates=1, recenter=False).model_dump()
    assert answer_settings({"robustness": {**section, "trials": 0}}) is None  # trials 0: no answer stage
    records = [evaluation(iteration=1, quaternion=PALM_DOWN, status="object_slipped", epsilon=0.0)]
    answer = _stage_here(section, records, sdh_box)
    assert answer.study.trials == 2 and len(answer.study.samples) == 2 and answer.rounds == 0
    assert answer.recommended == 0 and [c.trials for c in answer.candidates] == [0]  # one: not raced
    assert answer.simulations == 2 and answer.chosen.iteration == 1


def test_a_study_split_into_parts_is_the_whole_study(sdh_box):
    from quatgrasp.analysis.robustness import join_parts

    whole = perturbation_trials(sdh_box, SQUARE[0], PALM_DOWN, trials=7, seed=11)
    parts = [perturbation_trials(sdh_box, SQUARE[0], PALM_DOWN, trials=7, seed=11, part=part)
             for part in ((0, 3), (3, 3), (3, 7))]
    joined = join_parts(parts)
    assert [part.trials for part in parts] == [3, 0, 4]
    assert joined.study() == whole.study()
    with pytest.raises(ValueError, match="part"):
        perturbation_trials(sdh_box, SQUARE[0], PALM_DOWN, trials=7, seed=11, part=(5, 8))


@pytest.mark.parametrize(("override", "message"), [
    ("robustness.trials=-1", "robustness.trials: must be >= 0"),
    ("robustness.trials=2.5", "robustness.trials: must be an integer"),
    ("robustness.position_noise=-0.1", "robustness.position_noise: must be >= 0"),
    ("robustness.angle_noise_deg=181", "robustness.angle_noise_deg: must be <= 180"),
    ("robustness.friction_scale=1", "robustness.friction_scale: must be < 1"),
    ("robustness.position_noise=.nan", "robustness.position_noise: must be a finite number"),
    ("robustness.samples=3", "robustness.samples: unknown key"),
    ("robustness.candidates=0", "robustness.candidates: must be >= 1"),
    ("robustness.race.trials=0", "robustness.race.trials: must be >= 1"),
    ("robustness.race.p0=0.95", "robustness.race: p1 (0.9) must be above p0 (0.95)"),
    ("robustness.race.alpha=0.5", "robustness.race.alpha: must be < 0.5"),
    ("robustness.race.trials=3", "robustness: race.trials (3) is fewer than one round of the 4 candidates"),
    ("robustness.turn_trials=-1", "robustness.turn_trials: must be >= 0"),
    ("robustness.recenter=false robustness.turn_trials=10", "robustness: turn_trials (10) are the turned winner's"),
    ("robustness.candidates=1", "robustness: recenter needs race trials to turn by"),
    ("robustness.finalists=2", "robustness.finalists: unknown key"),
    ("robustness.candidate_separation_deg=-1", "robustness.candidate_separation_deg: must be >= 0"),
    ("robustness.candidate_order=widest", "robustness.candidate_order: must be one of 'objective' or 'clearance'"),
])
def test_robustness_config_is_validated(config_file, override, message):
    from quatgrasp.experiment.config import ConfigError, load_config

    with pytest.raises(ConfigError, match=re.escape(message)):
        load_config(config_file, override.split())


def test_robustness_config_defaults(config_file):
    from quatgrasp.experiment.config import load_config

    assert load_config(config_file).resolved()["robustness"] == {
        "trials": 50, "position_noise": 0.005, "angle_noise_deg": 5.0, "friction_scale": 0.3,
        "candidates": 4, "candidate_separation_deg": 10.0, "candidate_order": "clearance", "recenter": True,
        "turn_trials": 25, "race": {"trials": 30, "p0": 0.7, "p1": 0.9, "alpha": 0.05, "beta": 0.1}}
    # with one candidate there is no race to turn by; switched off, the stage checks nothing more
    assert load_config(config_file, ["robustness.candidates=1", "robustness.recenter=false"])
    assert load_config(config_file, ["robustness.trials=0", "robustness.candidates=1"])

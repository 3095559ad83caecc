"""The answer stage: the race's sequential test and its error rates, common draws, the trial budget, the turn,
the fresh study, resuming from a logged answer, and a real run's answer in its log and summary."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from quatgrasp.analysis.answer import RACE_SEED_OFFSET, AnswerSettings, AnswerStage, RaceRule
from quatgrasp.analysis.robustness import RobustnessResult
from quatgrasp.analysis.work import GraspRequest, TrialsRequest
from quatgrasp.geometry.so3 import rotation_vector_quaternions
from quatgrasp.records import AnswerRecord
from tests.record_helpers import grasp_result, scored_evaluation

NOISE = {"position_noise": 0.005, "angle_noise_deg": 5.0, "friction_scale": 0.3}


def settings(candidates: int = 3, race_trials: int = 45, trials: int = 20, recenter: bool = True,
             turn_trials: int = 0) -> AnswerSettings:
    return AnswerSettings(trials=trials, candidates=candidates, candidate_separation_deg=10.0,
                          candidate_order="objective", race_trials=race_trials, recenter=recenter, rule=RaceRule(),
                          noise=NOISE, turn_trials=turn_trials)


def grasps(count: int) -> list:
    """`count` rim grasps 30 degrees apart about z, the first the best."""
    return [scored_evaluation(i + 1, rotation_vector_quaternions(np.array([0.0, 0.0, np.radians(30.0 * i)])),
                              3.6 - 0.01 * i) for i in range(count)]


def trials(request: TrialsRequest, held, side: float = 0.0) -> RobustnessResult:
    """A RobustnessResult for a request's part: `held(draw)` says whether draw `draw` stays a rim grasp;
    with `side`, every trial turns +-1 degree about x, odd draws the other way."""
    draws = range(*request.part)
    local = np.array([bool(held(d)) for d in draws], dtype=bool)
    vectors = np.zeros((len(local), 3))
    if side:
        vectors[:, 0] = np.radians(1.0) * np.array([1.0 if d % 2 == 0 else -1.0 for d in draws])
    return RobustnessResult(len(local), 0.005, 5.0, 0.3, request.seed,
                            tuple("success" if h else "object_dropped" for h in local), np.zeros(len(local)),
                            local, np.zeros((len(local), 3)), vectors, np.ones(len(local)))


def run_stage(stage: AnswerStage, respond) -> tuple[AnswerRecord, list[list]]:
    """Drive a stage to its end, answering each batch with `respond(requests)`; the record and the batches."""
    batches = []
    generator = stage.run()
    answers = None
    while True:
        try:
            batch = generator.send(answers)
        except StopIteration as stop:
            return stop.value, batches
        batches.append(batch)
        answers = respond(batch)


# --------------------------------------------------------------------------------------------- the rule
def test_the_rule_drops_after_three_losses_and_accepts_after_twelve_clean_rounds():
    rule = RaceRule()
    assert rule.decide([False] * 3) == "drop" and rule.decide([False] * 2) == "continue"
    assert rule.decide([True] * 12) == "accept" and rule.decide([True] * 11) == "continue"
    assert rule.decide([True] * 5 + [False] * 2) == "continue"  # 5 x 0.251 - 2 x 1.099 = -0.94


def test_the_rule_keeps_walds_error_rates():
    """Wald (1945): P(accept | p0) <= alpha / (1 - beta), P(drop | p1) <= beta / (1 - alpha), measured on 20,000
    Bernoulli sequences each (three standard errors of slack for the sampling)."""
    rule = RaceRule()
    rng = np.random.default_rng(11)

    def share(p: float, verdict: str) -> float:
        outcomes = [rule.decide(rng.random(400) < p) for _ in range(20_000)]
        assert "continue" not in outcomes  # 400 rounds always decide
        return outcomes.count(verdict) / len(outcomes)

    accepted_poor, dropped_good = share(rule.p0, "accept"), share(rule.p1, "drop")
    assert accepted_poor <= rule.alpha / (1 - rule.beta) + 3 * np.sqrt(0.05 * 0.95 / 20_000)
    assert dropped_good <= rule.beta / (1 - rule.alpha) + 3 * np.sqrt(0.1 * 0.9 / 20_000)
    assert share(0.5, "drop") > 0.99 and share(0.99, "accept") > 0.99


# --------------------------------------------------------------------------------------------- the race
def test_every_candidate_gets_the_same_draw_each_round_and_losers_get_no_more():
    """Candidate 0 always holds, 1 never, 2 on three draws of four: 1 is dropped after round 3, 0 accepted at
    round 12 and recommended (its trials all held: nowhere to turn it); the study is on draws of its own."""
    stage = AnswerStage(settings(race_trials=45), 0, (0.0, 0.0, 0.1), grasps(3), seed=7)
    behaviour = {0: lambda d: True, 1: lambda d: False, 2: lambda d: d % 4 != 3}
    by_quaternion = {candidate.quaternion: i for i, candidate in enumerate(stage.candidates)}

    def respond(batch):
        return [trials(r, behaviour[by_quaternion[r.quaternion]]) if r.seed == 7 + RACE_SEED_OFFSET
                else trials(r, lambda d: d % 5 != 0) for r in batch]

    record, batches = run_stage(stage, respond)
    race = [batch for batch in batches if batch[0].seed == 7 + RACE_SEED_OFFSET]
    for round_index, batch in enumerate(race):
        assert {r.part for r in batch} == {(round_index, round_index + 1)} and {r.trials for r in batch} == {45}
    assert [len(batch) for batch in race] == [3, 3, 3] + [2] * 9  # 1 is out after its third loss
    assert record.recommended == 0 and record.rounds == 12
    assert [c.dropped_after for c in record.candidates] == [None, 2, None]
    assert [c.trials for c in record.candidates] == [12, 3, 12]
    study = batches[-1]
    assert {r.seed for r in study} == {7} and sum(r.part[1] - r.part[0] for r in study) == 20
    assert record.study.trials == 20 and record.study.local_success_rate == pytest.approx(16 / 20)
    assert record.simulations == 3 * 3 + 9 * 2 + 20


def test_the_race_stops_at_its_trial_budget_and_picks_the_best_still_in_it():
    """Two candidates that hold on 4 of every 5 draws and on 3 of every 4: with 16 trials nobody is decided,
    and the one with more local successes over the common draws wins."""
    stage = AnswerStage(settings(candidates=2, race_trials=16, recenter=False), 0, (0.0, 0.0, 0.1), grasps(2), seed=1)
    behaviour = {0: lambda d: d % 4 != 3, 1: lambda d: d % 5 != 4}
    by_quaternion = {candidate.quaternion: i for i, candidate in enumerate(stage.candidates)}
    record, batches = run_stage(stage, lambda batch: [
        trials(r, behaviour[by_quaternion[r.quaternion]]) if r.trials == 16 else trials(r, lambda d: True)
        for r in batch])
    assert sum(len(batch) for batch in batches if batch[0].trials == 16) == 16  # 8 rounds of 2
    assert record.rounds == 8 and [c.local_successes for c in record.candidates] == [6, 7]
    assert record.recommended == 1


def test_the_winner_is_turned_into_its_window_and_recommended_while_it_stays_in_band():
    """The winner holds on one side of its window: it is turned towards it, simulated once, and recommended
    with its own study's figures; turned into another band it is listed but not recommended. Either way a
    logged answer replays without a simulation."""
    for lands_in_band in (True, False):
        stage = AnswerStage(settings(candidates=2, race_trials=8), 0, (0.0, 0.0, 0.1), grasps(2), seed=3)
        first = stage.candidates[0].quaternion

        def respond(batch):
            answers = []
            for r in batch:
                if isinstance(r, GraspRequest):
                    answers.append(grasp_result("success" if lands_in_band else "object_slipped", epsilon=0.02))
                elif r.seed == 3 + RACE_SEED_OFFSET:
                    answers.append(trials(r, (lambda d: d % 2 == 0) if r.quaternion == first else (lambda d: False),
                                          side=1.0))
                else:
                    answers.append(trials(r, lambda d: True))
            return answers

        record, batches = run_stage(stage, respond)
        turns = [batch for batch in batches if isinstance(batch[0], GraspRequest)]
        assert len(turns) == 1 and len(turns[0]) == 1
        turned = np.array(turns[0][0].quaternion)
        assert np.degrees(2 * np.arccos(min(1.0, abs(turned @ np.array(first))))) == pytest.approx(1.0, abs=1e-6)
        if lands_in_band:
            assert record.recommended == 2 and record.chosen.turned_from == 0 and record.chosen.iteration is None
            assert record.chosen.trials == record.study.trials == 20  # a turned grasp's figures are its study's
            assert batches[-1][0].quaternion == tuple(turned)
        else:  # listed, with no trials, so the reader sees the turn that failed (and a resume finds it)
            assert record.recommended == 0 and len(record.candidates) == 3
            assert (record.candidates[2].turned_from, record.candidates[2].status) == (0, "object_slipped")
            assert record.candidates[2].trials == 0
        again = AnswerStage(settings(candidates=2, race_trials=8), 0, (0.0, 0.0, 0.1), grasps(2), seed=3,
                            logged=AnswerRecord.from_dict(json.loads(json.dumps(record.to_dict()))))
        replayed, batches = run_stage(again, lambda batch: pytest.fail("a logged answer was simulated again"))
        assert replayed == record and not batches


def test_the_winners_trials_go_on_along_the_race_stream_before_its_turn():
    """Candidate 1 never holds and is out after three rounds, which leaves the winner three trials; with
    turn_trials 10 it gets draws 3-9 of the same stream, one a request, and is turned by all ten. A logged
    answer replays the top-up too."""
    stage = AnswerStage(settings(candidates=2, race_trials=20, turn_trials=10), 0, (0.0, 0.0, 0.1), grasps(2),
                        seed=4)
    first = stage.candidates[0].quaternion
    assert stage.stream == 20

    def respond(batch):
        return [grasp_result(epsilon=0.02) if isinstance(r, GraspRequest)
                else trials(r, (lambda d: d % 3 != 2) if r.quaternion == first else (lambda d: False), side=1.0)
                if r.seed == 4 + RACE_SEED_OFFSET else trials(r, lambda d: True) for r in batch]

    record, batches = run_stage(stage, respond)
    race = [batch for batch in batches if isinstance(batch[0], TrialsRequest) and batch[0].seed == 4 + RACE_SEED_OFFSET]
    assert [len(batch) for batch in race] == [2, 2, 2, 7] and record.rounds == 3
    assert [r.part for r in race[-1]] == [(draw, draw + 1) for draw in range(3, 10)]
    assert {r.quaternion for r in race[-1]} == {first} and {r.trials for r in race[-1]} == {20}
    assert [c.trials for c in record.candidates[:2]] == [10, 3] and record.chosen.turned_from == 0
    assert record.simulations == 3 * 2 + 7 + 1 + 20
    again = AnswerStage(settings(candidates=2, race_trials=20, turn_trials=10), 0, (0.0, 0.0, 0.1), grasps(2),
                        seed=4, logged=AnswerRecord.from_dict(json.loads(json.dumps(record.to_dict()))))
    replayed, batches = run_stage(again, lambda batch: pytest.fail("a logged answer was simulated again"))
    assert replayed == record and not batches


def test_a_logged_answer_is_replayed_without_simulating_and_another_seed_is_not():
    stage = AnswerStage(settings(), 0, (0.0, 0.0, 0.1), grasps(3), seed=5)
    record, _ = run_stage(stage, lambda batch: [grasp_result(epsilon=0.02) if isinstance(r, GraspRequest)
                                                else trials(r, lambda d: d % 7 != 0, side=1.0) for r in batch])
    assert record.chosen.turned_from is not None  # the turn is replayed too
    again = AnswerStage(settings(), 0, (0.0, 0.0, 0.1), grasps(3), seed=5, logged=record)
    replayed, batches = run_stage(again, lambda batch: pytest.fail("a logged answer was simulated again"))
    assert replayed is record and not batches
    through_log = AnswerRecord.from_dict(json.loads(json.dumps(record.to_dict())))
    replayed, batches = run_stage(AnswerStage(settings(), 0, (0.0, 0.0, 0.1), grasps(3), seed=5, logged=through_log),
                                  lambda batch: pytest.fail("a logged answer was simulated again"))
    assert replayed == record and not batches
    other = AnswerStage(settings(), 0, (0.0, 0.0, 0.1), grasps(3), seed=6, logged=record)
    _, batches = run_stage(other, lambda batch: [trials(r, lambda d: True) for r in batch])
    assert batches  # other draws: simulated


def test_without_candidates_there_is_no_answer():
    stage = AnswerStage(settings(), 0, (0.0, 0.0, 0.1), [], seed=0)
    assert run_stage(stage, lambda batch: pytest.fail("nothing to simulate")) == (None, [])


# ------------------------------------------------------------------------------------------ a real run
def test_a_run_logs_and_summarises_each_rim_points_answer(tmp_path: Path):
    from quatgrasp.analysis.candidates import select_candidates
    from quatgrasp.cli import app
    from quatgrasp.experiment.log import read_answers, read_evaluations
    from quatgrasp.resources import model_path

    config = tmp_path / "goblet.yaml"
    config.write_text(f"name: goblet\nobject: {{mesh: {model_path('objects/goblet_tall.stl')}}}\n"
                      "rim_points: {count: 1, seed: 1}\noptimizer: {budget: 30, seed: 1}\n"
                      "robustness: {trials: 10, candidates: 3, turn_trials: 8, race: {trials: 12}}\n", encoding="utf-8")
    result = CliRunner().invoke(app, ["run", str(config), "--out", str(tmp_path / "runs"), "--jobs", "1"],
                                catch_exceptions=False)
    assert result.exit_code == 0, result.stderr
    run_dir = Path(result.stdout.splitlines()[-1])
    rim = json.loads((run_dir / "summary.json").read_text())["rim_points"][0]
    records, _ = read_evaluations(run_dir / "evaluations.mcap")
    (answer,) = read_answers(run_dir / "evaluations.mcap")
    chosen = select_candidates(records, 3, 10.0, "clearance")
    assert [c.iteration for c in answer.candidates if c.turned_from is None] == [r.iteration for r in chosen]
    assert rim["recommended"] == answer.recommended and rim["robustness"]["trials"] == 10
    assert rim["answer_simulations"] == answer.simulations <= 12 + 8 + 1 + 10  # race, top-up, turn, study
    assert [c["iteration"] for c in rim["candidates"]] == [c.iteration for c in answer.candidates]
    assert all("samples" not in c for c in rim["candidates"]) and all(c.samples for c in answer.candidates
                                                                      if c.turned_from is None)
    by_iteration = {record.iteration: record for record in records}
    for candidate in answer.candidates:  # the volume is rescored where it is reported
        if candidate.turned_from is None and candidate.status == "success":
            assert candidate.volume == by_iteration[candidate.iteration].rescored_volume()

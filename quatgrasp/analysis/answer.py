"""A rim point's answer: its candidates raced under common perturbations, the winner turned into its window,
and the recommended grasp's own study (`AnswerStage`).

One simulated success is a knife edge, so the answer is not the search's single best grasp. The stage takes
up to `candidates` distinct grasps of the best band (`select_candidates`) and races them (Maron and Moore's
races, 1993): in round r every candidate still in the race is re-simulated under the same draw r of the
perturbation stream (common random numbers: the same TCP offset, turn and friction factor, so the
candidates are compared on equal terms), and a sequential probability ratio test (Wald 1945) decides for
each after every round whether its rim-grasp rate under perturbation is good (p >= `p1`) or poor
(p <= `p0`). Each local success adds ln(p1 / p0) to its log-likelihood ratio, each loss
ln((1 - p1) / (1 - p0)); it is dropped at ln(beta / (1 - alpha)) and accepted at ln((1 - beta) / alpha).
Wald's bounds are the stated error rates: a candidate that holds in `p1` of the perturbations is dropped
with probability at most `beta`, one that holds in `p0` or less is accepted with probability at most
`alpha` (a race cut short by its trial budget only decides less often). With the defaults (0.7, 0.9, 5 %,
10 %) about three losses drop a candidate and about twelve clean rounds accept one.

The race ends when a candidate is accepted (the most local successes among those accepted in that round
wins), when one is left, or when `race_trials` trials are spent (the best of those still in the race by
local successes, then successes, then nominal epsilon, wins). The winner's trials then go on along the
same stream up to `turn_trials` (a race that ends early leaves it a dozen or fewer, too few to see its
window's edge), and it is turned towards the middle of its window as those trials saw it (`window_centre`,
one simulation) and listed as a candidate of its own; if it is still in the winner's band, it is
recommended instead. Last, the recommended grasp gets `trials` fresh perturbations on draws of their own
(never the race's, whose winner they picked: the winner's curse), and that study is what the answer
reports.

The stage is a generator like the search: it yields the simulations it needs (a round's trials at once)
and is sent their answers. Given a logged answer it answers every request the logged one made from it, so
a resumed run repeats no simulation and, the stage being the same code, ends with the same answer.
"""

from __future__ import annotations

import math
import time
from collections.abc import Generator, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from quatgrasp.analysis.candidates import select_candidates, window_centre
from quatgrasp.analysis.work import GraspRequest, Request, TrialsRequest, study_requests
from quatgrasp.records import AnswerRecord, Candidate, EvaluationRecord, Study, Trial

# The race and the study use seeds of their own (the optimiser's seed plus these), so the reported study never
# sees the draws that chose its grasp.
RACE_SEED_OFFSET = 1_000_003
STUDY_SEED_OFFSET = 0
#: Settings of the perturbation itself.
NOISE_KEYS = ("position_noise", "angle_noise_deg", "friction_scale")


@dataclass(frozen=True)
class RaceRule:
    """The sequential test of one candidate: good at `p1`, poor at `p0`, with Wald's error rates."""

    p0: float = 0.7
    p1: float = 0.9
    alpha: float = 0.05
    beta: float = 0.1

    @property
    def step_held(self) -> float:
        return math.log(self.p1 / self.p0)

    @property
    def step_lost(self) -> float:
        return math.log((1.0 - self.p1) / (1.0 - self.p0))

    @property
    def accept_at(self) -> float:
        return math.log((1.0 - self.beta) / self.alpha)

    @property
    def drop_at(self) -> float:
        return math.log(self.beta / (1.0 - self.alpha))

    def decide(self, held: Sequence[bool]) -> str:
        """"accept", "drop" or "continue" after these rounds (the boundary is checked after each round)."""
        ratio = 0.0
        for local in held:
            ratio += self.step_held if local else self.step_lost
            if ratio >= self.accept_at:
                return "accept"
            if ratio <= self.drop_at:
                return "drop"
        return "continue"


@dataclass(frozen=True)
class AnswerSettings:
    """The config's `robustness` section as the stage reads it."""

    trials: int
    candidates: int
    candidate_separation_deg: float
    candidate_order: str
    race_trials: int
    recenter: bool
    rule: RaceRule
    noise: dict[str, float]
    turn_trials: int = 0

    @classmethod
    def from_config(cls, section: dict[str, Any]) -> AnswerSettings:
        race = section["race"]
        return cls(trials=int(section["trials"]), candidates=int(section["candidates"]),
                   candidate_separation_deg=float(section["candidate_separation_deg"]),
                   candidate_order=section["candidate_order"], race_trials=int(race["trials"]),
                   recenter=bool(section["recenter"]),
                   rule=RaceRule(race["p0"], race["p1"], race["alpha"], race["beta"]),
                   noise={key: float(section[key]) for key in NOISE_KEYS},
                   turn_trials=int(section["turn_trials"]) if section["recenter"] else 0)


class AnswerStage:
    """One rim point's answer stage, its rounds and their state (see the module docstring).

    `run()` is the generator: it yields lists of requests and returns the AnswerRecord (None when there is
    no candidate: nothing was evaluated). `logged`: an earlier answer whose trials answer the same requests.
    """

    def __init__(self, settings: AnswerSettings, rim_index: int, rim_point: Sequence[float],
                 records: Sequence[EvaluationRecord], seed: int, logged: AnswerRecord | None = None) -> None:
        self.settings = settings
        self.rim_index = rim_index
        self.rim_point = tuple(float(v) for v in rim_point)
        self.race_seed = int(seed) + RACE_SEED_OFFSET
        self.study_seed = int(seed) + STUDY_SEED_OFFSET
        # round r is draw r of a stream this long (the winner's top-up continues it)
        self.stream = max(1, settings.race_trials, settings.turn_trials)
        self.candidates = select_candidates(records, settings.candidates, settings.candidate_separation_deg,
                                            settings.candidate_order)
        self.samples: list[list[Trial]] = [[] for _ in self.candidates]
        self.dropped: dict[int, int] = {}  # candidate -> the round after which the test dropped it
        self.accepted: set[int] = set()
        self.rounds = 0
        self.simulations = 0
        self.logged = logged
        self._known = _answers_of(logged) if logged is not None else {}
        self._simulated = False  # whether any request went to simulation (not answered from the log)

    # ------------------------------------------------------------------------------------------ rounds
    @property
    def racing(self) -> list[int]:
        """The candidates still in the race."""
        return [i for i in range(len(self.candidates)) if i not in self.dropped and i not in self.accepted]

    def run(self) -> Generator[list[Request], list[Any], AnswerRecord | None]:
        """Race, turn, study: the whole stage."""
        if not self.candidates:
            return None
        started = time.perf_counter()
        winner = yield from self._race()
        if self.settings.recenter:
            yield from self._top_up(winner)
        entries = [Candidate.of(record, self.samples[i], dropped_after=self.dropped.get(i))
                   for i, record in enumerate(self.candidates)]
        recommended = winner
        if self.settings.recenter:
            turned = yield from self._turn(winner)
            if turned is not None:  # listed either way, so a resumed stage finds it; recommended if in the band
                entries.append(turned)
                if turned.band == entries[winner].band:
                    recommended = len(entries) - 1
        study = yield from self._study(entries[recommended].quaternion)
        if entries[recommended].turned_from is not None:  # a turned grasp has no race trials: its study's
            entries[recommended] = entries[recommended].with_trials(study.samples)
        if self.logged is not None and not self._simulated:  # every answer came from the logged one: it stands
            return self.logged
        return AnswerRecord(rim_index=self.rim_index, rim_point=self.rim_point, candidates=tuple(entries),
                            recommended=recommended, rounds=self.rounds, race_seed=self.race_seed,
                            stream=self.stream, study=study, simulations=self.simulations,
                            wall_time_s=time.perf_counter() - started)

    def _race(self) -> Generator[list[Request], list[Any], int]:
        """Rounds until a candidate is accepted, one is left or the trial budget is spent; the winner."""
        settings = self.settings
        spent = 0
        while len(self.candidates) > 1:
            racing = self.racing
            if len(racing) <= 1 or self.accepted or spent + len(racing) > settings.race_trials:
                break
            requests = [TrialsRequest(self.rim_point, self.candidates[i].quaternion, self.stream, self.race_seed,
                                      tuple(settings.noise.items()), (self.rounds, self.rounds + 1)) for i in racing]
            answers = yield from self._answered(requests)
            spent += len(racing)
            for index, trials in zip(racing, answers):
                self.samples[index].extend(trials)
                verdict = settings.rule.decide([t.local_success for t in self.samples[index]])
                if verdict == "drop":
                    self.dropped[index] = self.rounds
                elif verdict == "accept":
                    self.accepted.add(index)
            self.rounds += 1
        pool = sorted(self.accepted) or self.racing or list(range(len(self.candidates)))
        return max(pool, key=lambda i: (sum(t.local_success for t in self.samples[i]),
                                        sum(t.status == "success" for t in self.samples[i]),
                                        self.candidates[i].epsilon, -i))

    def _top_up(self, winner: int) -> Generator[list[Request], list[Any], None]:
        """The winner's trials continued on the race's stream up to `turn_trials`, one draw a request, so that
        its turn sees enough of its window (a race that ends early leaves it a dozen trials or fewer)."""
        have, want = len(self.samples[winner]), self.settings.turn_trials
        if want <= have:
            return
        requests = [TrialsRequest(self.rim_point, self.candidates[winner].quaternion, self.stream, self.race_seed,
                                  tuple(self.settings.noise.items()), (draw, draw + 1)) for draw in range(have, want)]
        answers = yield from self._answered(requests)
        for trials in answers:
            self.samples[winner].extend(trials)

    def _turn(self, winner: int) -> Generator[list[Request], list[Any], Candidate | None]:
        """The winner turned towards where its race trials held, simulated once (None when its trials all
        held or none did: nowhere to move)."""
        trials = self.samples[winner]
        centre = window_centre(self.candidates[winner].quaternion,
                               np.array([t.rotation_vector for t in trials], dtype=float).reshape(-1, 3),
                               np.array([t.local_success for t in trials], dtype=bool))
        if centre is None:
            return None
        request = GraspRequest(self.rim_point, tuple(float(v) for v in centre))
        self.simulations += 1
        turned = self._known.get(_key(request))  # the logged turned grasp
        if turned is None:
            self._simulated = True
            (result,) = yield [request]
            record = EvaluationRecord.from_result(self.rim_index, self.rim_point, None, request.quaternion, result)
            turned = Candidate.of(record, turned_from=winner)
        return turned

    def _study(self, quaternion: Sequence[float]) -> Generator[list[Request], list[Any], Study]:
        """The recommended grasp's study: `trials` perturbations on the study's own draws."""
        settings = self.settings
        parts = study_requests(self.rim_point, quaternion, settings.trials, self.study_seed, settings.noise)
        answers = yield from self._answered(parts)
        samples = [trial for part in answers for trial in part]
        return Study.of(samples, settings.noise["position_noise"], settings.noise["angle_noise_deg"],
                        settings.noise["friction_scale"], self.study_seed)

    # -------------------------------------------------------------------------------------- answers
    def _answered(self, requests: Sequence[TrialsRequest]) -> Generator[list[Request], list[Any], list[list[Trial]]]:
        """The trials of `requests`: from the logged answer where it made the same request, the rest yielded
        (simulated)."""
        answers: list[Any] = [self._known.get(_key(request)) for request in requests]
        missing = [i for i, answer in enumerate(answers) if answer is None]
        if missing:
            self._simulated = True
            results = yield [requests[i] for i in missing]
            for i, result in zip(missing, results):
                answers[i] = result.samples()
        self.simulations += sum(request.part[1] - request.part[0] for request in requests)
        return answers


def _key(request: Request) -> tuple:
    """What identifies a request's answer: the grasp (and for trials its stream, seed, noise and part)."""
    if isinstance(request, GraspRequest):
        return ("grasp", request.quaternion)
    return ("trials", request.quaternion, request.trials, request.seed, request.noise, request.part)


def _answers_of(logged: AnswerRecord) -> dict[tuple, Any]:
    """Every request a logged answer made, with its answer: race rounds, the turn and the study's parts."""
    from quatgrasp.analysis.work import TRIALS_PER_PART

    known: dict[tuple, Any] = {}
    noise = (("position_noise", logged.study.position_noise), ("angle_noise_deg", logged.study.angle_noise_deg),
             ("friction_scale", logged.study.friction_scale))
    for candidate in logged.candidates:
        if candidate.turned_from is not None:
            known[("grasp", candidate.quaternion)] = candidate.with_trials(())
            continue
        for round_index, trial in enumerate(candidate.samples):
            known[("trials", candidate.quaternion, logged.stream, logged.race_seed, noise,
                   (round_index, round_index + 1))] = [trial]
    study, samples = logged.study, logged.study.samples
    for start in range(0, study.trials, TRIALS_PER_PART):
        stop = min(study.trials, start + TRIALS_PER_PART)
        known[("trials", logged.chosen.quaternion, study.trials, study.seed, noise, (start, stop))] = list(samples[start:stop])
    return known

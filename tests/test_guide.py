"""The two-fidelity guide and the approach cone, for every method through ask and tell: what is evaluated
for real, what the model or the constraint answers instead, and the floors that keep a search going."""

from __future__ import annotations

import math

import numpy as np
import pytest

from quatgrasp.errors import InputError
from quatgrasp.geometry.s3 import rotate_vectors
from quatgrasp.optim import METHODS, Guide, GuideSettings, create_optimizer, maximize
from quatgrasp.sim.approach import cone_constraint, palm_normal_angle

AVAILABLE = [name for name, spec in METHODS.items() if spec.available()]
AXIS = np.array([0.0, 0.0, 1.0])


def f(q: np.ndarray) -> float:
    """A smooth function of the rotation with its maximum where the z axis turns onto +x."""
    return float(rotate_vectors(q, AXIS) @ np.array([1.0, 0.0, 0.0]))


def model(q: np.ndarray) -> float:
    """A cheap model of f: promising (3.5) only within 60 degrees of f's maximum, else f itself."""
    value = f(q)
    return 3.5 if value > 0.5 else value


def run(method: str, guide: Guide | None, budget: int = 40, constraint=None) -> tuple[list, list]:
    """Every evaluation's history entry and every rotation f was called at."""
    called: list[np.ndarray] = []

    def counted(q: np.ndarray) -> float:
        called.append(q.copy())
        return f(q)

    result = maximize(counted, method=method, budget=budget, seed=3, guide=guide, constraint=constraint)
    return result.history, called


@pytest.mark.parametrize("method", AVAILABLE)
def test_every_method_spends_its_budget_where_the_guide_sends_it(method):
    guide = Guide(model, GuideSettings(accept_above=3.0, patience=4, ratio=20))
    history, called = run(method, guide)
    real = [e for e in history if e.real]
    modelled = [e for e in history if e.guided]
    assert len(called) == len(real) <= 40 and modelled
    assert all(e.value == model(e.quaternion) for e in modelled)  # told the model's value
    assert all(model(e.quaternion) < 3.0 for e in modelled)  # a promising rotation is always evaluated
    run_length = 0
    for entry in history:  # at most `patience` model values in a row
        run_length = run_length + 1 if entry.guided else 0
        assert run_length <= 4
    assert guide.told == len(modelled) and guide.evaluations == len(modelled) + len(real)


@pytest.mark.parametrize("method", ["bamsoo", "random"])
def test_a_guided_search_is_deterministic(method):
    first = [(e.quaternion.tolist(), e.value, e.guided) for e in run(method, Guide(model))[0]]
    again = [(e.quaternion.tolist(), e.value, e.guided) for e in run(method, Guide(model))[0]]
    assert first == again


def test_the_model_is_not_asked_past_its_cap_and_then_every_rotation_is_evaluated():
    """ratio 1 at budget 40: 40 model values at most; from then on the search is the unguided one."""
    never = Guide(lambda q: -1.0, GuideSettings(accept_above=3.0, patience=1000, ratio=1))
    history, called = run("random", never)
    assert never.evaluations == 40 and never.told == 40
    assert [e.guided for e in history] == [True] * 40 + [False] * 40 and len(called) == 40


def test_the_screen_limit_grows_with_the_model_values_told_so_a_guide_does_not_end_a_search_early():
    """Random search, half the rotations screened, a model that turns most free ones away: unguided, the
    screen stops nothing; guided, 20 screened per budget unit alone would stop it long before its 40 real
    evaluations, but the limit also grants 20 per model value told, so it spends its budget."""
    from quatgrasp.optim import SCREENED_PER_BUDGET

    def screen(q: np.ndarray) -> float | None:
        return -2.0 if q[1] > 0 else None

    pessimist = Guide(lambda q: -1.0, GuideSettings(accept_above=3.0, patience=30, ratio=40))
    optimizer = create_optimizer("random", budget=40, seed=1, screen=screen, guide=pessimist)
    while proposals := optimizer.ask():
        for proposal in proposals:
            optimizer.tell(proposal, f(proposal.quaternion))
    assert optimizer.evaluations == 40 and not optimizer.screen_limit_reached
    assert optimizer.screened > SCREENED_PER_BUDGET * 40 // 2  # more than half the budget's share alone
    assert optimizer.screened < SCREENED_PER_BUDGET * (40 + pessimist.told)


def test_bamsoo_keeps_screened_values_out_of_its_gp(monkeypatch):
    """The GP holds the real and the model values; a screened rotation's value only enters the tree."""
    from quatgrasp.optim.gp import GaussianProcess

    added: list[np.ndarray] = []
    original = GaussianProcess.add
    monkeypatch.setattr(GaussianProcess, "add", lambda self, x, y: (added.append(np.array(x)), original(self, x, y))[1])

    def screen(q: np.ndarray) -> float | None:
        return -2.0 if f(q) < -0.2 else None

    result = maximize(f, "bamsoo", budget=40, seed=3, screen=screen, guide=Guide(model))
    screened = [e for e in result.history if e.screened]
    kept = [e for e in result.history if not e.screened]
    assert screened and len(added) == len(kept)  # every real and model value, nothing screened


def test_patience_zero_evaluates_everything_and_the_model_values_are_never_the_best():
    guide = Guide(model, GuideSettings(patience=0))
    history, called = run("soo", guide)
    assert not any(e.guided for e in history) and len(called) == 40
    optimizer = create_optimizer("random", budget=5, seed=0, guide=Guide(lambda q: 10.0 if q[0] > 0 else -9.0,
                                                                         GuideSettings(accept_above=20.0)))
    while proposals := optimizer.ask():
        for proposal in proposals:
            optimizer.tell(proposal, -5.0)
    assert optimizer.best is not None and not optimizer.best.guided  # a model value is a guess, not f
    result = optimizer.result()
    assert result.fun == -5.0 and result.nfev == 5 and result.nguided == optimizer.state.guide.told > 0


@pytest.mark.parametrize("settings", [{"patience": -1}, {"ratio": 1.5}, {"accept_above": math.inf},
                                      {"patience": True}])
def test_bad_guide_settings_name_the_setting(settings):
    with pytest.raises(InputError, match=f"guide {next(iter(settings))}"):
        GuideSettings(**settings)


def test_a_model_that_returns_nan_is_a_clear_error():
    with pytest.raises(InputError, match="guide: the model returned a non-finite value"):
        run("random", Guide(lambda q: math.nan))


# ------------------------------------------------------------------------------------------ approach cone
@pytest.mark.parametrize("method", AVAILABLE)
def test_every_method_honours_the_approach_cone_before_any_evaluation(method):
    """A 40 degree cone about -z for a palm normal along +z: nothing outside it is evaluated or recorded."""
    cone = cone_constraint((0.0, 0.0, -1.0), 40.0, AXIS)
    history, called = run(method, None, budget=30, constraint=cone)
    assert called and all(palm_normal_angle(q, AXIS, -AXIS) <= math.radians(40.0) + 1e-12 for q in called)
    assert all(cone(e.quaternion) is None for e in history)


def test_the_cone_tells_how_far_outside_a_rotation_is():
    cone = cone_constraint((1.0, 0.0, 0.0), 30.0, AXIS)
    about_y = lambda degrees: np.array([math.cos(math.radians(degrees) / 2), 0.0,  # noqa: E731
                                        math.sin(math.radians(degrees) / 2), 0.0])
    assert cone(about_y(90.0)) is None and cone(about_y(65.0)) is None  # palm normal 25 degrees off the axis
    near, far = cone(about_y(45.0)), cone(about_y(-90.0))  # 45 and 180 degrees off it
    assert -4.0 > near > far >= -5.0
    assert near == pytest.approx(-4.0 - math.radians(15.0) / math.pi)
    with pytest.raises(InputError, match="approach_cone.axis"):
        cone_constraint((0.0, 0.0, 0.0), 30.0, AXIS)


# ------------------------------------------------------------------------------------------ a grasp run
def test_a_run_logs_the_kinematic_model_and_keeps_to_its_approach_cone(tmp_path):
    """On the goblet: every orientation the guide put to the model is on /quatgrasp/kinematic, counted per
    rim point in summary.json, and with a cone about -z (palm down onto the rim) no logged evaluation,
    simulated or screened, points its palm outside it."""
    import json

    from quatgrasp.experiment.config import load_config
    from quatgrasp.experiment.log import read_evaluations, read_kinematic
    from quatgrasp.experiment.runner import run_experiment
    from quatgrasp.resources import configs_dir

    config = load_config(configs_dir() / "example.yaml",
                         ["optimizer.budget=12", "rim_points.count=2", "robustness.trials=0",
                          "gripper.approach_cone={axis: [0, 0, -1], half_angle_deg: 60}"])
    run_dir = run_experiment(config, tmp_path, jobs=1)
    records, modelled = read_evaluations(run_dir / "evaluations.mcap")[0], read_kinematic(run_dir / "evaluations.mcap")
    summary = json.loads((run_dir / "summary.json").read_text())
    assert [row["kinematic_evaluations"] for row in summary["rim_points"]] == [
        sum(1 for r in modelled if r.rim_index == rim) for rim in (0, 1)]
    assert summary["kinematic_evaluations"] == len(modelled) > 24
    simulated = {(r.rim_index, r.iteration) for r in records if not r.screened}
    assert simulated == {(r.rim_index, r.iteration) for r in modelled if r.simulated}
    palm = np.array([0.0, 0.0, 1.0])
    assert all(palm_normal_angle(np.array(r.quaternion), palm, -AXIS) <= math.radians(60.0) + 1e-9
               for r in [*records, *modelled])

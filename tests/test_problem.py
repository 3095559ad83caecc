"""The scriptable grasp problem: one rim point of a config posed as the run poses it, so a script's search
is the run's search, value for value."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

import quatgrasp
from quatgrasp.cli import app
from quatgrasp.errors import InputError
from quatgrasp.experiment.log import read_evaluations
from quatgrasp.resources import configs_dir

EXAMPLE = configs_dir() / "example.yaml"
SMALL = ["optimizer.budget=10", "rim_points.count=2", "robustness.trials=0"]


@pytest.fixture(scope="module")
def problem() -> quatgrasp.GraspProblem:
    return quatgrasp.grasp_problem(EXAMPLE, rim=1, overrides=SMALL)


def untimed(record):
    """A record without its timings (they differ between two runs of one episode) or its tree cell."""
    return dataclasses.replace(record, wall_time_s=0.0, timings={}, cell=None)


def test_the_problems_search_is_the_runs_search_of_that_rim_point(problem, tmp_path: Path) -> None:
    """`problem.maximize()` asks what `quatgrasp run` asks at that rim point, and f gives what the run
    logged there: the same orientations, objectives and records."""
    result = CliRunner().invoke(app, ["run", str(EXAMPLE), "--out", str(tmp_path), "--jobs", "1",
                                      *[item for override in SMALL for item in ("--set", override)]])
    assert result.exit_code == 0, result.output
    logged = [r for r in read_evaluations(Path(result.stdout.splitlines()[-1]) / "evaluations.mcap")[0]
              if r.rim_index == 1]
    simulated = sorted((r for r in logged if not r.screened), key=lambda r: r.iteration)
    searched = problem.maximize()
    real = [e for e in searched.history if e.real]
    assert searched.nfev == len(real) == len(simulated) == 10
    assert [e.iteration for e in real] == [r.iteration for r in simulated]
    assert [tuple(e.quaternion) for e in real] == [r.quaternion for r in simulated]
    assert [e.value for e in real] == [r.objective for r in simulated]
    assert searched.nscreened == sum(r.screened for r in logged) and searched.nguided > 0
    best = max(simulated, key=lambda r: r.objective)
    assert searched.fun == best.objective and tuple(searched.x) == best.quaternion
    assert untimed(problem.record(searched.x, best.iteration)) == untimed(best)


def test_screen_and_guide_are_the_runs(problem) -> None:
    """The screen answers an orientation whose open hand collides (the precheck's value) and lets a free one
    through; the guide is the config's, over the kinematic model, and off with `optimizer.guide: none`."""
    rng = np.random.default_rng(3)
    orientations = rng.normal(size=(40, 4))
    orientations /= np.linalg.norm(orientations, axis=1, keepdims=True)
    values = [problem.screen(q) for q in orientations]
    blocked = [v for v in values if v is not None]
    assert blocked and len(blocked) < len(values)  # some collide, some are free
    assert all(v < 0.0 for v in blocked)  # a colliding grasp scores in the collision band
    q = orientations[[i for i, v in enumerate(values) if v is None][0]]
    assert problem.model(q) == problem.kinematic(q).score
    assert problem.guide() is not None and problem.guide().settings.accept_above == 3.0
    unguided = quatgrasp.grasp_problem(EXAMPLE, rim=1, overrides=[*SMALL, "optimizer.guide=none"],
                                       simulator=problem.simulator)
    assert unguided.guide() is None and unguided.maximize(budget=4).nguided == 0
    lifting = quatgrasp.grasp_problem(EXAMPLE, rim=1, overrides=[*SMALL, "optimizer.guide=kinematic-lift"],
                                      simulator=problem.simulator)
    assert lifting.guide() is not None and lifting.maximize(budget=4).nguided > 0
    assert np.isnan(problem.kinematic(q).lift_shortfall)  # the plain model does not check the lift
    assert lifting.kinematic(q).band != "pinch" or np.isfinite(lifting.kinematic(q).lift_shortfall)


def test_changes_replace_the_configs_search_settings(problem) -> None:
    result = problem.maximize(method="random", budget=3, seed=5, guide=None, screen=None)
    assert (result.method, result.nfev, result.nscreened, result.nguided) == ("random", 3, 0, 0)
    assert result.fun == max(problem.f(e.quaternion) for e in result.history)


@pytest.mark.parametrize("rim", [2, -1, 1.0, True])
def test_a_rim_index_outside_the_configs_points_is_an_input_error(problem, rim) -> None:
    with pytest.raises(InputError, match="rim: expected a rim point index from 0 to 1"):
        quatgrasp.grasp_problem(EXAMPLE, rim=rim, overrides=SMALL, simulator=problem.simulator)


def test_a_bad_config_is_an_input_error_naming_it(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="missing.yaml"):
        quatgrasp.grasp_problem(tmp_path / "missing.yaml")
    with pytest.raises(InputError, match="optimizer.budget"):
        quatgrasp.grasp_problem(EXAMPLE, overrides=["optimizer.budget=-3"])


def test_the_package_offers_the_problem_and_the_optimisers_without_loading_them_on_import() -> None:
    import subprocess
    import sys

    probe = ("import sys, quatgrasp; assert 'mujoco' not in sys.modules and 'quatgrasp.optim' not in sys.modules; "
             "assert callable(quatgrasp.maximize) and 'quatgrasp.optim' in sys.modules; "
             "assert {'grasp_problem', 'maximize'} <= set(dir(quatgrasp))")
    assert subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True).returncode == 0
    with pytest.raises(AttributeError, match="no attribute 'nothing'"):
        quatgrasp.nothing  # noqa: B018


def test_a_scene_without_a_kinematic_model_is_searched_unguided(problem) -> None:
    """Where the fingers' free closing is unstable the simulator has no kinematic model: the problem's guide
    is then None (every orientation simulated), and asking the model says why it cannot."""
    class Unwalkable:  # the real simulator's answers, but no kinematic model
        def __init__(self, simulator):
            self.simulator = simulator

        def kinematic_model(self, lift=False):
            return None

        def __getattr__(self, name):
            return getattr(self.simulator, name)

    bare = quatgrasp.GraspProblem(problem.config, problem.rim_index, problem.rim_point, Unwalkable(problem.simulator))
    assert bare.guide() is None
    with pytest.raises(RuntimeError, match="no kinematic grasp model"):
        bare.model(np.array([1.0, 0.0, 0.0, 0.0]))
    assert bare.maximize(budget=2).nguided == 0

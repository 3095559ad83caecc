"""One rim point of a config as a maximisation over gripper orientations (`GraspProblem`).

`quatgrasp run` poses each rim point this way, so a script gets the run's values: the same simulator and
objective (`f`), the same collision precheck (`screen`), kinematic guide (`guide`) and approach cone
(`constraint`). The optimisers know nothing of grasps; this is where the two meet.

    problem = grasp_problem("configs/example.yaml", rim=0)
    result = maximize(problem.f, screen=problem.screen, guide=problem.guide(), budget=60)
    problem.simulate(result.x).status
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from quatgrasp.errors import InputError


@dataclass
class GraspProblem:
    """A rim point of a resolved config with the simulator that scores its grasps.

    Orientations are unit quaternions (w, x, y, z) of the flange in the object frame; the TCP stays on
    `rim_point`. Every method is deterministic: the same orientation gives the same value.
    """

    config: dict[str, Any]
    rim_index: int
    rim_point: np.ndarray
    simulator: Any  # quatgrasp.sim.GraspSimulator

    # ------------------------------------------------------------------------------- the objective
    def simulate(self, q: np.ndarray):
        """The simulated grasp at orientation q: a `quatgrasp.sim.GraspResult` (status, epsilon, contacts,
        poses, objective)."""
        return self.simulator.evaluate(self.rim_point, np.asarray(q, dtype=float))

    def f(self, q: np.ndarray) -> float:
        """The objective the run maximises: the simulated grasp's graded score (quatgrasp.sim.objective)."""
        return float(self.simulate(q).objective)

    def record(self, q: np.ndarray, iteration: int | None = None):
        """The simulated grasp at q as the log holds it (`quatgrasp.records.EvaluationRecord`)."""
        from quatgrasp.records import EvaluationRecord

        q = np.asarray(q, dtype=float)
        return EvaluationRecord.from_result(self.rim_index, self.rim_point, iteration, q, self.simulate(q))

    # ------------------------------------------------------------------ what the run adds to f
    def precheck(self, q: np.ndarray):
        """The collision precheck's grasp at q when the open hand already collides there (its result, as the
        log holds a screened orientation), else None."""
        check = self.simulator.precheck(self.rim_point, np.asarray(q, dtype=float))
        return None if check.free else check.result

    def screen(self, q: np.ndarray) -> float | None:
        """For `maximize(..., screen=)`: None where the open hand is free (worth simulating), else the
        colliding grasp's objective, which costs no budget."""
        result = self.precheck(q)
        return None if result is None else float(result.objective)

    def kinematic(self, q: np.ndarray):
        """The kinematic grasp model's answer at q (`quatgrasp.sim.kinematic.KinematicGrasp`): about a
        twentieth of a simulation's cost. RuntimeError where the scene has no model (its free closing is
        unstable, so there is nothing to walk; `guide()` is then None)."""
        model = self._kinematic_model()
        if model is None:
            raise RuntimeError("this scene has no kinematic grasp model: the fingers' free closing is unstable")
        return model.evaluate(self.rim_point, np.asarray(q, dtype=float))

    def _kinematic_model(self):
        """The simulator's kinematic model of the config's guide (`kinematic-lift`: the one checking the lift)."""
        return self.simulator.kinematic_model(lift=self.config["optimizer"]["guide"] == "kinematic-lift")

    def model(self, q: np.ndarray) -> float:
        """The kinematic model's score at q, on the scale of f's bands."""
        return float(self.kinematic(q).score)

    def guide(self, model: Callable[[np.ndarray], float] | None = None):
        """The config's guide (`optimizer.guide`, `optimizer.guide_options`) over `model` (default the
        kinematic model's score), or None when the config has none or the scene has no kinematic model
        (every orientation is then simulated, as unguided)."""
        from quatgrasp.optim import Guide, GuideSettings

        settings = self.config["optimizer"]
        if settings["guide"] == "none" or self._kinematic_model() is None:
            return None
        return Guide(model or self.model, GuideSettings(**settings["guide_options"]))

    @property
    def constraint(self):
        """The config's approach cone (`gripper.approach_cone`) as an optimiser constraint, or None."""
        cone = self.config["gripper"].get("approach_cone")
        if cone is None:
            return None
        from quatgrasp.sim.approach import cone_constraint

        return cone_constraint(cone["axis"], cone["half_angle_deg"], self.simulator.gripper.palm_normal)

    # -------------------------------------------------------------------------------- searches
    def optimizer(self, **changes: Any):
        """An ask/tell optimiser set up as the run sets it up (method, budget, seed and options of the
        config's `optimizer`; its screen, guide and cone); `changes` replace any of method, budget, seed,
        screen, guide, constraint, callback or method options."""
        from quatgrasp.optim import create_optimizer

        settings = self.config["optimizer"]
        setup = dict(method=settings["method"], budget=settings["budget"], seed=settings["seed"],
                     screen=self.screen if settings["screen"] else None, guide=self.guide(),
                     constraint=self.constraint)
        options = dict(settings["options"]) if changes.get("method", setup["method"]) == setup["method"] else {}
        setup.update(options)
        setup.update(changes)
        return create_optimizer(**setup)

    def maximize(self, **changes: Any):
        """The run's search of this rim point with f simulated in this process, one orientation at a time;
        an `OptimizeResult` (`x`, `fun`, `nfev`, history). `changes` as in `optimizer`."""
        optimizer = self.optimizer(**changes)
        while proposals := optimizer.ask(1):
            for proposal in proposals:
                optimizer.tell(proposal, self.f(proposal.quaternion))
        return optimizer.result()


def grasp_problem(config: str | Path, rim: int = 0, overrides: Sequence[str] = (),
                  simulator: Any = None) -> GraspProblem:
    """Rim point `rim` of a config file (with `--set`-style `overrides`) as a GraspProblem. InputError (one
    line, naming the field or file) for a bad config, mesh or rim index. `simulator`: one already built for
    this config's object, gripper and sim settings."""
    from quatgrasp.experiment.config import load_config
    from quatgrasp.objects import object_from_config, rim_points_from_config
    from quatgrasp.sim import GraspSimulator

    resolved = load_config(Path(config), list(overrides)).resolved()
    grasp_object = simulator.obj if simulator is not None else object_from_config(resolved["object"])
    points = rim_points_from_config(resolved["rim_points"], grasp_object)
    if isinstance(rim, bool) or not isinstance(rim, (int, np.integer)) or not 0 <= rim < len(points):
        raise InputError(f"rim: expected a rim point index from 0 to {len(points) - 1}, got {rim!r}")
    if simulator is None:
        simulator = GraspSimulator.from_config(resolved, grasp_object)
    return GraspProblem(resolved, int(rim), np.asarray(points[rim], dtype=float), simulator)

"""The methods a robotics user reaches for outside quatgrasp, behind the same budget, screen and
de-duplication as every other method. They need the optional `peers` extra (optuna, cmaes).

- `tpe`: Optuna's TPESampler (Bergstra et al. 2011; multivariate, Falkner et al. 2018), seeded, on the unit
  cube mapped to rotations by Shoemake's uniform map, so its uniform prior is the uniform distribution on
  SO(3). A batch is the next trials, the pending ones handled by Optuna's constant liar.
- `cmaes`: CMA-ES (Hansen 2016) from the `cmaes` package in a tangent chart q = q0 * exp(r / 2) around a
  seeded uniformly random start q0, r in [-pi, pi]^3; when it stops (its own criteria), it restarts from a
  new random start. A batch is at most one generation.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass

import numpy as np

from quatgrasp.geometry.s3 import canonicalize, from_uniform_cube, quat_multiply, random_quaternions
from quatgrasp.geometry.so3 import rotation_vector_quaternions
from quatgrasp.optim.registry import BadOption, SpaceOptions, is_number, is_positive_int, register
from quatgrasp.optim.state import BudgetExhausted, SearchState
from quatgrasp.optim.tree import Expansion


@dataclass(frozen=True)
class TpeOptions(SpaceOptions):
    """`startup_trials`: random trials before the Parzen estimators take over (Optuna's default 10).
    `domain` is accepted and changes nothing: the cube covers every rotation."""

    startup_trials: int = 10

    def __post_init__(self) -> None:
        super().__post_init__()
        if not is_positive_int(self.startup_trials):
            raise BadOption("startup_trials", f"expected a positive integer, got {self.startup_trials!r}")


@register("tpe", TpeOptions, max_budget=5_000, batch="the next trials (Optuna's constant liar for pending ones)",
          extra="peers", requires=("optuna",))
def tpe_search(state: SearchState, options: TpeOptions, seed: int) -> Expansion:
    """Optuna's multivariate TPE, maximising, one trial per requested rotation."""
    import optuna
    from optuna.distributions import FloatDistribution

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
        sampler = optuna.samplers.TPESampler(multivariate=True, constant_liar=True, seed=seed,
                                             n_startup_trials=options.startup_trials)
    study = optuna.create_study(direction="maximize", sampler=sampler)
    cube = {name: FloatDistribution(0.0, 1.0) for name in ("u1", "u2", "u3")}
    try:
        while not state.exhausted:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", optuna.exceptions.ExperimentalWarning)
                trial = study.ask(cube)
            u = np.array([trial.params["u1"], trial.params["u2"], trial.params["u3"]])
            ticket = state.request(canonicalize(from_uniform_cube(u)))
            ticket.then(lambda value, trial=trial: study.tell(trial, value))
            if state.full:
                yield
    except BudgetExhausted:
        pass
    if state.pending:
        yield


@dataclass(frozen=True)
class CmaesOptions(SpaceOptions):
    """`sigma`: the initial step (radians of rotation); `population`: candidates per generation (0: CMA-ES's
    default 4 + 3 ln 3 = 7). `domain` is accepted and changes nothing: the chart covers every rotation."""

    sigma: float = 0.6
    population: int = 0

    def __post_init__(self) -> None:
        super().__post_init__()
        if not (is_number(self.sigma) and 0 < self.sigma <= math.pi):
            raise BadOption("sigma", f"must be a number in (0, pi], got {self.sigma!r}")
        if not (isinstance(self.population, int) and not isinstance(self.population, bool)
                and (self.population == 0 or self.population >= 2)):
            raise BadOption("population", f"expected 0 (the default) or an integer >= 2, got {self.population!r}")


@register("cmaes", CmaesOptions, max_budget=200_000, batch="at most one generation", extra="peers",
          requires=("cmaes",))
def cmaes_search(state: SearchState, options: CmaesOptions, seed: int) -> Expansion:
    """CMA-ES on rotation vectors around a random start, minimising -f, restarted whenever it stops."""
    from cmaes import CMA

    rng = np.random.default_rng(seed)
    bounds = np.tile([-math.pi, math.pi], (3, 1))
    try:
        while not state.exhausted:
            start = random_quaternions(1, rng)[0]
            cma = CMA(mean=np.zeros(3), sigma=float(options.sigma), bounds=bounds,
                      seed=int(rng.integers(2**31 - 1)), population_size=options.population or None)
            while not state.exhausted and not cma.should_stop():
                steps = [cma.ask() for _ in range(cma.population_size)]
                tickets = []
                for step in steps:
                    tickets.append(state.request(canonicalize(quat_multiply(start, rotation_vector_quaternions(step)))))
                    if state.full:
                        yield
                if state.pending:
                    yield
                cma.tell([(step, -ticket.value) for step, ticket in zip(steps, tickets)])
    except BudgetExhausted:
        pass
    if state.pending:
        yield

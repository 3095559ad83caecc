"""The optimisers: the contract every method keeps (budget, no repeats, callback, determinism, seeds, errors),
as `maximize` and as ask/tell objects, with batches and screening."""

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from quatgrasp.errors import InputError
from quatgrasp.geometry.s3 import canonicalize, quat_multiply, random_quaternions, rotation_angle
from quatgrasp.geometry.so3 import rotation_vector_quaternions
from quatgrasp.optim import (METHODS, SCREENED_PER_BUDGET, OptionError, create_optimizer, default_options,
                             maximize)
from quatgrasp.optim.bamsoo import confidence_width
from quatgrasp.optim.gp import GaussianProcess, average_ranks
from quatgrasp.optim import seed_rotation

CENTRES = random_quaternions(3, 42)
KAPPAS, HEIGHTS = np.array([10.0, 5.0, 20.0]), np.array([1.0, 0.8, 0.9])

CONFIGURATIONS = [
    ("bamsoo", {}),
    ("bamsoo", {"domain": "s3", "split": "octree", "kernel": "chart"}),
    ("bamsoo", {"domain": "s3", "split": "longest"}),
    ("bamsoo", {"split": "octree", "h_max": 2}),
    ("bamsoo", {"warp": "rank", "kappa_grid": (10.0, 40.0, 160.0, 640.0), "refit_every": 7}),
    ("bamsoo", {"local_every": 2, "local_length_deg": 5.0}),
    ("bamsoo", {"explore_every": 3}),
    ("soo", {}),
    ("soo", {"domain": "s3", "split": "octree"}),
    ("random", {}),
    ("direct", {}),
    ("direct", {"domain": "s3"}),
]
PEERS = [("tpe", {}), ("cmaes", {}), ("cmaes", {"population": 4, "sigma": 0.2})]


class Recorder:
    """A bump-sum objective that remembers every rotation it was called with."""

    def __init__(self) -> None:
        self.calls: list[np.ndarray] = []

    def __call__(self, q: np.ndarray) -> float:
        assert q.shape == (4,) and abs(np.linalg.norm(q) - 1.0) < 1e-12
        self.calls.append(q.copy())
        return float(HEIGHTS @ np.exp(KAPPAS * (np.square(CENTRES @ q) - 1.0)))


@pytest.mark.parametrize("method, options", CONFIGURATIONS + PEERS)
def test_budget_respected_and_no_rotation_evaluated_twice(method, options):
    f = Recorder()
    seen = []
    result = maximize(f, method, budget=60, seed=3, callback=seen.append, **options)
    assert len(f.calls) == len(result.history) <= 60
    if method != "direct":  # DIRECT may converge before its budget
        assert len(f.calls) == 60
    calls = np.array(f.calls)
    closeness = np.abs(calls @ calls.T) - 2 * np.eye(len(calls))
    assert closeness.max() < 1 - 1e-12  # no two calls on the same rotation, antipodes included
    assert [e.iteration for e in result.history] == list(range(1, len(calls) + 1))
    assert seen == result.history
    np.testing.assert_array_equal([e.quaternion for e in result.history], calls)
    assert result.fun == max(e.value for e in result.history) and result.nfev == len(result.history)
    assert f(result.x) == result.fun
    assert result.method == method and set(options.items()) <= set(result.options.items())


@pytest.mark.parametrize("method, options", CONFIGURATIONS[:3] + CONFIGURATIONS[4:] + PEERS)
def test_deterministic_for_a_seed(method, options):
    first = maximize(Recorder(), method, budget=40, seed=5, **options)
    second = maximize(Recorder(), method, budget=40, seed=5, **options)
    np.testing.assert_array_equal([e.quaternion for e in first.history], [e.quaternion for e in second.history])
    assert [e.value for e in first.history] == [e.value for e in second.history]


def test_seed_rotates_the_partition_globally():
    root_centre = np.array([0.0, 0.0, 0.0, 1.0])  # the so3 root's centre (pi/2, pi/2, pi/2)
    identity = maximize(Recorder(), "soo", budget=10, seed=0)
    np.testing.assert_allclose(identity.history[0].quaternion, root_centre, atol=1e-15)
    flat = maximize(lambda q: 1.0, "soo", budget=20, seed=0)  # a flat f: the search path ignores the values
    rotated = maximize(lambda q: 1.0, "soo", budget=20, seed=9)
    g = seed_rotation(9)
    for a, b in zip(flat.history, rotated.history):
        # same cells, every point moved by the same rotation g
        assert np.array_equal(a.cell.lower, b.cell.lower)
        assert rotation_angle(canonicalize(quat_multiply(g, a.quaternion)), b.quaternion) < 1e-12
    assert rotation_angle(g, np.array([1.0, 0, 0, 0])) > 1e-3


def test_tree_methods_record_the_cell_of_each_evaluation():
    result = maximize(Recorder(), "bamsoo", budget=30, seed=0)
    for evaluation in result.history:
        assert evaluation.cell is not None
        assert np.all(evaluation.cell.lower <= evaluation.cell.center) and np.all(evaluation.cell.center <= evaluation.cell.upper)
        np.testing.assert_allclose(canonicalize(evaluation.cell.quaternion), evaluation.quaternion, atol=1e-15)
    assert maximize(Recorder(), "random", budget=5).history[0].cell is None


def test_s3_domain_looks_antipodes_up_instead_of_spending_budget():
    # SOO's s3 octree: the second half of the first split repeats the first half exactly
    result = maximize(Recorder(), "soo", budget=9, domain="s3", split="octree")
    roots_and_children = result.history
    assert len(roots_and_children) == 9
    depths = [e.cell.depth for e in roots_and_children]
    assert depths[:5] == [0, 1, 1, 1, 1] and depths[5:] == [2, 2, 2, 2]


def test_guard_forces_evaluations_when_every_child_would_be_pruned():
    f = Recorder()
    result = maximize(f, "bamsoo", budget=25, max_nodes_per_evaluation=1, eta=0.99)
    assert len(result.history) == 25


def test_slow_growing_fixed_depth_limit_still_spends_the_budget():
    result = maximize(Recorder(), "bamsoo", budget=80, h_max=1)
    assert len(result.history) == 80
    assert max(e.cell.depth for e in result.history) >= 2  # h_max follows the shallowest leaf down


BAD_OPTIONS = {
    "bamsoo": [("kernel", "matern"), ("eta", 1.5), ("kappa", "wide"), ("h_max", "log"), ("split", "thirds"),
               ("jitter", 0.0), ("max_nodes_per_evaluation", 0), ("domain", "r4"), ("warp", "log"),
               ("kappa_grid", 40.0), ("kappa_grid", [10.0, -40.0]), ("kappa_grid", ["wide"]), ("refit_every", 0),
               ("refit_every", 2.5), ("local_every", -1), ("local_every", True), ("local_length_deg", 0.0),
               ("local_length_deg", 120.0), ("explore_every", -2), ("explore_every", 1.5)],
    "soo": [("split", "halves"), ("h_max", 0), ("domain", "so2")],
    "random": [("domain", "r3")],
    "direct": [("locally_biased", "yes"), ("domain", "s2")],
    "tpe": [("startup_trials", 0), ("domain", "x")],
    "cmaes": [("sigma", 0.0), ("sigma", 4.0), ("population", 1), ("domain", "x")],
}


@pytest.mark.parametrize("method, option, value",
                         [(method, option, value) for method, bad in BAD_OPTIONS.items() for option, value in bad])
def test_a_bad_option_is_named_with_its_method(method, option, value):
    with pytest.raises(OptionError, match=rf"^{method} option {option}: ") as caught:
        create_optimizer(method, budget=5, **{option: value})
    assert caught.value.method == method and caught.value.option == option


@pytest.mark.parametrize("method", sorted(BAD_OPTIONS))
def test_every_method_accepts_the_domain_and_rejects_unknown_options(method):
    assert set(BAD_OPTIONS) == set(METHODS)
    assert default_options(method)["domain"] == "so3"
    for domain in ("so3", "s3"):
        assert len(maximize(Recorder(), method, budget=12, domain=domain).history) == 12
    with pytest.raises(OptionError, match=rf"^{method} option kernal: unknown option 'kernal'"):
        create_optimizer(method, budget=5, kernal="chart")


def test_methods_budgets_and_seeds_are_checked():
    with pytest.raises(InputError, match="method.*'simplex'"):
        maximize(Recorder(), "simplex")
    with pytest.raises(InputError, match="budget"):
        maximize(Recorder(), "random", budget=0)
    with pytest.raises(InputError, match="seed"):
        maximize(Recorder(), "random", budget=3, seed=-1)
    with pytest.raises(InputError, match="objective"):
        maximize(lambda q: float("nan"), "soo", budget=5)
    for method, spec in METHODS.items():
        with pytest.raises(InputError, match=rf"budget: {method} holds at most {spec.max_budget} evaluations"):
            create_optimizer(method, budget=spec.max_budget + 1)
    assert default_options("bamsoo")["kernel"] == "quaternion"


def test_a_method_whose_extra_is_missing_names_the_extra(monkeypatch: pytest.MonkeyPatch):
    monkeypatch.setitem(METHODS, "tpe", dataclasses.replace(METHODS["tpe"], requires=("no_such_module_xyz",)))
    with pytest.raises(InputError, match=r"'tpe' needs the optional 'peers' extra .*quatgrasp\[peers\]"):
        create_optimizer("tpe", budget=5)


@pytest.mark.parametrize("method, options", CONFIGURATIONS + PEERS)
def test_an_ask_tell_loop_gives_the_history_of_maximize(method, options):
    reference = maximize(Recorder(), method, budget=40, seed=2, **options)
    optimizer, f = create_optimizer(method, budget=40, seed=2, **options), Recorder()
    while proposals := optimizer.ask():
        assert len(proposals) == 1
        optimizer.tell(proposals[0], f(proposals[0].quaternion))
    assert optimizer.ask() == [] and optimizer.best.value == reference.fun
    np.testing.assert_array_equal([e.quaternion for e in optimizer.history], [e.quaternion for e in reference.history])
    assert [e.iteration for e in optimizer.history] == [e.iteration for e in reference.history]


@pytest.mark.parametrize("method", ["bamsoo", "soo", "random", "direct", "tpe", "cmaes"])
def test_ask_4_gives_four_distinct_rotations_not_evaluated_yet(method):
    optimizer, f = create_optimizer(method, budget=30, seed=1), Recorder()
    sizes, evaluated = [], np.zeros((0, 4))
    while proposals := optimizer.ask(4):
        sizes.append(len(proposals))
        batch = np.array([p.quaternion for p in proposals])
        closeness = np.abs(batch @ batch.T) - 2 * np.eye(len(batch))
        assert closeness.max(initial=0) < 1 - 1e-12  # distinct within the batch, q and -q included
        if len(evaluated):
            assert np.abs(batch @ evaluated.T).max() < 1 - 1e-12  # and none evaluated before
        assert all(abs(np.linalg.norm(q) - 1) < 1e-12 and np.allclose(q, canonicalize(q)) for q in batch)
        with pytest.raises(RuntimeError, match="tell every proposal"):
            optimizer.ask(4)
        for proposal in proposals:
            optimizer.tell(proposal, f(proposal.quaternion))
        evaluated = np.concatenate([evaluated, batch])
    assert sum(sizes) == 30 == optimizer.evaluations
    # batches are full but where the method needs values first: a tree's root, the budget's end, or the end
    # of a CMA-ES generation (7 candidates)
    ends = np.cumsum(sizes)
    partial = [end for size, end in zip(sizes, ends) if size < 4 and end != 30]
    if method == "cmaes":
        assert all(end % 7 == 0 for end in partial)
    else:
        assert len(partial) <= 1


@pytest.mark.parametrize("method", ["bamsoo", "soo", "direct", "tpe", "cmaes"])
def test_the_same_seed_and_batch_give_the_same_search(method):
    first = maximize(Recorder(), method, budget=40, seed=4, batch=3)
    second = maximize(Recorder(), method, budget=40, seed=4, batch=3)
    np.testing.assert_array_equal([e.quaternion for e in first.history], [e.quaternion for e in second.history])
    assert len(first.history) == 40


def test_tell_checks_its_proposal():
    optimizer = create_optimizer("random", budget=5, seed=0)
    (proposal,) = optimizer.ask()
    optimizer.tell(proposal, 1.0)
    with pytest.raises(ValueError, match="not an outstanding proposal"):
        optimizer.tell(proposal, 2.0)


def half_blocked(q: np.ndarray) -> float | None:
    """A screen rejecting rotations with x > 0, with a penalty that says how far in they are."""
    return None if q[1] <= 0 else -2.0 - q[1]


@pytest.mark.parametrize("method", ["bamsoo", "soo", "random", "direct", "tpe", "cmaes"])
def test_screened_rotations_cost_no_budget_and_are_in_the_history(method):
    f, seen = Recorder(), []
    result = maximize(f, method, budget=30, seed=0, screen=half_blocked, callback=seen.append, batch=2)
    screened = [e for e in result.history if e.screened]
    simulated = [e for e in result.history if not e.screened]
    assert len(simulated) == len(f.calls) == 30 and screened
    assert all(e.quaternion[1] > 0 and e.value == half_blocked(e.quaternion) for e in screened)
    assert all(q[1] <= 0 for q in f.calls)  # f never sees a screened rotation
    assert sorted(e.iteration for e in result.history) == list(range(1, len(result.history) + 1))
    assert seen == result.history
    everything = np.array([e.quaternion for e in result.history])
    closeness = np.abs(everything @ everything.T) - 2 * np.eye(len(everything))
    assert closeness.max() < 1 - 1e-12  # nothing screened or evaluated twice


def test_a_search_that_finds_nothing_free_stops_at_the_screen_limit():
    optimizer = create_optimizer("random", budget=4, seed=0, screen=lambda q: -2.5)
    assert optimizer.ask(2) == []
    assert optimizer.evaluations == 0 and optimizer.screened == SCREENED_PER_BUDGET * 4
    assert optimizer.screen_limit_reached and optimizer.best.value == -2.5


def test_bamsoo_batch_decisions_come_from_the_gp_before_the_batch():
    # batch 1 is the sequential algorithm; a batch of 4 decides four children on the same GP, so it differs
    sequential = maximize(Recorder(), "bamsoo", budget=60, seed=0, batch=1)
    batched = maximize(Recorder(), "bamsoo", budget=60, seed=0, batch=4)
    assert len(batched.history) == 60
    assert any(not np.array_equal(a.quaternion, b.quaternion) for a, b in zip(sequential.history, batched.history))


def test_an_abandoned_direct_search_leaves_no_thread_behind():
    import gc
    import threading

    before = threading.active_count()
    optimizer = create_optimizer("direct", budget=50, seed=0)
    for _ in range(3):
        (proposal,) = optimizer.ask()
        optimizer.tell(proposal, 0.0)
    assert threading.active_count() == before + 1
    del optimizer, proposal
    gc.collect()
    assert threading.active_count() == before


def test_confidence_width_matches_the_formula():
    assert confidence_width(10, 0.05) == pytest.approx(np.sqrt(2 * np.log(np.pi**2 * 100 / 0.3)))


@pytest.mark.parametrize("kernel", ["quaternion", "chart"])
def test_incremental_gp_equals_the_dense_posterior(kernel):
    X, T = random_quaternions(30, 1), random_quaternions(6, 2)
    y = np.sin(3 * X[:, 0]) + X[:, 3]
    gp = GaussianProcess(kernel, kappa=8.0, jitter=1e-9, capacity=30)
    for q, value in zip(X, y):
        gp.add(q, value)
    mean, std = gp.predict(T)
    A, B = gp.features(X), gp.features(T)
    if kernel == "quaternion":
        k = lambda a, b: np.exp(8.0 * ((a @ b.T) ** 2 - 1))  # noqa: E731
    else:
        k = lambda a, b: np.exp(-2.0 * ((a[:, None] - b[None]) ** 2).sum(-1))  # noqa: E731
    K = k(A, A) + 1e-9 * np.eye(30)
    scaled = (y - y.mean()) / y.std()
    expected_mean = y.mean() + y.std() * k(B, A) @ np.linalg.solve(K, scaled)
    expected_var = 1 - np.einsum("ij,ji->i", k(B, A), np.linalg.solve(K, k(A, B)))
    np.testing.assert_allclose(mean, expected_mean, atol=1e-8)
    np.testing.assert_allclose(std, y.std() * np.sqrt(np.maximum(expected_var, 0)), atol=1e-6)
    np.testing.assert_allclose(gp.predict(X[:4])[0], y[:4], atol=1e-6)  # interpolates its data


def test_quaternion_kernel_gp_is_blind_to_the_sign_of_q():
    gp = GaussianProcess("quaternion", capacity=5)
    for q in random_quaternions(5, 3):
        gp.add(q, float(q[0] ** 2))
    T = random_quaternions(4, 8)
    np.testing.assert_allclose(gp.predict(T)[0], gp.predict(-T)[0])


def test_a_kappa_grid_from_yaml_becomes_a_tuple_of_floats():
    options = create_optimizer("bamsoo", budget=5, kappa_grid=[10, 40]).options
    assert options.kappa_grid == (10.0, 40.0) and hash(options)


def test_rank_warp_models_the_normal_scores_of_the_ranks():
    from scipy.stats import norm
    X = random_quaternions(5, 4)
    values = np.array([-2.9, 3.51, -2.0, 3.62, 3.55])  # two bands; the second spans 0.11 of a range of 6.5
    gp = GaussianProcess("quaternion", kappa=40.0, capacity=5, warp="rank")
    for q, value in zip(X, values):
        gp.add(q, value)
    scores = norm.ppf((np.argsort(np.argsort(values)) + 0.5) / 5)
    np.testing.assert_allclose(gp.predict(X)[0], scores, atol=1e-6)  # it interpolates the scores
    # inside the upper band the grasps are as far apart as the bands are
    assert scores[3] - scores[1] > scores[2] - scores[0]
    for value, score in zip(values, scores):
        assert gp.model_value(value) == pytest.approx(score)
        assert gp.real_value(score) == pytest.approx(value)
    # beyond the observed values the map goes on increasing, and back again
    for value in (-10.0, 3.58, 9.0):
        assert gp.real_value(gp.model_value(value)) == pytest.approx(value)
    assert gp.model_value(-10.0) < scores.min() and gp.model_value(9.0) > scores.max()


def test_rank_warp_gives_tied_values_one_score():
    gp = GaussianProcess("quaternion", capacity=4, warp="rank")
    for q, value in zip(random_quaternions(4, 5), [1.0, 2.0, 2.0, 3.0]):
        gp.add(q, value)
    assert gp.model_value(2.0) == pytest.approx(0.0)  # mean rank 2.5 of 4: the median's normal score


@settings(max_examples=200, deadline=None)
@given(st.lists(st.integers(-3, 3), min_size=1, max_size=40))
def test_average_ranks_are_scipys_ranks_with_ties_averaged(sample):
    from scipy.stats import rankdata
    values = np.asarray(sample, dtype=float)
    _, inverse, counts = np.unique(values, return_inverse=True, return_counts=True)
    np.testing.assert_array_equal(average_ranks(counts)[inverse], rankdata(values))


def _bumps(kappa: float, count: int, seed: int):
    """A sum of `count` bumps of `kappa` at random rotations, for stacks of quaternions."""
    centres = random_quaternions(count, seed)
    return lambda X: np.exp(kappa * (np.square(X @ centres.T) - 1.0)).sum(axis=1)


def _local_field(kappa: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """200 rotations within 20 degrees of one rotation, and there a random sum of 60 bumps of `kappa`."""
    rng = np.random.default_rng(seed)
    centre = random_quaternions(1, seed)[0]

    def cloud(count: int, degrees: float) -> np.ndarray:
        return quat_multiply(centre[None], rotation_vector_quaternions(rng.uniform(-1, 1, (count, 3)) * np.deg2rad(degrees)))

    bumps, X = cloud(60, 25.0), cloud(200, 20.0)
    return X, np.exp(kappa * (np.square(X @ bumps.T) - 1.0)) @ rng.normal(size=60)


def test_the_marginal_likelihood_follows_the_length_of_the_function():
    chosen = []
    for true_kappa in (10.0, 40.0, 160.0, 640.0):
        X, y = _local_field(true_kappa, 6)
        gp = GaussianProcess("quaternion", kappa=10.0, capacity=200, kappa_grid=(10.0, 40.0, 160.0, 640.0))
        for q, value in zip(X, y):
            gp.add(q, value)
        scores = gp.log_marginal_likelihoods()
        assert gp.select_kappa() == max(scores, key=scores.get) == gp.kappa
        chosen.append(gp.kappa)
    # the widest and the narrowest are recognised; in between the choice shortens as the function does
    assert chosen[0] == 10.0 and chosen[-1] == 640.0 and chosen == sorted(chosen) and chosen[2] > 10.0


def test_a_selected_kappa_predicts_as_a_gp_built_with_it():
    X, T = random_quaternions(60, 8), random_quaternions(5, 9)
    y = _bumps(160.0, 20, 10)(X)
    selecting = GaussianProcess("quaternion", kappa=10.0, capacity=8, kappa_grid=(160.0, 40.0))
    fixed = GaussianProcess("quaternion", kappa=160.0, capacity=8)
    for q, value in zip(X, y):
        selecting.add(q, value)
        fixed.add(q, value)
    assert selecting.select_kappa() == 160.0
    for a, b in zip(selecting.predict(T), fixed.predict(T)):
        np.testing.assert_allclose(a, b, atol=1e-12)


def test_bamsoo_rechooses_the_length_on_a_narrow_function():
    f = _bumps(640.0, 30, 11)
    seen: list[float] = []
    original = GaussianProcess.select_kappa

    def spy(self):
        seen.append(original(self))
        return seen[-1]

    mp = pytest.MonkeyPatch()
    mp.setattr(GaussianProcess, "select_kappa", spy)
    try:
        maximize(lambda q: float(f(q[None])[0]), "bamsoo", budget=100, seed=0,
                 kappa_grid=(10.0, 40.0, 160.0, 640.0), refit_every=20)
    finally:
        mp.undo()
    # every 20 points of the GP (all 100 values, the root's included), away from the default 26 degrees
    assert len(seen) == 5 and seen[-1] > 10.0


def test_a_trust_region_grows_shrinks_and_restarts_away_from_spent_centres():
    from quatgrasp.optim import local
    regions = local.TrustRegions(8.0, seed=0)
    far, centre = random_quaternions(2, 12)
    regions.observe(far, 1.0)
    regions.observe(centre, 2.0)  # outside the region around `far`: no move
    assert regions.centre is far
    regions.observe(quat_multiply(far, rotation_vector_quaternions(np.array([0.05, 0.0, 0.0]))), 1.5)  # inside: moves
    assert regions.best == 1.5
    for _ in range(local.SUCCESSES):
        regions.told(2.0, improved=True)
    assert regions.length == pytest.approx(2 * np.deg2rad(8.0))
    for _ in range(local.FAILURES):
        regions.told(0.0, improved=False)
    assert regions.length == pytest.approx(np.deg2rad(8.0))
    spent = regions.centre
    while not regions.spent:
        regions.told(0.0, improved=False)
    assert regions.spent == [spent] and regions.length == pytest.approx(np.deg2rad(8.0))
    assert regions.centre is centre and regions.best == 2.0  # the best value seen, far from the spent centre
    samples = regions.candidates()
    assert samples.shape == (local.CANDIDATES, 4) and np.all(rotation_angle(samples, centre) <= np.deg2rad(8.0) + 1e-12)


def test_random_rotations_are_interleaved_with_the_tree_and_spread_over_so3():
    result = maximize(Recorder(), "bamsoo", budget=120, seed=2, explore_every=3)
    random_steps = np.array([e.quaternion for e in result.history if e.cell is None])
    assert 27 <= len(random_steps) <= 30  # one after every three tree evaluations (the root comes first)
    again = maximize(Recorder(), "bamsoo", budget=120, seed=2, explore_every=3)
    np.testing.assert_array_equal([e.quaternion for e in result.history], [e.quaternion for e in again.history])
    # uniform on S^3 (so on SO(3)): the mean of |w| is 4 / (3 pi) = 0.424; 28 draws are within 0.1 of it
    assert abs(np.abs(random_steps[:, 0]).mean() - 4 / (3 * np.pi)) < 0.1


def test_local_steps_are_interleaved_with_the_tree_and_batch_like_it():
    f = Recorder()
    result = maximize(f, "bamsoo", budget=90, seed=1, local_every=2, kappa_grid=(10.0, 160.0))
    local_steps = [e for e in result.history if e.cell is None]
    assert 25 <= len(local_steps) <= 30  # one after every two tree evaluations (the root comes first)
    batched = [maximize(Recorder(), "bamsoo", budget=90, seed=1, batch=4, local_every=2) for _ in range(2)]
    quaternions = [np.array([e.quaternion for e in r.history]) for r in batched]
    np.testing.assert_array_equal(*quaternions)
    assert len(quaternions[0]) == 90 and (np.abs(quaternions[0] @ quaternions[0].T) - 2 * np.eye(90)).max() < 1 - 1e-12


def test_direct_spends_its_budget_however_many_free_values_it_is_told():
    """DIRECT counts every value it is told; the screened and the guide's values must not end it before its
    budget of real evaluations is spent (scipy's cap of 20 x budget + 100 values stopped this one at 26)."""
    from quatgrasp.optim import Guide, GuideSettings

    screen = lambda q: -1.0 if abs(q[1]) > 0.1 else None  # noqa: E731
    guide = Guide(lambda q: 0.0, GuideSettings(accept_above=1.0, patience=19))  # never accepts: 1 real in 20
    result = maximize(lambda q: float(q[0] ** 2), method="direct", budget=30, seed=0, screen=screen, guide=guide)
    assert result.nfev == 30 and result.nscreened < 20 * 30  # the budget ended it, not the screen's limit
    assert result.nfev + result.nscreened + result.nguided > 20 * 30 + 100

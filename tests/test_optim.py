"""maximize(): the contract every method keeps (budget, no repeats, callback, determinism, seeds, errors)."""

import numpy as np
import pytest

from quatgrasp.errors import InputError
from quatgrasp.geometry.s3 import canonicalize, quat_multiply, random_quaternions, rotation_angle
from quatgrasp.optim import METHODS, default_options, maximize
from quatgrasp.optim.bamsoo import confidence_width
from quatgrasp.optim.gp import GaussianProcess
from quatgrasp.optim.objective import seed_rotation

CENTRES = random_quaternions(3, 42)
KAPPAS, HEIGHTS = np.array([10.0, 5.0, 20.0]), np.array([1.0, 0.8, 0.9])

CONFIGURATIONS = [
    ("bamsoo", {}),
    ("bamsoo", {"domain": "s3", "split": "octree", "kernel": "chart"}),
    ("bamsoo", {"domain": "s3", "split": "longest"}),
    ("bamsoo", {"split": "octree", "h_max": 2}),
    ("soo", {}),
    ("soo", {"domain": "s3", "split": "octree"}),
    ("random", {}),
    ("direct", {}),
    ("direct", {"domain": "s3"}),
]


class Recorder:
    """A bump-sum objective that remembers every rotation it was called with."""

    def __init__(self) -> None:
        self.calls: list[np.ndarray] = []

    def __call__(self, q: np.ndarray) -> float:
        assert q.shape == (4,) and abs(np.linalg.norm(q) - 1.0) < 1e-12
        self.calls.append(q.copy())
        return float(HEIGHTS @ np.exp(KAPPAS * (np.square(CENTRES @ q) - 1.0)))


@pytest.mark.parametrize("method, options", CONFIGURATIONS)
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
    assert result.best_value == max(e.value for e in result.history)
    assert f(result.best_quaternion) == result.best_value
    assert result.method == method and set(options.items()) <= set(result.options.items())


@pytest.mark.parametrize("method, options", CONFIGURATIONS[:3] + CONFIGURATIONS[4:])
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


def test_options_and_methods_are_checked():
    with pytest.raises(InputError, match="method.*'simplex'"):
        maximize(Recorder(), "simplex")
    with pytest.raises(InputError, match="'kernal'"):
        maximize(Recorder(), "bamsoo", kernal="chart")
    with pytest.raises(InputError, match="kernel"):
        maximize(Recorder(), "bamsoo", budget=5, kernel="matern")
    with pytest.raises(InputError, match="eta"):
        maximize(Recorder(), "bamsoo", budget=5, eta=1.5)
    with pytest.raises(InputError, match="kappa"):
        maximize(Recorder(), "bamsoo", budget=5, kappa="wide")
    with pytest.raises(InputError, match="h_max"):
        maximize(Recorder(), "soo", budget=5, h_max="log")
    with pytest.raises(InputError, match="budget"):
        maximize(Recorder(), "random", budget=0)
    with pytest.raises(InputError, match="objective"):
        maximize(lambda q: float("nan"), "soo", budget=5)
    assert set(METHODS) == {"bamsoo", "soo", "random", "direct"}
    assert default_options("bamsoo")["kernel"] == "quaternion" and default_options("bamsoo")["domain"] == "so3"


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

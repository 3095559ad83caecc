"""Robustness under perturbation: known grasps, determinism, the model restored, config, log, summary, report."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from test_sim import PALM_DOWN, UPRIGHT, box_object

from quatgrasp.analysis.robustness import (perturbation_trials, perturbed_geoms, rotation_vector_quaternions,
                                           uniform_ball)
from quatgrasp.errors import InputError
from quatgrasp.geometry.s3 import rotation_angle
from quatgrasp.sim import GraspSimulator, load_gripper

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
    summary = square_study.summary()
    assert summary["success_rate"] == square_study.success_rate
    assert sum(summary["status_counts"].values()) == 12
    assert summary["epsilon_q10"] <= summary["epsilon_median"] <= summary["epsilon_q90"]


def test_an_orientation_in_collision_never_succeeds(sdh_box):
    study = perturbation_trials(sdh_box, (0.0, 0.0, 0.06), UPRIGHT, trials=6)
    assert study.success_rate == 0.0 and study.status_counts == {"collision_initially": 6}


def test_a_grasp_that_closes_on_air_never_succeeds(sdh_box):
    study = perturbation_trials(sdh_box, (0.0, 0.0, 0.16), PALM_DOWN, trials=4)
    assert study.success_rate == 0.0 and study.status_counts == {"object_missed": 4}


def test_same_seed_same_study_other_seed_other_perturbations(sdh_box, square_study):
    again = perturbation_trials(sdh_box, *SQUARE, trials=12, seed=3)
    assert again.to_dict() == square_study.to_dict()
    other = perturbation_trials(sdh_box, *SQUARE, trials=2, seed=4)
    assert not np.allclose(other.position_offsets, square_study.position_offsets[:2])


def test_perturbations_stay_within_their_limits_and_vary(square_study):
    offsets, rotations = square_study.position_offsets, square_study.rotation_vectors
    assert np.all(np.linalg.norm(offsets, axis=1) <= 0.005 + 1e-15)
    assert np.all(np.linalg.norm(rotations, axis=1) <= np.deg2rad(5.0) + 1e-15)
    assert np.all((square_study.friction_factors >= 0.7) & (square_study.friction_factors <= 1.3))
    assert np.ptp(square_study.friction_factors) > 0.1 and np.ptp(offsets) > 0.002


def test_the_model_is_restored_bit_for_bit(sdh_box):
    before = sdh_box.evaluate(*SQUARE).to_dict()
    friction = sdh_box.model.geom_friction.copy()
    perturbation_trials(sdh_box, *SQUARE, trials=3, seed=1)
    assert np.array_equal(sdh_box.model.geom_friction, friction)
    after = sdh_box.evaluate(*SQUARE).to_dict()
    before.pop("wall_time_s"), after.pop("wall_time_s"), before.pop("timings"), after.pop("timings")
    assert json.dumps(before) == json.dumps(after)


def test_friction_perturbation_reaches_the_contacts(sdh_box):
    """Zero pose noise: only friction changes, and the logged contact mu follows the factor."""
    nominal_mu = {round(c.mu, 9) for c in sdh_box.evaluate(*SQUARE).contacts}
    study = perturbation_trials(sdh_box, *SQUARE, trials=1, position_noise=0.0, angle_noise_deg=0.0, seed=2)
    sdh_box.model.geom_friction[perturbed_geoms(sdh_box.model)] *= study.friction_factors[0]
    try:
        scaled_mu = {round(c.mu, 9) for c in sdh_box.evaluate(*SQUARE).contacts}
    finally:
        sdh_box.model.geom_friction[perturbed_geoms(sdh_box.model)] /= study.friction_factors[0]
    assert {round(mu * study.friction_factors[0], 6) for mu in nominal_mu} == {round(mu, 6) for mu in scaled_mu}
    assert len(perturbed_geoms(sdh_box.model)) > 1


def test_no_trials_is_an_empty_study(sdh_box):
    study = perturbation_trials(sdh_box, *SQUARE, trials=0)
    assert np.isnan(study.success_rate) and study.summary()["success_rate"] is None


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

"""The kinematic grasp model: known answers (a pinch on a thin wall, a miss), GraspIt!'s stopping rule, that
it leaves the simulator untouched, its lift check, and (slow) that its top band finds rim grasps on the
bundled objects."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from test_sim import PALM_DOWN, box_object

from quatgrasp.sim import GraspSimulator, SimSettings, load_gripper
import quatgrasp
from quatgrasp.quality import cone_distance, grasp_wrenches
from quatgrasp.sim.kinematic import (ALIGNMENT_WEIGHT_M, LIFT_SHORTFALL, LIFT_TORQUE_NM, PINCH_SCORE, REACH_M,
                                     WEAK_SCORE, KinematicModel)
from tests.record_helpers import logged


@pytest.fixture(scope="module")
def wall() -> GraspSimulator:
    """The SDH over a 3 mm wall, 60 mm long and 80 mm high: fingers 2 and 3 close across its thickness."""
    return GraspSimulator(box_object(extents=(0.06, 0.003, 0.08), mass=0.1), load_gripper("sdh", "par"),
                          SimSettings(rim_radius=0.04))


@pytest.fixture(scope="module")
def model(wall) -> KinematicModel:
    return wall.kinematic_model()


def test_a_pinch_on_a_thin_wall_is_the_top_band(model):
    """TCP at the wall's top edge, palm down: both fingers touch either face of the wall, near the TCP."""
    grasp = model.evaluate((0.0, 0.0, 0.075), PALM_DOWN)
    assert grasp.band == "pinch" and grasp.fingers == 2 and grasp.rim_local
    assert PINCH_SCORE <= grasp.score < PINCH_SCORE + 1.0 and np.isfinite(grasp.epsilon)
    points, normals = grasp.contacts[0], grasp.contacts[1]
    assert {np.sign(p[1]) for p in points} == {-1.0, 1.0}  # a contact on each face of the wall
    assert all(abs(p[1]) <= 0.0015 + 0.002 for p in points)  # on the faces, within the touch tolerance
    assert all(abs(n[1]) > 0.9 for n in normals)  # across the wall
    assert grasp.rim_distance <= 0.04 and grasp.energy == 0.0


def test_a_hand_far_above_the_wall_closes_on_air(model):
    """Nothing within reach: no finger touches, the score is the (capped) energy term, below zero."""
    grasp = model.evaluate((0.0, 0.0, 0.40), PALM_DOWN)
    assert grasp.band == "reach" and grasp.fingers == 0 and not grasp.rim_local
    assert -1.0 < grasp.score < 0.0 and len(grasp.contacts[0]) == 0 and np.isnan(grasp.epsilon)
    assert grasp.energy == pytest.approx(REACH_M + ALIGNMENT_WEIGHT_M)  # every pad beyond its reach


def test_the_energy_term_points_towards_the_object(model):
    """Closing on air nearer the wall scores higher than farther from it: the pre-contact term has a slope."""
    scores = [model.evaluate((0.0, 0.0, 0.08 + lift), PALM_DOWN) for lift in (0.04, 0.05, 0.06)]
    assert all(grasp.fingers == 0 and grasp.energy < REACH_M + ALIGNMENT_WEIGHT_M for grasp in scores)
    assert scores[0].score > scores[1].score > scores[2].score


def test_a_touching_link_stops_its_joint_and_the_joints_above_it():
    """On a 40 mm box the fingers stop where they touch its faces, well short of where they close on air;
    joints that do not close (the thumb, the knuckle) stay where the free closing has them."""
    box = GraspSimulator(box_object(), load_gripper("sdh", "par"))
    grasp = box.kinematic_model().evaluate((0.0, 0.0, 0.10), PALM_DOWN)
    on_air = box.kinematic_model().evaluate((0.0, 0.0, 0.40), PALM_DOWN)
    assert grasp.band == "pinch" and grasp.fingers == 2
    for finger in ("finger2", "finger3"):
        assert grasp.finger_joints[f"{finger}_proximal"] < on_air.finger_joints[f"{finger}_proximal"] - 0.03
    for joint in ("thumb_proximal", "thumb_distal", "knuckle"):
        assert grasp.finger_joints[joint] == pytest.approx(on_air.finger_joints[joint], abs=1e-3)


def test_the_model_leaves_the_simulator_untouched(wall, model):
    """It walks a private copy of the scene: a grasp simulated after the model is the one simulated before."""
    pose = ((0.0, 0.0, 0.075), PALM_DOWN)
    before = logged(wall.evaluate(*pose), timings=False)
    model.evaluate(*pose)
    model.evaluate((0.01, 0.0, 0.07), np.array([0.2, 0.9, 0.3, 0.1]) / np.linalg.norm([0.2, 0.9, 0.3, 0.1]))
    assert logged(wall.evaluate(*pose), timings=False) == before


def test_the_model_is_deterministic_and_pure(model):
    q = np.array([0.3, 0.8, -0.2, 0.4]) / np.linalg.norm([0.3, 0.8, -0.2, 0.4])
    first = model.evaluate((0.0, 0.0, 0.07), q)
    model.evaluate((0.0, 0.0, 0.075), PALM_DOWN)
    again = model.evaluate((0.0, 0.0, 0.07), q)
    assert (first.score, first.band, first.finger_joints) == (again.score, again.band, again.finger_joints)


def test_the_weights_torque_about_a_rim_point_and_no_check_below_it(wall):
    """The 100 g wall's weight has no torque about a point above its centre of mass and m g d at a point d
    along it; below LIFT_TORQUE_NM the lift check is not made, and the answer is the plain model's."""
    lifting = wall.kinematic_model(lift=True)
    assert lifting.weight_torque((0.0, 0.0, 0.075)) == pytest.approx(0.0, abs=1e-12)
    assert lifting.weight_torque((0.02, 0.0, 0.075)) == pytest.approx(0.1 * 9.81 * 0.02, rel=1e-6)
    assert lifting.weight_torque((0.02, 0.0, 0.075)) < LIFT_TORQUE_NM
    plain = wall.kinematic_model().evaluate((0.0, 0.0, 0.075), PALM_DOWN)
    lifted = lifting.evaluate((0.0, 0.0, 0.075), PALM_DOWN)
    assert lifted.band == "pinch" and np.isnan(lifted.lift_shortfall) and np.isnan(plain.lift_shortfall)
    assert (lifted.score, lifted.epsilon) == (plain.score, plain.epsilon)


def test_the_lift_check_demotes_a_pans_weak_pinches_and_changes_nothing_else():
    """On a pan's rim (pan_medium, rim point 3, where the weight's torque is above LIFT_TORQUE_NM), free
    orientations drawn at random: where the plain model answers a pinch, the lift check keeps it when the weight's upward force is within LIFT_SHORTFALL of the
    contacts' cone, and scores it weak (2.5 + (1 - shortfall) / 2) otherwise; every other answer is the plain
    model's. The shortfall is the cone distance of the pinch's own wrenches; both kinds occur."""
    problem = quatgrasp.grasp_problem("configs/pan_medium.yaml", rim=3)
    simulator = problem.simulator
    plain, lifted = simulator.kinematic_model(), simulator.kinematic_model(lift=True)
    assert lifted.weight_torque(problem.rim_point) > LIFT_TORQUE_NM
    rest = np.empty(9)
    mujoco.mju_quat2Mat(rest, simulator._object_rest[3:7])
    up = np.concatenate([rest.reshape(3, 3).T @ [0.0, 0.0, 1.0], np.zeros(3)])
    rotations = np.random.default_rng(5).normal(size=(3000, 4))
    kinds = set()
    for q in rotations / np.linalg.norm(rotations, axis=1, keepdims=True):
        if problem.precheck(q) is not None:
            continue
        before, after = plain.evaluate(problem.rim_point, q), lifted.evaluate(problem.rim_point, q)
        if before.band != "pinch":
            assert (after.band, after.score) == (before.band, before.score) and np.isnan(after.lift_shortfall)
            continue
        points, normals, mu, torsion = after.contacts
        settings = simulator.settings
        wrenches = grasp_wrenches(points, normals, mu, simulator._center, simulator._torque_scale,
                                  settings.cone_edges, torsion)
        assert after.lift_shortfall == pytest.approx(cone_distance(wrenches, up), abs=1e-9)
        if after.lift_shortfall <= LIFT_SHORTFALL:
            assert (after.band, after.score) == ("pinch", before.score)
        else:
            assert after.band == "weak"
            assert after.score == pytest.approx(WEAK_SCORE + 0.5 * (1.0 - after.lift_shortfall))
            assert WEAK_SCORE <= after.score < PINCH_SCORE
        kinds.add(after.band)
    assert kinds == {"pinch", "weak"}


@pytest.mark.slow
@pytest.mark.parametrize(("config", "overrides", "checked"), [
    ("configs/goblet_tall.yaml", [], 0), ("configs/dev/mug_slim.yaml", [], 0), ("configs/pan_medium.yaml", [], 5),
    ("configs/dev/pan_deep.yaml", [], 5), ("configs/goblet_balloon.yaml", ["rim_points.seed=4"], 0),
    ("configs/goblet_coupe.yaml", ["rim_points.seed=4"], 0), ("configs/mug.yaml", ["rim_points.seed=4"], 0),
    ("configs/bowl.yaml", ["rim_points.seed=4"], 0), ("configs/pan_small.yaml", ["rim_points.seed=4"], 3),
    ("configs/pan_large.yaml", ["rim_points.seed=4"], 5)])
def test_the_lift_check_applies_to_the_pans_only(config, overrides, checked):
    """The docs and fourth_lift.yaml say where the lift check is made: at the rim points (the development
    objects' own, the fourth test split's) whose weight torque reaches LIFT_TORQUE_NM, which are the pans'."""
    simulator, torques = None, []
    for rim in range(5):
        problem = quatgrasp.grasp_problem(config, rim=rim, overrides=overrides, simulator=simulator)
        simulator = problem.simulator
        torques.append(simulator.kinematic_model(lift=True).weight_torque(problem.rim_point))
    assert sum(torque >= LIFT_TORQUE_NM for torque in torques) == checked, torques


@pytest.mark.slow
@pytest.mark.parametrize("name", ["goblet_tall", "pan_medium", "mug"])
def test_its_top_band_holds_rim_grasps_at_four_times_the_base_rate(name):
    """On a bundled object's own rim points, uniformly drawn free orientations: the share of rim grasps
    among those the model puts in its top 5 % is at least 4x their share among all of them
    (`quatgrasp bench --kinematic` measures the same)."""
    from quatgrasp.bench.kinematic import measure_object

    row = measure_object(name)
    assert row["rim_grasps"] >= 10, f"{name}: too few rim grasps ({row['rim_grasps']}) to measure a rate"
    assert row["top_ratio"] >= 4.0, f"{name}: top 5 % {row['top_rate']:.3f} against {row['base_rate']:.3f}"
    assert row["auc"] > 0.6 and row["cost_ratio"] < 0.2  # loose: the figures themselves go in the docs


def test_the_kinematic_bench_ranks_and_times_the_model(tmp_path):
    """`quatgrasp bench --kinematic` on a few draws: its JSON holds the figures of every object asked for,
    and an unknown object is an input error naming it."""
    import json

    from typer.testing import CliRunner

    from quatgrasp.bench.kinematic import auc
    from quatgrasp.cli import app

    assert auc(np.array([1.0, 2.0, 3.0]), np.array([False, False, True])) == 1.0
    assert auc(np.array([1.0, 1.0]), np.array([True, False])) == 0.5 and np.isnan(auc(np.ones(2), np.ones(2, bool)))
    result = CliRunner().invoke(app, ["bench", "--kinematic", "--objects", "goblet_tall", "--draws", "12",
                                      "--out", str(tmp_path)])
    assert result.exit_code == 0, result.output
    (row,) = json.loads((tmp_path / "kinematic.json").read_text())["objects"]
    assert row["object"] == "goblet_tall" and 0 < row["free_orientations"] <= 5 * 12
    assert 0.0 < row["cost_ratio"] < 1.0 and row["model_ms"] > 0
    assert 0.0 <= row["lift_pinch_share"] <= row["pinch_share"]  # the lift check only ever demotes a pinch
    assert "with the lift check: pinch band" in result.output
    bad = CliRunner().invoke(app, ["bench", "--kinematic", "--objects", "teapot", "--out", str(tmp_path)])
    assert bad.exit_code == 2 and "--objects: not bundled: teapot" in bad.output

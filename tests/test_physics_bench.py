"""`quatgrasp bench --physics`: the comparison of simulation settings against the defaults."""

from __future__ import annotations

import json
from pathlib import Path

import mujoco
import numpy as np
import pytest
import trimesh

from quatgrasp.bench.physics import (CANDIDATES, Candidate, Outcome, build_probed, compare, measure_object,
                                     select_candidates)
from quatgrasp.errors import InputError
from quatgrasp.objects import GraspObject
from quatgrasp.sim import GraspSimulator, SimSettings, load_gripper
from tests.sweep_helpers import invoke

PALM_DOWN = np.array([0.0, 1.0, 0.0, 0.0])  # the SDH's fingers close along world y on the box's top
TILTED = np.array([0.2, 0.98, 0.0, 0.0])
RIM = np.array([0.0, 0.0, 0.10])


def _box() -> GraspObject:
    mesh = trimesh.creation.box(extents=(0.04, 0.04, 0.12))
    mesh.apply_translation([0.0, 0.0, 0.06])
    com, mass = np.asarray(mesh.center_mass), 0.2
    return GraspObject(name="box", path=Path("box"), mesh=mesh, parts=[mesh], mass=mass, friction=0.8,
                       center_of_mass=com, inertia=mesh.moment_inertia * (mass / mesh.mass),
                       table_z=0.0)


@pytest.fixture(scope="module")
def box_and_hand():
    return _box(), load_gripper("sdh", "par")


def _outcome(status: str, epsilon: float = 0.0, slip: float = 0.0, steps: int = 100) -> Outcome:
    return Outcome(status=status, epsilon=epsilon, slip=slip, penetration=0.0, steps=steps, cpu_s=0.01)


def test_compare_counts_flips_and_scores_epsilon_only_where_both_score():
    base = [_outcome("success", 0.10, 0.002), _outcome("object_dropped", -0.05), _outcome("object_missed")]
    other = [_outcome("success", 0.13, 0.003, steps=50), _outcome("object_missed"), _outcome("object_missed")]
    row = compare(base, other)
    assert row["unchanged"] == pytest.approx(2 / 3)
    assert row["flips"] == {"object_dropped->object_missed": 1}
    assert row["scored_both"] == 1 and row["epsilon_max_abs"] == pytest.approx(0.03)
    assert row["slip_change_max_mm"] == pytest.approx(1.0)
    assert row["steps_ratio"] == pytest.approx(250 / 300)
    with pytest.raises(ValueError):
        compare(base, other[:2])


def test_the_probe_counts_steps_without_changing_the_physics(box_and_hand):
    obj, gripper = box_and_hand
    plain = GraspSimulator(obj, gripper).evaluate(RIM, PALM_DOWN)
    sim, probe = build_probed(obj, gripper, SimSettings())
    probed = sim.evaluate(RIM, PALM_DOWN)
    assert plain.status == probed.status == "success"
    assert (plain.epsilon, plain.slip, plain.steps) == (probed.epsilon, probed.slip, probed.steps)
    # every simulated step goes through the probe: all of them but the replayed free close
    assert probe.steps == probed.steps - probed.replayed_steps > 0
    assert 0.0 < probe.deepest < 0.003  # hard contacts: well under a millimetre or two into the box


def test_identical_settings_change_nothing_and_a_real_change_is_detected(box_and_hand):
    obj, gripper = box_and_hand
    same = Candidate("same", "the defaults again")
    stiff = Candidate("strict_slip", "any slip at all counts", sim={"slip_threshold": 1e-9})
    outcomes = measure_object(obj, gripper, SimSettings(), RIM[None, :], [same, stiff], orientations=2,
                              quaternions=np.array([PALM_DOWN, TILTED]))
    assert len(outcomes["baseline"]) == 2 and outcomes["baseline"][0].status == "success"
    identical = compare(outcomes["baseline"], outcomes["same"])
    assert identical["unchanged"] == 1.0 and identical["epsilon_max_abs"] == 0.0
    assert identical["steps_ratio"] == 1.0
    changed = compare(outcomes["baseline"], outcomes["strict_slip"])
    assert changed["unchanged"] < 1.0 and changed["flips"].get("success->object_slipped", 0) >= 1


def test_model_edits_reach_the_compiled_scene_and_only_it(box_and_hand):
    obj, gripper = box_and_hand

    def pad_condims(sim: GraspSimulator) -> set[int]:
        return {int(sim.model.geom_condim[g]) for g in sim.index.hand_collision_geoms
                if sim.model.geom(g).name.endswith("_pad")}

    edited, _ = build_probed(obj, gripper, SimSettings(), CANDIDATES["pads_condim4"].model)
    assert pad_condims(edited) == {4}
    assert pad_condims(GraspSimulator(obj, gripper)) != {4}  # the edit does not leak into later scenes


@pytest.mark.parametrize("name, solver", [("solver_cg", mujoco.mjtSolver.mjSOL_CG),
                                          ("solver_pgs", mujoco.mjtSolver.mjSOL_PGS)])
def test_solver_edits_switch_the_solver_and_converge_on_a_clear_grasp(box_and_hand, name, solver):
    """Another solver of the same convex problem: a clear grasp stays a success with the same epsilon and
    slip up to the solver's tolerance, which it would not if the iterations were too few to converge."""
    obj, gripper = box_and_hand
    sim, probe = build_probed(obj, gripper, SimSettings(), CANDIDATES[name].model)
    assert sim.model.opt.solver == solver and sim.model.opt.iterations == 1000
    assert GraspSimulator(obj, gripper).model.opt.solver == mujoco.mjtSolver.mjSOL_NEWTON
    plain = GraspSimulator(obj, gripper).evaluate(RIM, PALM_DOWN)
    other = sim.evaluate(RIM, PALM_DOWN)
    assert plain.status == other.status == "success"
    # well inside the 1 micrometre shift's median epsilon change (2e-6, docs/physics.md)
    assert other.epsilon == pytest.approx(plain.epsilon, abs=1e-6)
    assert other.slip == pytest.approx(plain.slip, abs=1e-6)


def test_candidate_selection_and_unknown_names():
    noise = select_candidates("noise")
    assert noise and all(c.noise for c in noise)
    assert [c.name for c in select_candidates("lift_5cm,lift_5cm")] == ["lift_5cm"]
    with pytest.raises(InputError, match="unknown candidate 'nope'"):
        select_candidates("nope")
    with pytest.raises(InputError, match="unknown model edit"):
        Candidate("bad", "no such edit", model=("wobble",))


def test_physics_command_writes_its_table_and_refuses_unknown_names(tmp_path: Path):
    result = invoke("bench", "--physics", "shift_1e-12", "--objects", "goblet_tall", "--orientations", "1",
                    "--out", tmp_path)
    assert result.exit_code == 0, result.output
    saved = json.loads((tmp_path / "physics.json").read_text())
    assert set(saved["all"]) == {"baseline", "shift_1e-12"}
    assert saved["all"]["baseline"]["unchanged"] == 1.0
    bad = invoke("bench", "--physics", "wobble", "--out", tmp_path / "x")
    assert bad.exit_code == 2 and "error: --physics: unknown candidate 'wobble'" in bad.output
    bad = invoke("bench", "--physics", "noise", "--objects", "teapot", "--out", tmp_path / "x")
    assert bad.exit_code == 2 and "teapot" in bad.output and not (tmp_path / "x").exists()


@pytest.mark.parametrize("preset, expected", [(None, "1"), ("3", "3")])
def test_the_command_line_runs_one_blas_thread_unless_told_otherwise(preset, expected):
    """Set before numpy loads, so the process and every worker it spawns inherit it; a user's value wins."""
    import os
    import subprocess
    import sys

    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    if preset is not None:
        env["OPENBLAS_NUM_THREADS"] = preset
    probe = "import os, quatgrasp.cli; print(os.environ['OPENBLAS_NUM_THREADS'])"
    out = subprocess.run([sys.executable, "-c", probe], env=env, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == expected

"""The simulator on the bundled objects: random search finds force-closure grasps at rim points."""

from __future__ import annotations

import numpy as np
import pytest

from quatgrasp.objects import bundled_names, bundled_object, load_object, sample_rim_points
from quatgrasp.sim import GraspSimulator, load_gripper


def first_success(sim: GraspSimulator, point: np.ndarray, budget: int, seed: int):
    """Uniform random orientations until one succeeds with epsilon > 0 (None within the budget)."""
    rng = np.random.default_rng(seed)
    for _ in range(budget):
        q = rng.standard_normal(4)
        result = sim.evaluate(point, q / np.linalg.norm(q))
        if result.status == "success" and result.epsilon > 0:
            return result
    return None


def test_random_search_grasps_a_goblet_lip():
    obj = load_object(bundled_object("goblet_tall"))
    sim = GraspSimulator(obj, load_gripper("sdh", "par"))
    point = sample_rim_points(obj, 1, seed=0)[0]
    result = first_success(sim, point, budget=300, seed=0)
    assert result is not None
    assert result.objective > 2.0 and len(result.contacts) >= 2


# A physical limit, measured and documented in docs/pans.md: with the SDH's PAR preset a pan's weight
# twists a two-pad pinch 20-30x harder than a goblet's, most orientations hit the table, and successful
# orientations are 0.02-3 % of SO(3) at a pan's lip. With soft-finger scoring (the pads' torsion counted,
# as MuJoCo's condim-6 pads hold it) 300 random draws find epsilon > 0 at 1 / 2 / 5 of 5 points
# (pan_large / pan_medium / pan_small): pan_small passes, the two larger pans do not. Strict: a pan
# that passes is news.
PAN_LIMIT = pytest.mark.xfail(
    strict=True,
    reason="physical limit: random search finds epsilon > 0 at 1 / 2 of 5 pan points (large / medium) "
           "within 300 orientations; see docs/pans.md",
)
LIMITED_PANS = ("pan_large", "pan_medium")


@pytest.mark.slow
@pytest.mark.parametrize("name", [pytest.param(n, marks=PAN_LIMIT) if n in LIMITED_PANS else n
                                  for n in bundled_names() if n.startswith(("goblet", "pan"))])
def test_random_search_grasps_four_of_five_rim_points(name):
    """Within 300 random orientations, success with epsilon > 0 on at least 4 of 5 rim points.

    Rim points from the lip and the sharp edges, so stems and handles are among them (paper, Figure 2).
    """
    obj = load_object(bundled_object(name))
    sim = GraspSimulator(obj, load_gripper("sdh", "par"))
    points = sample_rim_points(obj, 5, seed=0, kinds=("lip", "edges"))
    found = [first_success(sim, p, budget=300, seed=i) is not None for i, p in enumerate(points)]
    assert sum(found) >= 4, f"{name}: successes at {found}"


# The search criterion of the study (docs/study.md), with the project's default search (the kinematic guide
# on): per test-split object, at least 4 of its 5 rim points (all, when fewer have one) where the best-known
# search found a rim grasp with epsilon > 0 get one in the median of seeds 3-5, at the first split's rim
# points (robustness off: it does not change the search). The mug, 3 of 5 for the unguided search of results
# version 2, passes with the guide. The pans are left out: a guided BaMSOO search of a pan at budget 300
# costs about 40 s of CPU per rim point (docs/performance.md, "The guided search on the pans"), so theirs
# would double the slow suite; the study judges them (docs/study.md).
STUDY_OBJECTS = ("bowl", "goblet_balloon", "goblet_coupe", "mug")


@pytest.mark.slow
@pytest.mark.parametrize("name", STUDY_OBJECTS)
def test_the_default_search_grasps_four_of_five_rim_points(name, tmp_path):
    """`quatgrasp sweep` of the object's config at the study's rim points and seeds, judged by the study's
    own per-object criterion against the frozen yardsticks of docs/study/best_known.json."""
    import subprocess
    import sys
    from pathlib import Path

    from quatgrasp.resources import configs_dir
    from quatgrasp.study.best_known import read_best_known
    from quatgrasp.study.criteria import judgement
    from quatgrasp.study.tables import load_searches

    best_known = read_best_known(Path(__file__).resolve().parents[1] / "docs" / "study" / "best_known.json")
    sweep = tmp_path / "criterion.yaml"
    sweep.write_text(f"name: criterion\nbase: [{configs_dir() / (name + '.yaml')}]\n"
                     "matrix:\n  optimizer:\n    - {label: bamsoo, method: bamsoo}\n  optimizer.seed: [3, 4, 5]\n"
                     "set:\n  optimizer.budget: 300\n  rim_points.count: 5\n  rim_points.seed: 1\n"
                     "  gripper.preset: par\n  robustness.trials: 0\n")
    subprocess.run([sys.executable, "-m", "quatgrasp", "sweep", str(sweep), "--out", str(tmp_path), "--jobs", "2"],
                   check=True, capture_output=True)
    searches = load_searches(tmp_path / "criterion")
    assert len(searches) == 15
    [row] = judgement(searches, best_known, "bamsoo")["objects"]
    assert row["methods"]["bamsoo"] >= row["needed"], row

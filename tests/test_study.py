"""The study tooling: the SO(3) grid, the local refinement, best-known files with R*, the clustered paired
bootstrap, the criteria and the comparison files."""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from quatgrasp.analysis.robustness import perturbation_trials
from quatgrasp.errors import InputError
from quatgrasp.experiment.log import read_evaluations
from quatgrasp.geometry.s3 import canonicalize, random_quaternions, rotation_angle
from quatgrasp.records import BestKnownPoint, EvaluationRecord, Study
from quatgrasp.sim import GraspSimulator
from quatgrasp.study.best_known import (R_STAR_SEED, BestKnownTask, merge_best_known, read_best_known,
                                        rim_grasp_candidates, robust_yardstick, run_best_known_task, targets_of,
                                        tasks_of)
from quatgrasp.study.bootstrap import clustered_interval
from quatgrasp.study.comparison import write_study
from quatgrasp.study.criteria import SearchScore, criteria, object_rows, paired_rows, score_search
from quatgrasp.study.figure import best_grasps_figure
from quatgrasp.geometry.so3 import covering_radius_bound, super_fibonacci_rotations
from quatgrasp.study.grid import refine_locally
from quatgrasp.study.tables import RimSearch, best_so_far_figure, comparison_rows, load_searches, markdown_table
from quatgrasp.workers import Worker
from tests.record_helpers import scored_evaluation, trials_of
from tests.sweep_helpers import invoke, write_base_config, write_sweep


def _rotation_distances(points: np.ndarray, queries: np.ndarray, k: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """Rotation angles from each query to its k nearest points (q and -q identified), and their indices."""
    both = np.concatenate([points, -points])
    chord, index = cKDTree(both).query(queries, k=k)
    return 4.0 * np.arcsin(np.minimum(chord, 2.0) / 2.0), index % len(points)


def test_covering_radius_bound_has_known_answers():
    assert covering_radius_bound(1) == pytest.approx(np.pi)          # one ball must be all of SO(3)
    n = 100_000                                                       # small balls: r^3 / 6 = pi / n
    assert covering_radius_bound(n) == pytest.approx((6 * np.pi / n) ** (1 / 3), rel=1e-3)
    assert np.degrees(covering_radius_bound(5000)) == pytest.approx(8.92, abs=0.01)


@pytest.mark.parametrize("n", [500, 5000])
def test_grid_covers_so3_near_the_bound_without_antipodal_duplicates(n: int):
    grid = super_fibonacci_rotations(n)
    bound = covering_radius_bound(n)
    assert grid.shape == (n, 4) and np.allclose(np.linalg.norm(grid, axis=1), 1.0)
    assert np.array_equal(grid, canonicalize(grid))
    probes = random_quaternions(50_000, np.random.default_rng(3))
    covering, _ = _rotation_distances(grid, probes)
    assert covering.max() <= 1.6 * bound                             # measured 1.45x at n = 5000
    neighbours, index = _rotation_distances(grid, grid, k=3)
    # nearest other rotation: skip the point itself (and its antipode, which is the same rotation)
    other = np.where(index[:, 1] == np.arange(n), neighbours[:, 2], neighbours[:, 1])
    assert other.min() >= 0.8 * bound                                # measured 0.96x: no near-duplicates


@settings(max_examples=25, deadline=None)
@given(st.integers(min_value=2, max_value=400))
def test_every_grid_size_gives_distinct_unit_rotations(n: int):
    grid = super_fibonacci_rotations(n)
    angles = rotation_angle(grid[:, None, :], grid[None, :, :])
    np.fill_diagonal(angles, np.inf)
    assert np.allclose(np.linalg.norm(grid, axis=1), 1.0) and angles.min() > 0.3 * covering_radius_bound(n)


@settings(max_examples=30, deadline=None)
@given(st.integers(min_value=0, max_value=2**31), st.integers(min_value=0, max_value=40),
       st.integers(min_value=1, max_value=4))
def test_refinement_never_worsens_the_best_and_keeps_to_its_budget(seed: int, budget: int, starts: int):
    rng = np.random.default_rng(seed)
    target = random_quaternions(1, rng)[0]
    calls = []

    def rugged(q: np.ndarray) -> float:  # a bump at `target` plus deterministic ripples
        calls.append(q)
        return float(np.dot(q, target) ** 2 + 0.1 * np.sin(40.0 * q[1] + 17.0 * q[2]))

    points = random_quaternions(starts, rng)
    values = np.array([rugged(q) for q in points])
    calls.clear()
    before = points.copy()
    best_q, best_value, used = refine_locally(rugged, points, values, budget, 0.3, rng)
    assert np.array_equal(points, before)                            # the caller's starts are not moved
    assert used == len(calls) <= budget
    assert best_value >= values.max()
    assert best_value == pytest.approx(rugged(best_q))


def test_refinement_closes_in_on_a_smooth_maximum():
    target = canonicalize(np.array([0.3, -0.5, 0.2, 0.78]) / np.linalg.norm([0.3, -0.5, 0.2, 0.78]))
    grid = super_fibonacci_rotations(200)
    values = (grid @ target) ** 2
    start = grid[np.argmax(values)]
    best_q, _, _ = refine_locally(lambda q: float(np.dot(q, target) ** 2), start[None], values.max()[None],
                                  150, covering_radius_bound(200), np.random.default_rng(0))
    assert rotation_angle(best_q, target) < min(np.radians(0.5), rotation_angle(start, target) / 10)


def test_bad_sizes_and_files_are_clear_input_errors(tmp_path: Path):
    base = write_base_config(tmp_path / "configs")
    with pytest.raises(InputError, match="--grid"):
        tasks_of(targets_of([base]), 0, 10)
    with pytest.raises(InputError, match="no such config"):
        targets_of([tmp_path / "missing.yaml"])
    foreign = tmp_path / "foreign.json"
    foreign.write_text(json.dumps({"kind": "something else"}))
    with pytest.raises(InputError, match="foreign.json: not a best-known file"):
        read_best_known(foreign)


#: The tiny study: 2 rim points of the goblet, budget 12, BaMSOO and random search, seeds 0 and 1, a short
#: answer stage (2 candidates raced for 4 trials at most, then a study of 3 trials); best-known: a 20-rotation grid, 4 refinement
#: steps and R* from the top 3 rim grasps.
TINY_BUDGET, TINY_GRID, TINY_REFINE, TINY_ROBUST = 12, 20, 4, 3


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory) -> tuple[Path, Path]:
    """A real sweep and its best-known file (with R*), both small."""
    folder = tmp_path_factory.mktemp("study")
    base = write_base_config(folder, budget=TINY_BUDGET)
    sweep = write_sweep(folder, {"optimizer.method": ["bamsoo", "random"], "optimizer.seed": [0, 1]},
                        {"robustness.candidates": 2, "robustness.race.trials": 4})
    result = invoke("sweep", sweep, "--out", folder / "out", "--jobs", "1")
    assert result.exit_code == 0, result.output
    known = invoke("best-known", sweep, "--grid", TINY_GRID, "--refine", TINY_REFINE, "--robust", TINY_ROBUST,
                   "--jobs", "1", "--out", folder / "best_known.json")
    assert known.exit_code == 0, known.output
    assert base.is_file()
    return folder / "out" / "tiny", folder / "best_known.json"



def test_the_study_and_the_run_summaries_count_the_first_success_alike(tiny_study):
    """Both count simulated grasps, so a search whose first success comes after screened or model-answered
    iterations has the same number in comparison.md and in its run's summary.json."""
    from quatgrasp.experiment.folders import SweepFolder

    sweep_dir, _ = tiny_study
    folders = {entry.name: entry.run for entry in SweepFolder(sweep_dir).read().runs}
    behind = 0
    for search in load_searches(sweep_dir):
        counted = search.first(np.array(search.statuses) == "success")
        assert folders[search.run].read_summary().rim(search.rim_index).first_success == counted
        records, _ = folders[search.run].read_evaluations()
        iteration = min((r.iteration for r in records if r.rim_index == search.rim_index and r.status == "success"),
                        default=None)
        behind += counted is not None and iteration > counted
    assert behind, "some first success of the tiny sweep should come after iterations that were not simulated"

def test_best_known_file_has_one_entry_per_rim_point_of_the_sweep(tiny_study):
    _, best_known_path = tiny_study
    document = json.loads(best_known_path.read_text())
    assert document["grid"] == TINY_GRID and [(p["object"], p["rim_index"]) for p in document["points"]] == [
        ("tiny", 0), ("tiny", 1)]                                    # four runs share one target
    assert document["robust"] == TINY_ROBUST and document["robust_seed"] == R_STAR_SEED
    for entry in document["points"]:
        assert entry["evaluations"] == TINY_GRID + TINY_REFINE and entry["best_objective"] >= entry["grid_best_objective"]
        candidates = entry["robust_candidates"]
        assert len(candidates) <= TINY_ROBUST and all(c["objective"] >= 3 for c in candidates)
        if candidates:                                                # R* is the best of the measured ones
            assert entry["robust_local_success"] == max(c["local_success_rate"] for c in candidates)
            assert entry["robust_grasp"] in candidates
            assert entry["best_objective"] >= 3 and {c["trials"] for c in candidates} == {3}  # the runs' trials
        else:                                                         # no rim grasp among the evaluations
            assert entry["robust_local_success"] is None and entry["best_objective"] < 3
    measured = [entry for entry in document["points"] if entry["robust_grasp"]]
    assert measured, "the tiny best-known search should find a rim grasp somewhere"
    entry = measured[0]                                               # R* is reproducible from its seed alone
    config = targets_of([best_known_path.parent / "tiny.yaml"])[0]
    noise = {key: config["robustness"][key] for key in ("trials", "position_noise", "angle_noise_deg",
                                                        "friction_scale")}
    again = perturbation_trials(GraspSimulator.from_config(config), entry["rim_point"], entry["robust_grasp"]["quaternion"],
                                seed=R_STAR_SEED, **noise)
    assert again.local_success_rate == entry["robust_local_success"]


def test_best_known_task_reports_the_best_of_its_own_evaluations(tmp_path: Path):
    config = targets_of([write_base_config(tmp_path)])[0]
    task = tasks_of([config], 5, 0)[0]
    assert isinstance(task, BestKnownTask)
    entry = run_best_known_task(task, Worker())
    assert entry.evaluations == 5 and entry.best_objective == entry.grid_best_objective
    assert entry.robust_candidates is None and "robust_local_success" not in entry.to_dict()  # no R* asked for


def test_table_builder_counts_a_tiny_real_sweep(tiny_study, tmp_path: Path):
    sweep_dir, best_known_path = tiny_study
    searches = load_searches(sweep_dir)
    assert len(searches) == 8 and all(search.objectives.size == TINY_BUDGET and search.complete for search in searches)
    rows = comparison_rows(searches, read_best_known(best_known_path))
    assert [(row["object"], row["method"], row["searches"], row["seeds"], row["evaluations"]) for row in rows] == [
        ("tiny", "bamsoo", 4, 2, 4 * TINY_BUDGET), ("tiny", "random", 4, 2, 4 * TINY_BUDGET)]
    # success counts straight from the logs
    for row in rows:
        hits = 0
        for run in {search.run for search in searches if search.method == row["method"]}:
            records, _ = read_evaluations(sweep_dir / run / "evaluations.mcap")
            hits += len({r.rim_index for r in records if r.status == "success"})
        assert row["success_rate"] == pytest.approx(hits / 4)
        best_known = read_best_known(best_known_path)
        gaps = [best_known[("tiny", s.rim_index)].best_objective - s.objectives.max()
                for s in searches if s.method == row["method"]]
        assert row["median_objective_gap"] == pytest.approx(np.median(gaps))
    overall = comparison_rows(searches, read_best_known(best_known_path), group_by="all")
    assert {row["object"] for row in overall} == {"all"} and sum(row["searches"] for row in overall) == 8
    assert markdown_table(rows).count("\n") == 4
    paths = write_study(sweep_dir, best_known_path, tmp_path / "docs")
    assert [path.name for path in paths] == ["comparison.md", "comparison.json", "best_so_far.png"]
    assert paths[2].stat().st_size > 1000 and "| tiny | random | 4 |" in paths[0].read_text()


def test_best_known_file_for_other_rim_points_is_refused(tiny_study, tmp_path: Path):
    sweep_dir, best_known_path = tiny_study
    document = json.loads(best_known_path.read_text())
    document["points"][0]["rim_point"] = [9.0, 9.0, 9.0]
    moved = tmp_path / "moved.json"
    moved.write_text(json.dumps(document))
    with pytest.raises(InputError, match="tiny rim 0 is at"):
        comparison_rows(load_searches(sweep_dir), read_best_known(moved))


def test_figure_tiles_one_overview_per_object(tiny_study, tmp_path: Path):
    sweep_dir, _ = tiny_study
    out = best_grasps_figure(sweep_dir, tmp_path / "figure2.png", method="random", seed=1, renderer="matplotlib",
                             method_axis="optimizer.method")
    assert out.stat().st_size > 5000
    with pytest.raises(InputError, match="no run of method bamsoo with seed 7"):
        best_grasps_figure(sweep_dir, tmp_path / "none.png", method="bamsoo", seed=7)
    with pytest.raises(InputError, match="no run of method soo has"):
        best_grasps_figure(sweep_dir, tmp_path / "none.png", method="soo")


def test_several_best_known_files_merge_to_the_best_entry_per_rim_point(tiny_study, tmp_path: Path):
    sweep_dir, best_known_path = tiny_study
    document = json.loads(best_known_path.read_text())
    better, worse = json.loads(json.dumps(document)), json.loads(json.dumps(document))
    better["points"][0]["best_objective"] += 1.0
    worse["points"][1]["best_objective"] -= 1.0
    (tmp_path / "a.json").write_text(json.dumps(better))
    (tmp_path / "b.json").write_text(json.dumps(worse))
    merged = merge_best_known([tmp_path / "b.json", tmp_path / "a.json"])
    first, second = ((p["object"], p["rim_index"]) for p in document["points"][:2])
    assert merged[first].best_objective == document["points"][0]["best_objective"] + 1.0
    assert merged[second].best_objective == document["points"][1]["best_objective"]
    paths = write_study(sweep_dir, [tmp_path / "a.json", tmp_path / "b.json"], tmp_path / "docs")
    assert f"`{tmp_path / 'a.json'}`, `{tmp_path / 'b.json'}`" in paths[0].read_text()
    moved = json.loads(json.dumps(document))
    moved["points"][0]["rim_point"] = [9.0, 9.0, 9.0]
    (tmp_path / "moved.json").write_text(json.dumps(moved))
    with pytest.raises(InputError, match="moved.json: tiny rim 0 is at"):
        merge_best_known([tmp_path / "a.json", tmp_path / "moved.json"])


def test_best_known_files_of_another_results_version_are_refused(tiny_study, tmp_path: Path):
    from quatgrasp import RESULTS_VERSION

    sweep_dir, best_known_path = tiny_study
    document = json.loads(best_known_path.read_text())
    assert document["results_version"] == RESULTS_VERSION
    assert {search.results_version for search in load_searches(sweep_dir)} == {RESULTS_VERSION}
    other = {**document, "results_version": RESULTS_VERSION + 1}
    (tmp_path / "other.json").write_text(json.dumps(other))
    with pytest.raises(InputError, match=f"other.json: made with results version {RESULTS_VERSION + 1}, but the "
                                         f"sweep's runs are results version {RESULTS_VERSION}"):
        write_study(sweep_dir, [best_known_path, tmp_path / "other.json"], tmp_path / "docs")
    assert not (tmp_path / "docs").exists()
    result = invoke("study", sweep_dir, "--best-known", tmp_path / "other.json", "--out", tmp_path / "docs",
                    "--no-figure")
    assert result.exit_code == 2 and "other.json: made with results version" in result.output


def test_a_study_writes_only_where_it_is_told(tiny_study, tmp_path: Path, monkeypatch: pytest.MonkeyPatch):
    """--out is required, and --best-known unless --no-yardsticks: a first try from the checkout cannot
    overwrite the published study in docs/study with a user's sweep."""
    import shutil

    sweep_dir, best_known_path = tiny_study
    published = tmp_path / "docs" / "study"
    published.mkdir(parents=True)
    shutil.copy(best_known_path, published / "best_known.json")
    monkeypatch.chdir(tmp_path)
    mine = tmp_path / "mine"
    for args, named in (([], "--out"), (["--out", mine], "--best-known"),
                        (["--out", mine, "--no-yardsticks", "--best-known", best_known_path], "--best-known")):
        result = invoke("study", sweep_dir, *args, "--no-figure")
        lines = result.stderr.strip().splitlines()
        assert result.exit_code == 2 and len(lines) == 1, result.output
        assert lines[0].startswith("error: ") and named in lines[0]
    assert [path.name for path in published.iterdir()] == ["best_known.json"] and not mine.exists()

def test_best_known_files_of_another_version_of_the_same_grasp_episode_hold(tiny_study, tmp_path: Path):
    """Version 3 changed the search and the answer stage, not the episode: version 2's yardsticks hold."""
    from quatgrasp import EPISODE_OF_VERSION

    _sweep_dir, best_known_path = tiny_study
    document = json.loads(best_known_path.read_text())
    assert EPISODE_OF_VERSION[2] == EPISODE_OF_VERSION[3] != EPISODE_OF_VERSION[1]
    (tmp_path / "v2.json").write_text(json.dumps({**document, "results_version": 2}))
    assert merge_best_known([tmp_path / "v2.json"], results_version=3) == read_best_known(best_known_path)
    with pytest.raises(InputError, match="v2.json: made with results version 2"):
        merge_best_known([tmp_path / "v2.json"], results_version=1)


def test_best_known_files_without_results_version_are_version_1(tiny_study, tmp_path: Path):
    sweep_dir, best_known_path = tiny_study
    document = json.loads(best_known_path.read_text())
    del document["results_version"]                                   # as every file made before the field
    (tmp_path / "old.json").write_text(json.dumps(document))
    assert merge_best_known([tmp_path / "old.json"], results_version=1) == read_best_known(best_known_path)
    with pytest.raises(InputError, match="old.json: made with results version 1"):
        merge_best_known([tmp_path / "old.json"], results_version=2)


# --- the clustered paired bootstrap -------------------------------------------------------------------------

def test_a_constant_difference_has_a_degenerate_interval_at_it():
    clusters = [(f"object{i % 3}", i % 5) for i in range(30)]
    interval = clustered_interval([0.25] * 30, clusters)
    assert (interval["mean"], interval["low"], interval["high"]) == pytest.approx((0.25, 0.25, 0.25), abs=1e-12)
    assert interval["pairs"] == 30 and interval["clusters"] == 15


def test_a_symmetric_zero_mean_difference_has_an_interval_around_zero():
    rng = np.random.default_rng(4)
    half = rng.normal(0.0, 0.2, 20)
    differences = np.concatenate([half, -half])                      # exactly symmetric about 0
    interval = clustered_interval(differences, [("o", i) for i in range(40)])
    assert interval["mean"] == pytest.approx(0.0, abs=1e-12) and interval["low"] < 0 < interval["high"]
    assert interval["high"] - interval["low"] > 0.05                 # not degenerate


def test_clustering_keeps_duplicated_seeds_from_narrowing_the_interval():
    rng = np.random.default_rng(5)
    per_point = rng.normal(0.1, 0.3, 12)                             # one difference per rim point
    clusters = [("o", i) for i in range(12)]
    single = clustered_interval(per_point, clusters)
    tripled = clustered_interval(np.repeat(per_point, 3), np.repeat(np.arange(12), 3).tolist())
    independent = clustered_interval(np.repeat(per_point, 3), list(range(36)))  # seeds taken as rim points
    width = single["high"] - single["low"]
    assert tripled["high"] - tripled["low"] == pytest.approx(width, rel=1e-9)    # three copies add nothing
    assert independent["high"] - independent["low"] < 0.75 * width               # about 1 / sqrt(3) of it
    assert single["mean"] == pytest.approx(tripled["mean"]) == pytest.approx(per_point.mean())


def test_the_bootstrap_is_reproducible_and_refuses_mismatched_labels():
    values, clusters = [0.1, -0.2, 0.4, 0.0], [("a", 0), ("a", 0), ("b", 1), ("b", 2)]
    assert clustered_interval(values, clusters) == clustered_interval(values, clusters)
    assert clustered_interval([], [])["mean"] is None
    with pytest.raises(ValueError, match="3 differences but 2"):
        clustered_interval([1.0, 2.0, 3.0], [("a", 0), ("a", 1)])


# --- R*: the best robust local success among the top distinct rim grasps --------------------------------------

def _record(iteration: int, q, objective: float, status: str = "success", local: bool = True) -> EvaluationRecord:
    return scored_evaluation(iteration, canonicalize(np.asarray(q, dtype=float) / np.linalg.norm(q)), objective, status,
                             rim_local=local)


def study_of(trials: int, successes: int, local: int) -> Study:
    return Study.of(trials_of(trials, successes, local), 0.005, 5.0, 0.3, 0)


def test_r_star_is_the_best_local_success_of_the_top_distinct_rim_grasps():
    about_x = lambda deg: [np.cos(np.radians(deg) / 2), np.sin(np.radians(deg) / 2), 0.0, 0.0]  # noqa: E731
    records = [
        _record(0, about_x(0), 3.60),                                 # the best rim grasp
        _record(1, about_x(5), 3.59),                                 # 5 degrees from it: the same grasp
        _record(2, about_x(40), 3.55),
        _record(3, about_x(80), 3.52),
        _record(4, about_x(120), 3.51),                               # 4th distinct: beyond the top 3
        _record(5, about_x(160), 2.9, local=False),                   # a success, but not a rim grasp
        _record(6, about_x(200), 0.4, status="object_dropped"),
    ]
    local = {0: 0.5, 1: 0.99, 2: 0.7, 3: 0.6, 4: 0.95, 5: 1.0, 6: 1.0}  # by iteration; only top 3 count
    by_q = {r.quaternion: r.iteration for r in records}

    def measure(q: np.ndarray) -> Study:
        held = round(100 * local[by_q[tuple(q)]])
        return study_of(100, held, held)

    chosen = rim_grasp_candidates(records, 3, 15.0)
    assert [r.iteration for r in chosen] == [0, 2, 3]
    candidates, best = robust_yardstick(records, 3, 15.0, measure)
    assert best.local_success_rate == 0.7 and best.quaternion == records[2].quaternion
    assert [c.local_success_rate for c in candidates] == [0.5, 0.7, 0.6] and best is candidates[1]
    assert robust_yardstick(records, 4, 15.0, measure)[1].local_success_rate == 0.95
    assert robust_yardstick(records, 3, 1.0, measure)[1].local_success_rate == 0.99  # 5 degrees now distinct
    no_rim = [r for r in records if not r.is_rim_grasp]
    assert robust_yardstick(no_rim, 3, 15.0, measure) == ((), None)


def test_r_star_ties_go_as_the_runs_recommend():
    records = [_record(0, [1, 0, 0, 0], 3.6), _record(1, [0, 1, 0, 0], 3.5)]
    rates = iter([(0.8, 0.8), (0.8, 0.9)])                            # equal local success, more success

    def measure(q: np.ndarray) -> Study:
        local, success = next(rates)
        return study_of(10, round(10 * success), round(10 * local))

    _, best = robust_yardstick(records, 5, 15.0, measure)
    assert best.quaternion == records[1].quaternion and best.local_success_rate == 0.8


def test_robust_needs_the_runs_perturbation_trials(tmp_path: Path):
    base = write_base_config(tmp_path)
    config = targets_of([base])[0]
    with pytest.raises(InputError, match="--robust: tiny has robustness.trials 0"):
        tasks_of([{**config, "robustness": {**config["robustness"], "trials": 0}}], 5, 0, robust=3)
    with pytest.raises(InputError, match="--robust: must be 0 or more"):
        tasks_of([config], 5, 0, robust=-1)


# --- the criteria ----------------------------------------------------------------------------------------------

def _about_x(degrees: float) -> list[float]:
    return [float(np.cos(np.radians(degrees) / 2)), float(np.sin(np.radians(degrees) / 2)), 0.0, 0.0]


def _search(objectives, epsilons, method="bamsoo", seed=0, rim_index=0, local=None, name="cup",
            step_deg: float = 20.0) -> RimSearch:
    """A search whose i-th evaluation is turned i * `step_deg` about x."""
    return RimSearch(run="r", object=name, method=method, seed=seed, rim_index=rim_index, rim_point=(0.0, 0.0, 0.0),
                     budget=len(objectives), objectives=np.array(objectives, dtype=float),
                     epsilons=np.array(epsilons, dtype=float), statuses=("success",) * len(objectives),
                     results_version=2, local_success=local,
                     quaternions=np.array([_about_x(step_deg * i) for i in range(len(objectives))]))


def _known(best_objective: float, best_epsilon: float, robust: float | None = None) -> BestKnownPoint:
    """A best-known entry with these yardsticks (R* `robust`: measured when given)."""
    return BestKnownPoint(object="cup", rim_index=0, rim_point=(0.0, 0.0, 0.0), best_objective=best_objective,
                          best_epsilon=best_epsilon, status="success", best_quaternion=(1.0, 0.0, 0.0, 0.0),
                          best_success_epsilon=best_epsilon, grid_best_objective=best_objective,
                          success_share_on_grid=0.1, rim_grasps_on_grid=1, evaluations=10,
                          robust_local_success=robust, robust_candidates=None if robust is None else (),
                          wall_time_s=1.0)


def test_a_search_is_scored_against_its_yardsticks():
    known = _known(3.6, 0.04, robust=0.9)
    #        a rim grasp only in the second half; the best of the first half is a wrap (2.9, eps 0.05)
    search = _search([1.0, 2.9, 0.5, 3.1, 3.55, 2.0], [0.0, 0.05, 0.0, 0.01, 0.03, 0.2], local=0.86)
    score = score_search(search, known, feasible=True)
    assert score.rim_grasp == 1.0 and score.rim_epsilon == 0.03
    assert (score.first_rim_grasp, score.windows, score.rim_grasp_share) == (4, 2, pytest.approx(2 / 6))
    assert _search([3.1, 3.2, 3.3], [0.01] * 3, step_deg=6.0).windows() == 2  # 6 and 12 degrees from the best
    assert _search([1.0, 2.0], [0.0, 0.0]).windows() == 0
    assert score.epsilon_share_half == 0.0 and score.epsilon_share_full == pytest.approx(0.75)
    assert score.reaches_robust == 1.0                                # 0.86 >= 0.9 - 0.05
    assert score_search(_search([3.2], [0.01], local=0.84), known, True).reaches_robust == 0.0
    negative = score_search(_search([3.2], [-0.01], local=None), known, True)
    assert negative.rim_epsilon == 0.0 and negative.reaches_robust is None
    unknown = score_search(search, _known(2.8, 0.05), True)           # no rim grasp known, no R*
    assert unknown.epsilon_share_full is None and unknown.reaches_robust is None
    assert not unknown.known_rim_grasp and score_search(search, None, True).robust_yardstick is None
    missed = score_search(_search([1.0, 2.0], [0.0, 0.0]), None, False)
    assert missed.first_rim_grasp is None and missed.windows == 0 and not missed.feasible


def test_rim_points_count_when_the_median_seed_has_a_rim_grasp_with_positive_epsilon():
    def score(rim_index: int, seed: int, eps: float, known: bool = True) -> SearchScore:
        return _score("bamsoo", rim_index, seed, rim_grasp=float(eps > 0), rim_epsilon=eps, known_rim_grasp=known)

    scores = ([score(0, s, e) for s, e in enumerate([0.01, 0.02, 0.0])]     # 2 of 3 seeds: counts
              + [score(1, s, e) for s, e in enumerate([0.01, 0.0, 0.0])]    # 1 of 3: does not
              + [score(2, s, e, known=False) for s, e in enumerate([0.01, 0.02, 0.03])]  # found by a search: counts
              + [score(3, s, e) for s, e in enumerate([0.01, 0.0])]         # even: the lower middle one
              + [score(4, s, 0.0, known=False) for s in range(3)])          # nobody found one: not eligible
    (row,) = object_rows(scores)
    assert (row["rim_points"], row["eligible"], row["needed"], row["methods"]) == (5, 4, 4, {"bamsoo": 2})


def _score(method: str, rim_index: int, seed: int, budget: int = 300, guided: bool = True, algorithm: str = "bamsoo",
           **scores) -> SearchScore:
    """A search's scores with the fields a criterion does not read left neutral."""
    fields = dict(object="cup", rim_index=rim_index, seed=seed, method=method, algorithm=algorithm, guided=guided,
                  budget=budget, feasible=True, local_success=None, robust_yardstick=None, reaches_robust=None,
                  rim_grasp=1.0, first_rim_grasp=1, windows=1, rim_grasp_share=0.1, rim_epsilon=0.01,
                  epsilon_share_half=None, epsilon_share_full=None, known_rim_grasp=True, kinematic_evaluations=0)
    return SearchScore(**{**fields, **scores})


def test_the_finding_criteria_judge_the_base_against_unguided_random_search_at_its_budget():
    """First window in a fifth of random search's grasps, twice its windows, the short budget level with it at
    the full one; guided peers must not be ahead, unguided ones behind."""
    scores = []
    for rim in range(4):
        for seed in range(3):
            scores.append(_score("bamsoo@300", rim, seed, first_rim_grasp=4, windows=6, local_success=0.9))
            scores.append(_score("bamsoo@60", rim, seed, budget=60, rim_grasp=float(seed < 2 or rim < 2)))
            scores.append(_score("random-unguided@300", rim, seed, guided=False, algorithm="random",
                                 first_rim_grasp=None if seed == 0 else 20, windows=2, local_success=0.8,
                                 rim_grasp=float(seed > 0)))
            scores.append(_score("soo@300", rim, seed, algorithm="soo", windows=6, local_success=0.9))
    paired = paired_rows(scores, "bamsoo@300")
    assert {row["peer"]: row["guided"] for row in paired} == {"random-unguided@300": False, "soo@300": True}
    found = {item["name"]: item for item in criteria(scores, paired, [], "bamsoo@300")}
    assert found["first_window"]["value"] == pytest.approx(20 / 4)  # medians: (20 or 301) over 4
    assert found["first_window"]["passed"] is True
    assert found["windows"]["value"] == pytest.approx(3.0) and found["windows"]["passed"] is True
    assert found["short_budget"]["value"] == pytest.approx(10 / 12) and found["short_budget"]["needed"] == 8 / 12
    assert found["short_budget"]["passed"] is True
    assert found["ahead:random-unguided@300"]["passed"] is True  # +0.1 local success, +1/3 rim grasp
    assert found["level:soo@300"]["passed"] is True and found["level:soo@300"]["value"] >= 0
    assert "ahead:soo@300" not in found and "rim_grasp:pans" not in found
    behind = [dataclasses.replace(score, local_success=0.5) if score.method == "bamsoo@300" else score
              for score in scores]
    found = {item["name"]: item for item in criteria(behind, paired_rows(behind, "bamsoo@300"), [], "bamsoo@300")}
    assert found["level:soo@300"]["passed"] is False and found["ahead:random-unguided@300"]["passed"] is False


def test_study_judges_the_tiny_sweep_with_every_criterion(tiny_study, tmp_path: Path):
    sweep_dir, best_known_path = tiny_study
    result = invoke("study", sweep_dir, "--best-known", best_known_path, "--out", tmp_path / "docs", "--no-figure")
    assert result.exit_code == 0, result.output
    document = json.loads((tmp_path / "docs" / "comparison.json").read_text())
    assert document["base"] == "bamsoo" and document["bootstrap"]["resamples"] == 2000
    names = [criterion["name"] for criterion in document["criteria"]]
    assert names == ["reaches_robust", "rim_grasp", "points:tiny", "level:random"]  # random is guided too
    for criterion in document["criteria"]:
        if criterion["value"] is not None:
            needed = criterion["needed"]
            assert criterion["passed"] is (criterion["value"] > needed if criterion["name"].startswith("ahead:")
                                           else criterion["value"] >= needed)
    by_name = {criterion["name"]: criterion for criterion in document["criteria"]}
    assert by_name["rim_grasp"]["passed"] is not None and by_name["level:random"]["passed"] is not None
    assert by_name["reaches_robust"]["passed"] is not None           # some rim point has an R*
    assert document["passed"] == all(criterion["passed"] is True for criterion in document["criteria"])
    searches = document["searches"]
    assert len(searches) == 8 and {s["method"] for s in searches} == {"bamsoo", "random"}
    known = read_best_known(best_known_path)
    logged = {(s.method, s.seed, s.rim_index): s for s in load_searches(sweep_dir)}
    for score in searches:                                            # every score from the run's own files
        search = logged[(score["method"], score["seed"], score["rim_index"])]
        assert score["rim_grasp"] == float(search.objectives.max() >= 3)
        assert score["robust_yardstick"] == known[("tiny", score["rim_index"])].robust_local_success
        summary = json.loads((sweep_dir / search.run / "summary.json").read_text())
        assert score["local_success"] == summary["rim_points"][score["rim_index"]]["robustness"]["local_success_rate"]
    bamsoo_rim = np.mean([s["rim_grasp"] for s in searches if s["method"] == "bamsoo" and s["feasible"]])
    assert by_name["rim_grasp"]["value"] == pytest.approx(bamsoo_rim)
    (paired,) = document["paired"]
    assert paired["peer"] == "random" and paired["rim_grasp"]["pairs"] == 4 and paired["rim_grasp"]["clusters"] == 2
    random_rim = np.mean([s["rim_grasp"] for s in searches if s["method"] == "random"])
    assert paired["rim_grasp"]["mean"] == pytest.approx(bamsoo_rim - random_rim)
    assert paired["rim_grasp"]["low"] <= paired["rim_grasp"]["mean"] <= paired["rim_grasp"]["high"]
    markdown = (tmp_path / "docs" / "comparison.md").read_text()
    assert "**Verdict:" in markdown and "| random | 4 |" in markdown and "Search statistics" in markdown


def test_study_names_a_base_method_the_sweep_lacks(tiny_study, tmp_path: Path):
    sweep_dir, best_known_path = tiny_study
    result = invoke("study", sweep_dir, "--best-known", best_known_path, "--out", tmp_path / "docs", "--base", "soo",
                    "--no-figure")
    assert result.exit_code == 2 and "--base: " in result.output and "no finished search of method soo" in result.output
    assert not (tmp_path / "docs").exists()


def test_several_sweep_folders_pool_without_mixing_their_rim_points(tiny_study, tmp_path: Path, monkeypatch):
    import shutil

    from quatgrasp.study import comparison

    sweep_dir, best_known_path = tiny_study
    again = tmp_path / "again"
    shutil.copytree(sweep_dir, again)  # a second split with the same searches: every pair counted twice
    alone = json.loads(write_study(sweep_dir, best_known_path, tmp_path / "one")[1].read_text())
    figures = []
    monkeypatch.setattr(comparison, "best_so_far_figure",
                        lambda *args, **kwargs: figures.append(best_so_far_figure(*args, **kwargs)) or figures[-1])
    pooled = json.loads(write_study([sweep_dir, again], [best_known_path, best_known_path],
                                    tmp_path / "two")[1].read_text())
    assert {search["object"] for search in pooled["searches"]} == {"tiny/tiny", "again/tiny"}
    assert len(pooled["searches"]) == 2 * len(alone["searches"])
    (mine,), (theirs,) = alone["paired"], pooled["paired"]
    for key in ("local_success", "rim_grasp", "epsilon_share_full"):
        if mine[key]["mean"] is not None:
            assert theirs[key]["pairs"] == 2 * mine[key]["pairs"]
            assert theirs[key]["clusters"] == 2 * mine[key]["clusters"]  # rim points of two splits stay apart
            assert theirs[key]["mean"] == pytest.approx(mine[key]["mean"])
    assert sorted(row["object"] for row in pooled["objects"]) == ["again/tiny", "tiny/tiny"]
    assert {row["rim_index"] for row in pooled["yardsticks"]} == {row["rim_index"] for row in alone["yardsticks"]}
    (figure,) = figures  # the pooled figure draws one panel per object, not one per split
    titles = [axis.get_title() for axis in figure.axes if axis.get_visible()]
    assert titles == ["tiny", "all objects: gap to best known"]
    assert {text.get_text() for text in figure.axes[0].get_legend().get_texts()} == {"bamsoo (8)", "random (8)"}
    result = invoke("study", sweep_dir, again, "--best-known", best_known_path, "--out", tmp_path / "three",
                    "--no-figure")
    assert result.exit_code == 2 and "2 sweep folders need one best-known file each" in result.output
    assert "Traceback" not in result.output and not (tmp_path / "three").exists()
    with pytest.raises(InputError, match="their names must differ"):
        write_study([sweep_dir, sweep_dir], [best_known_path, best_known_path], tmp_path / "four")


def test_a_sweep_of_several_budgets_is_judged_per_budget_without_yardsticks(tmp_path: Path):
    """An `optimizer.budget` axis makes `method@budget` labels; the base is judged at its largest budget, and
    --no-yardsticks compares the searches alone (no R*, no epsilon shares)."""
    folder = tmp_path / "budgets"
    write_base_config(folder)
    sweep = write_sweep(folder, {"optimizer.budget": [3, 5]}, {"robustness.trials": 0, "optimizer.method": "bamsoo"})
    assert invoke("sweep", sweep, "--out", folder / "out", "--jobs", "1").exit_code == 0
    result = invoke("study", folder / "out" / "tiny", "--no-yardsticks", "--no-figure", "--out", tmp_path / "docs")
    assert result.exit_code == 0, result.output
    document = json.loads((tmp_path / "docs" / "comparison.json").read_text())
    assert document["base"] == "bamsoo@5" and {row["method"] for row in document["methods"]} == {"bamsoo@3", "bamsoo@5"}
    assert document["paired"] == []  # the other budget is no peer of the base
    assert {score["budget"] for score in document["searches"] if score["method"] == "bamsoo@3"} == {3}
    assert all(score["reaches_robust"] is None and score["epsilon_share_full"] is None for score in document["searches"])
    assert "Yardsticks: none" in (tmp_path / "docs" / "comparison.md").read_text()

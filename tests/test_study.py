"""The study tooling: the SO(3) grid, the local refinement, best-known files and the comparison tables."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.spatial import cKDTree

from quatgrasp.errors import InputError
from quatgrasp.experiment.log import read_evaluations
from quatgrasp.geometry.s3 import canonicalize, random_quaternions, rotation_angle
from quatgrasp.study.best_known import BestKnownTask, merge_best_known, read_best_known, run_best_known_task, targets_of, tasks_of
from quatgrasp.study.figure import best_grasps_figure
from quatgrasp.geometry.so3 import covering_radius_bound, super_fibonacci_rotations
from quatgrasp.study.grid import refine_locally
from quatgrasp.study.tables import comparison_rows, load_searches, markdown_table, write_study
from quatgrasp.workers import Worker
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


@pytest.fixture(scope="module")
def tiny_study(tmp_path_factory) -> tuple[Path, Path]:
    """A real sweep (goblet, 2 rim points, budget 4, random and SOO, seeds 0 and 1) and its best-known file."""
    folder = tmp_path_factory.mktemp("study")
    base = write_base_config(folder)
    sweep = write_sweep(folder, {"optimizer.method": ["random", "soo"], "optimizer.seed": [0, 1]})
    result = invoke("sweep", sweep, "--out", folder / "out", "--jobs", "2")
    assert result.exit_code == 0, result.output
    known = invoke("best-known", sweep, "--grid", "6", "--refine", "3", "--jobs", "1",
                   "--out", folder / "best_known.json")
    assert known.exit_code == 0, known.output
    assert base.is_file()
    return folder / "out" / "tiny", folder / "best_known.json"


def test_best_known_file_has_one_entry_per_rim_point_of_the_sweep(tiny_study):
    _, best_known_path = tiny_study
    document = json.loads(best_known_path.read_text())
    assert document["grid"] == 6 and [(p["object"], p["rim_index"]) for p in document["points"]] == [
        ("tiny", 0), ("tiny", 1)]                                    # four runs share one target
    for entry in document["points"]:
        assert entry["evaluations"] == 9 and entry["best_objective"] >= entry["grid_best_objective"]


def test_best_known_task_reports_the_best_of_its_own_evaluations(tmp_path: Path):
    config = targets_of([write_base_config(tmp_path)])[0]
    task = tasks_of([config], 5, 0)[0]
    assert isinstance(task, BestKnownTask)
    entry = run_best_known_task(task, Worker(lambda seq, body: None))
    assert entry["evaluations"] == 5 and entry["best_objective"] == entry["grid_best_objective"]


def test_table_builder_counts_a_tiny_real_sweep(tiny_study, tmp_path: Path):
    sweep_dir, best_known_path = tiny_study
    searches = load_searches(sweep_dir)
    assert len(searches) == 8 and all(search.objectives.size == 4 and search.complete for search in searches)
    rows = comparison_rows(searches, read_best_known(best_known_path))
    assert [(row["object"], row["method"], row["searches"], row["seeds"], row["evaluations"]) for row in rows] == [
        ("tiny", "random", 4, 2, 16), ("tiny", "soo", 4, 2, 16)]
    # success counts straight from the logs
    for row in rows:
        hits = 0
        for run in {search.run for search in searches if search.method == row["method"]}:
            records, _ = read_evaluations(sweep_dir / run / "evaluations.mcap")
            hits += len({r["rim_index"] for r in records if r["status"] == "success"})
        assert row["success_rate"] == pytest.approx(hits / 4)
        best_known = read_best_known(best_known_path)
        gaps = [best_known[("tiny", s.rim_index)]["best_objective"] - s.objectives.max()
                for s in searches if s.method == row["method"]]
        assert row["median_objective_gap"] == pytest.approx(np.median(gaps))
    overall = comparison_rows(searches, read_best_known(best_known_path), group_by="all")
    assert {row["object"] for row in overall} == {"all"} and sum(row["searches"] for row in overall) == 8
    assert markdown_table(rows).count("\n") == 4
    paths = write_study(sweep_dir, best_known_path, tmp_path / "docs")
    assert [path.name for path in paths] == ["comparison.md", "comparison.json", "best_so_far.png"]
    assert paths[2].stat().st_size > 1000 and "| tiny | soo | 4 |" in paths[0].read_text()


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
    out = best_grasps_figure(sweep_dir, tmp_path / "figure2.png", method="soo", seed=1, renderer="matplotlib",
                             method_axis="optimizer.method")
    assert out.stat().st_size > 5000
    with pytest.raises(InputError, match="no run of method bamsoo"):
        best_grasps_figure(sweep_dir, tmp_path / "none.png", method="bamsoo", method_axis="optimizer.method")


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
    assert merged[first]["best_objective"] == document["points"][0]["best_objective"] + 1.0
    assert merged[second]["best_objective"] == document["points"][1]["best_objective"]
    paths = write_study(sweep_dir, [tmp_path / "a.json", tmp_path / "b.json"], tmp_path / "docs")
    assert "`a.json`, `b.json`" in paths[0].read_text()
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


def test_best_known_files_without_results_version_are_version_1(tiny_study, tmp_path: Path):
    sweep_dir, best_known_path = tiny_study
    document = json.loads(best_known_path.read_text())
    del document["results_version"]                                   # as every file made before the field
    (tmp_path / "old.json").write_text(json.dumps(document))
    assert merge_best_known([tmp_path / "old.json"], results_version=1) == read_best_known(best_known_path)
    with pytest.raises(InputError, match="old.json: made with results version 1"):
        merge_best_known([tmp_path / "old.json"], results_version=2)
    bundled = sorted((Path(__file__).parent.parent / "docs" / "study").glob("best_known*.json"))
    assert len(bundled) == 2 and merge_best_known(bundled, results_version=1)

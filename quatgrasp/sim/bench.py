"""Speed and outcome figures of the grasp simulator over random orientations (one core)."""

from __future__ import annotations

import csv
import json
import os
import platform
import time
from pathlib import Path

import numpy as np

from quatgrasp.geometry.s3 import random_quaternions
from quatgrasp.sim.grasp import GraspSimulator
from quatgrasp.sim.result import STATUSES
from quatgrasp.sim.settings import SimSettings
from quatgrasp.sim.gripper import Gripper, load_gripper


def bench_simulator(obj, gripper: Gripper, rim_points, n: int = 300, seed: int = 0,
                    settings: SimSettings = SimSettings()) -> dict:
    """Evaluate `n` uniform random orientations at each rim point and summarise time and outcomes.

    Returns mean ms per evaluation, per-status median ms and share of evaluations, the share of the
    evaluation time spent in mj_step, in the initial-collision pre-check, in the wrench-space hull and
    in the free-close replay (its collision scans), the steps per evaluation, the mean CPU ms (process time: fair on a loaded machine), and per rim point
    the best objective, whether some orientation succeeded with epsilon > 0 (the `make bench` criterion)
    and whether one did so locally (every contact within `settings.rim_radius` of the point).
    """
    points = np.atleast_2d(np.asarray(rim_points, dtype=float))
    tic = time.perf_counter()
    sim = GraspSimulator(obj, gripper, settings)
    build_s = time.perf_counter() - tic
    rng = np.random.default_rng(seed)
    rows = []
    per_point = []
    for point in points:
        best, found, local = -np.inf, False, False
        for q in random_quaternions(n, rng):
            cpu = time.process_time()
            result = sim.evaluate(point, q)
            cpu = time.process_time() - cpu
            rows.append((result.status, result.wall_time_s, result.timings["step_s"],
                         result.timings["precheck_s"], result.timings["hull_s"], result.steps, cpu,
                         result.rim_local, result.disturbed, result.timings.get("replay_s", 0.0)))
            best = max(best, result.objective)
            held = result.status == "success" and result.epsilon > 0
            found |= held
            local |= held and result.rim_local
        per_point.append({"rim_point": point.tolist(), "best_objective": float(best),
                          "success_with_positive_epsilon": bool(found),
                          "local_success_with_positive_epsilon": bool(local)})
    status = np.array([r[0] for r in rows])
    wall, step, pre, hull, steps, cpu, local, disturbed, replay = (np.array([r[i] for r in rows], dtype=float)
                                                                   for i in range(1, 10))
    success = status == "success"
    total = wall.sum()
    return {
        "object": obj.name,
        "gripper": f"{gripper.name}/{gripper.preset}",
        "evaluations": len(rows),
        "build_s": build_s,
        "mean_ms": 1e3 * float(wall.mean()),
        "mean_cpu_ms": 1e3 * float(cpu.mean()),
        "median_cpu_ms": 1e3 * float(np.median(cpu)),
        "median_ms_by_status": {s: 1e3 * float(np.median(wall[status == s])) for s in STATUSES
                                if np.any(status == s)},
        "share_by_status": {s: float(np.mean(status == s)) for s in STATUSES if np.any(status == s)},
        "time_share": {"mj_step": float(step.sum() / total), "precheck": float(pre.sum() / total),
                       "hull": float(hull.sum() / total), "free_close_replay": float(replay.sum() / total)},
        "mean_steps": float(steps.mean()),
        "local_share_of_successes": float(local[success].mean()) if success.any() else 0.0,
        "disturbed_share_of_successes": float(disturbed[success].mean()) if success.any() else 0.0,
        "points_with_positive_epsilon_success": sum(p["success_with_positive_epsilon"] for p in per_point),
        "points": per_point,
    }


GRASP_BENCH_PREFIXES = ("goblet", "pan")  # the seed paper's kinds of objects (its Figure 2)


def bench_bundled(names: list[str] | None = None, n: int = 300, points: int = 5, seed: int = 0,
                  preset: str = "par") -> list[dict]:
    """`bench_simulator` on bundled objects (default: every goblet and pan), `points` rim points each.

    Rim points come from the lip and the sharp edges (stems, handles), as in the slow four-of-five-points
    test in tests/test_sim_objects.py, so the "points with a success with epsilon > 0" count is the same measure.
    """
    from quatgrasp.objects import bundled_names, bundled_object, load_object, sample_rim_points

    chosen = names or [name for name in bundled_names() if name.startswith(GRASP_BENCH_PREFIXES)]
    gripper = load_gripper("sdh", preset)
    results = []
    for name in chosen:
        obj = load_object(bundled_object(name))
        rim_points = sample_rim_points(obj, points, seed=seed, kinds=("lip", "edges"))
        results.append(bench_simulator(obj, gripper, rim_points, n=n, seed=seed))
    return results


def grasp_rows(results: list[dict]) -> list[dict]:
    """One flat row per object: the figures of the speed table in docs/performance.md."""
    rows = []
    for r in results:
        row = {"object": r["object"], "gripper": r["gripper"], "evaluations": r["evaluations"],
               "mean_ms": round(r["mean_ms"], 2), "mean_cpu_ms": round(r["mean_cpu_ms"], 2),
               "median_cpu_ms": round(r["median_cpu_ms"], 2)}
        row.update({f"median_ms_{s}": round(r["median_ms_by_status"][s], 2) if s in r["median_ms_by_status"] else None
                    for s in STATUSES})
        row.update({f"share_{s}": round(r["share_by_status"].get(s, 0.0), 3) for s in STATUSES})
        row.update({f"time_share_{k}": round(v, 3) for k, v in r["time_share"].items()})
        row.update({"mean_steps": round(r["mean_steps"], 1),
                    "disturbed_share_of_successes": round(r["disturbed_share_of_successes"], 3),
                    "points_with_positive_epsilon_success": r["points_with_positive_epsilon_success"],
                    "points": len(r["points"])})
        rows.append(row)
    return rows


def machine_info() -> dict:
    """CPU count, Python and the load average while measuring (other users share the machine)."""
    load = os.getloadavg() if hasattr(os, "getloadavg") else (float("nan"),) * 3
    return {"cpus": os.cpu_count(), "python": platform.python_version(), "machine": platform.machine(),
            "load_average_1_5_15": [round(x, 2) for x in load]}


def write_grasp_bench(results: list[dict], out: Path, wall_time_s: float) -> list[dict]:
    """Write out/grasp_summary.csv (one row per object) and out/grasp_bench.json (everything); return the rows."""
    rows = grasp_rows(results)
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "grasp_summary.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    (out / "grasp_bench.json").write_text(json.dumps(
        {"machine": machine_info(), "wall_time_s": wall_time_s, "summary": rows, "objects": results}, indent=1))
    return rows

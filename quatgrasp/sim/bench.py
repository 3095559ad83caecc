"""Speed and outcome figures of the grasp simulator over random orientations (one core)."""

from __future__ import annotations

import time

import numpy as np

from quatgrasp.sim.grasp import STATUSES, GraspSimulator, SimSettings
from quatgrasp.sim.gripper import Gripper


def _random_quaternions(n: int, rng: np.random.Generator) -> np.ndarray:
    """Uniform random unit quaternions (w, x, y, z): normalised 4-D Gaussians are uniform on S^3."""
    q = rng.standard_normal((n, 4))
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def bench_simulator(obj, gripper: Gripper, rim_points, n: int = 300, seed: int = 0,
                    settings: SimSettings = SimSettings()) -> dict:
    """Evaluate `n` uniform random orientations at each rim point and summarise time and outcomes.

    Returns mean ms per evaluation, per-status median ms and share of evaluations, the share of the
    evaluation time spent in mj_step, in the initial-collision pre-check and in the wrench-space hull,
    the steps per evaluation, the mean CPU ms (process time: fair on a loaded machine), and per rim point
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
        for q in _random_quaternions(n, rng):
            cpu = time.process_time()
            result = sim.evaluate(point, q)
            cpu = time.process_time() - cpu
            rows.append((result.status, result.wall_time_s, result.timings["step_s"],
                         result.timings["precheck_s"], result.timings["hull_s"], result.steps, cpu,
                         result.rim_local))
            best = max(best, result.objective)
            held = result.status == "success" and result.epsilon > 0
            found |= held
            local |= held and result.rim_local
        per_point.append({"rim_point": point.tolist(), "best_objective": float(best),
                          "success_with_positive_epsilon": bool(found),
                          "local_success_with_positive_epsilon": bool(local)})
    status = np.array([r[0] for r in rows])
    wall, step, pre, hull, steps, cpu, local = (np.array([r[i] for r in rows], dtype=float) for i in range(1, 8))
    success = status == "success"
    total = wall.sum()
    return {
        "object": obj.name,
        "gripper": f"{gripper.name}/{gripper.preset}",
        "evaluations": len(rows),
        "build_s": build_s,
        "mean_ms": 1e3 * float(wall.mean()),
        "mean_cpu_ms": 1e3 * float(cpu.mean()),
        "median_ms_by_status": {s: 1e3 * float(np.median(wall[status == s])) for s in STATUSES
                                if np.any(status == s)},
        "share_by_status": {s: float(np.mean(status == s)) for s in STATUSES if np.any(status == s)},
        "time_share": {"mj_step": float(step.sum() / total), "precheck": float(pre.sum() / total),
                       "hull": float(hull.sum() / total)},
        "mean_steps": float(steps.mean()),
        "local_share_of_successes": float(local[success].mean()) if success.any() else 0.0,
        "points": per_point,
    }

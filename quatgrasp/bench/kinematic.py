"""`quatgrasp bench --kinematic`: how well the kinematic grasp model predicts the simulated grasp, and its cost.

On each bundled object's own config (its rim points), uniform orientations whose open hand is free are both
put to the kinematic model and simulated. Measured per object: the rim-grasp base rate (a simulated grasp of
objective >= 3), the rim-grasp rate among the model's top 5 % and in its pinch band (score >= 3), the AUC
of the model's score for "becomes a rim grasp" (Mann-Whitney, ties halved), and the CPU time of a model
evaluation against a simulated grasp's (process time, one process: a ratio taken in one sitting). The same
figures of the model with its lift check (`lift_*`: `optimizer.guide: kinematic-lift`) come from the same
orientations.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

#: The objects the model is judged on by default: an easy goblet, a pan and a narrow mug.
DEFAULT_OBJECTS = ("goblet_tall", "pan_medium", "mug")
#: The model's top share whose rim-grasp rate is reported.
TOP_SHARE = 0.05


def auc(scores: np.ndarray, positive: np.ndarray) -> float:
    """Area under the ROC curve of `scores` for `positive` (the chance a positive outranks a negative,
    ties counting half); NaN without both classes."""
    from scipy.stats import rankdata

    positives, negatives = int(positive.sum()), int((~positive).sum())
    if not positives or not negatives:
        return float("nan")
    ranks = rankdata(scores)
    return float((ranks[positive].sum() - positives * (positives + 1) / 2) / (positives * negatives))


def measure_object(name: str, draws: int = 1200, seed: int = 7) -> dict[str, Any]:
    """The model against the simulator on one bundled object's config (module docstring)."""
    from quatgrasp.experiment.config import load_config
    from quatgrasp.geometry.s3 import random_quaternions
    from quatgrasp.objects import rim_points_from_config
    from quatgrasp.resources import configs_dir
    from quatgrasp.sim import GraspSimulator

    config = load_config(configs_dir() / f"{name}.yaml").resolved()
    simulator = GraspSimulator.from_config(config)
    model = simulator.kinematic_model()
    if model is None:
        raise RuntimeError(f"{name}: the gripper's free closing is unstable, so there is no kinematic model")
    rng = np.random.default_rng(seed)
    scores, lift_scores, rim, model_s, sim_s = [], [], [], 0.0, 0.0
    for point in rim_points_from_config(config["rim_points"], simulator.obj):
        for q in random_quaternions(draws, rng):
            if not simulator.precheck(point, q).free:
                continue
            tic = time.process_time()
            answer = model.evaluate(point, q)
            model_s += time.process_time() - tic
            scores.append(answer.score)
            lift_scores.append(model.checked_for_lift(point, answer).score)
            tic = time.process_time()
            rim.append(simulator.evaluate(point, q).objective >= 3.0)
            sim_s += time.process_time() - tic
    positive = np.array(rim, dtype=bool)
    base = float(positive.mean()) if len(positive) else float("nan")
    row = {"object": name, "free_orientations": len(positive), "rim_grasps": int(positive.sum()), "base_rate": base}
    for prefix, values in (("", scores), ("lift_", lift_scores)):
        row.update({prefix + key: value for key, value in _ranking(np.array(values), positive, base).items()})
    return {**row, "model_ms": 1e3 * model_s / max(1, len(positive)),
            "simulation_ms": 1e3 * sim_s / max(1, len(positive)),
            "cost_ratio": model_s / sim_s if sim_s else float("nan")}


def _ranking(score: np.ndarray, positive: np.ndarray, base: float) -> dict[str, float]:
    """How well `score` ranks the rim grasps `positive`: its top 5 %, its pinch band (score >= 3), its AUC."""
    top = np.argsort(-score, kind="stable")[: max(1, int(len(score) * TOP_SHARE))]
    pinch = score >= 3.0
    return {"top_rate": float(positive[top].mean()) if len(top) else float("nan"),
            "top_ratio": float(positive[top].mean() / base) if base > 0 else float("nan"),
            "pinch_share": float(pinch.mean()) if len(pinch) else float("nan"),
            "pinch_rate": float(positive[pinch].mean()) if pinch.any() else 0.0,
            "auc": auc(score, positive)}


def kinematic_bench(objects: Sequence[str] = DEFAULT_OBJECTS, draws: int = 1200, seed: int = 7) -> list[dict[str, Any]]:
    """`measure_object` for each bundled object."""
    return [measure_object(name, draws, seed) for name in objects]

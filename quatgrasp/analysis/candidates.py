"""What a search returns: a few distinct good grasps, re-ranked by how well they hold under perturbation.

One simulation's best objective is a knife edge: turned by half a degree, many best grasps are lost. So a
rim point's answer is not its single best sample but `candidates`: the top k distinct grasps of the best
objective band (at least `separation_deg` apart, so they are different regions, not one grasp twice), each
re-simulated under the robustness perturbations, and `recommended`: the candidate that stays a local
(rim) success most often, ties going to the higher nominal epsilon. A few trials per candidate tell a
grasp that holds in 9 of 10 from one that holds in 5, not from one that holds in 10, so the most robust
few (the finalists) get more trials before one is recommended: a small successive-halving round, as in
best-arm identification. Every method gets the same stage.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from quatgrasp.geometry.s3 import rotation_angle


def objective_band(record: dict[str, Any]) -> tuple[str, bool, bool]:
    """The objective band of a record: its status and, for successes, whether it is local and undisturbed.

    Grasps of one band differ only by their epsilon; bands are ordered by what the grasp achieved.
    """
    success = record["status"] == "success"
    return (record["status"], success and bool(record.get("rim_local")), success and bool(record.get("disturbed")))


def select_candidates(records: Sequence[dict[str, Any]], count: int = 5,
                      separation_deg: float = 15.0) -> list[dict[str, Any]]:
    """Up to `count` records of the best record's band, best objective first (earliest iteration on ties),
    each at least `separation_deg` from every one chosen before it. Screened records never qualify."""
    simulated = [record for record in records if not record.get("screened")]
    if not simulated or count < 1:
        return []
    ordered = sorted(simulated, key=lambda record: (-record["objective"], record["iteration"]))
    band = objective_band(ordered[0])
    chosen: list[dict[str, Any]] = []
    separation = np.deg2rad(separation_deg)
    for record in ordered:
        if objective_band(record) != band:
            continue
        q = np.asarray(record["quaternion"], dtype=float)
        if all(rotation_angle(q, np.asarray(other["quaternion"], dtype=float)) >= separation for other in chosen):
            chosen.append(record)
            if len(chosen) == count:
                break
    return chosen


def robustness_order(studies: Sequence[dict[str, Any]], epsilons: Sequence[float]) -> list[int]:
    """Candidate indices, most robust first: highest local success rate under perturbation, then highest
    success rate, then highest nominal epsilon, then the earlier candidate."""
    def key(index: int) -> tuple[float, float, float, int]:
        study = studies[index]
        local = study.get("local_success_rate")
        success = study.get("success_rate")
        return (local if local is not None else -1.0, success if success is not None else -1.0,
                float(epsilons[index]), -index)
    return sorted(range(len(studies)), key=key, reverse=True)


def recommend(studies: Sequence[dict[str, Any]], epsilons: Sequence[float]) -> int:
    """Index of the most robust candidate (the first of `robustness_order`)."""
    return robustness_order(studies, epsilons)[0]

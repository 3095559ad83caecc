"""Paired differences with a bootstrap interval that resamples clusters, not searches.

The searches of one rim point (its optimiser seeds) share the rim point's difficulty, so they are not
independent samples: resampling them one by one would count three seeds as three rim points and give an
interval too narrow. The cluster bootstrap (Davison and Hinkley 1997, section 3.8; Field and Welsh 2007)
draws whole rim points with replacement, each with all of its searches, and takes the mean difference over
the searches drawn; the interval is the percentile interval of those means.
"""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from typing import Any

import numpy as np

#: Resamples and seed of the study's intervals (fixed, so a comparison is reproducible bit for bit).
RESAMPLES = 2000
SEED = 0
LEVEL = 0.95


def clustered_interval(differences: Sequence[float], clusters: Sequence[Hashable], resamples: int = RESAMPLES,
                       seed: int = SEED, level: float = LEVEL) -> dict[str, Any]:
    """The mean of paired `differences` and its cluster-bootstrap percentile interval.

    `clusters[i]` names the cluster of `differences[i]` (a rim point: (object, rim index)). Each resample
    draws as many clusters as there are, with replacement, and averages the differences of every search
    in them. Returns `mean`, `low`, `high`, `pairs` and `clusters`; with no pairs every figure is None.
    """
    values = np.asarray(differences, dtype=float)
    if values.shape != (len(clusters),):
        raise ValueError(f"{values.size} differences but {len(clusters)} cluster labels")
    if not values.size:
        return {"mean": None, "low": None, "high": None, "pairs": 0, "clusters": 0}
    names = sorted(set(clusters), key=repr)
    index = {name: position for position, name in enumerate(names)}
    members = np.array([index[name] for name in clusters])
    sums = np.bincount(members, weights=values, minlength=len(names))
    counts = np.bincount(members, minlength=len(names)).astype(float)
    draws = np.random.default_rng(seed).integers(0, len(names), size=(resamples, len(names)))
    means = sums[draws].sum(axis=1) / counts[draws].sum(axis=1)
    tail = (1.0 - level) / 2.0
    low, high = np.quantile(means, [tail, 1.0 - tail])
    return {"mean": float(values.mean()), "low": float(low), "high": float(high), "pairs": int(values.size),
            "clusters": len(names)}

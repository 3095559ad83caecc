"""The project's performance claims for BaMSOO at budget 300 on smooth bump functions over SO(3).

Median simple regret below 1e-4, at least 100x below DIRECT and 10x below SOO, and the global maximum's
basin found in at least 80 % of runs. "DIRECT" is Jones' original (scipy `locally_biased=False`): the
measured factor was ~1200x over 40 runs. Against scipy's default, the locally biased DIRECT-L, BaMSOO was
only ~34x below (40 runs; 56x over 6), so that comparison asks 10x. The default suite runs 6 of the
benchmark's runs, the @slow version all 40 (20 instances of each smooth function).
"""

import numpy as np
import pytest

from quatgrasp.bench.functions import SMOOTH_FUNCTIONS
from quatgrasp.bench.runner import run_one

BUDGET = 300
BAMSOO, SOO, DIRECT, DIRECT_L = "bamsoo/so3/longest/quat", "soo/so3/longest", "direct/so3/original", "direct/so3"


def medians(seeds: range) -> dict[str, tuple[float, float]]:
    """Median regret and basin rate per variant over the smooth functions and `seeds`."""
    out = {}
    for variant in (BAMSOO, SOO, DIRECT, DIRECT_L):
        runs = [run_one(f, variant, seed, (BUDGET,)) for f in SMOOTH_FUNCTIONS for seed in seeds]
        out[variant] = (float(np.median([r.regret[0] for r in runs])), float(np.mean([r.basin_found[0] for r in runs])))
    return out


def check_claims(results: dict[str, tuple[float, float]]) -> None:
    bamsoo_regret, bamsoo_basin = results[BAMSOO]
    assert bamsoo_regret < 1e-4
    assert results[DIRECT][0] >= 100 * bamsoo_regret, results
    assert results[DIRECT_L][0] >= 10 * bamsoo_regret, results
    assert results[SOO][0] >= 10 * bamsoo_regret, results
    assert bamsoo_basin >= 0.8


def test_bamsoo_claims_on_smooth_bumps_few_seeds():
    check_claims(medians(range(3)))


@pytest.mark.slow
def test_bamsoo_claims_on_smooth_bumps_many_seeds():
    check_claims(medians(range(20)))

"""BaMSOO's proposals and told values, bit for bit, against sequences recorded from the code of results
version 4 (tests/data/bamsoo_sequences.json; the cases without a screen are those of versions 2 and 3).

The GP's floating-point results feed the UCB comparisons, so a change in its arithmetic (another LAPACK
routine, another summation order, padded matrices) can flip a comparison and change a search; a change of
the optimiser's speed must not. Each case is a search on a test function, asked `batch` proposals at a time:
its digest is the SHA-256 of, per ask, the number of proposals, then per proposal its quaternion as float64
bytes and its value, then of the history (quaternion, value, screened) in recording order. The cases cover
both kernels, both domains and splits, `warp: rank`, `kappa_grid` with refits, trust regions, random
rotations, the forced evaluation, screening, a guide (its model values outgrow the GP buffers the budget
sized), batches of 1 and 4, and budgets 300 and 1,000.

The recorded digests are those of one numpy / scipy / OpenBLAS build on one kind of CPU (the JSON says
which); another build may round differently in its BLAS kernels, in which case every case may differ for
reasons that have nothing to do with the code. Re-record only for an intended results change:
`python tests/test_bamsoo_identity.py --record` (and bump quatgrasp.RESULTS_VERSION).
"""

from __future__ import annotations

import hashlib
import json
import platform
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from quatgrasp.bench.functions import make_function
from quatgrasp.optim import Guide, GuideSettings, create_optimizer

DATA = Path(__file__).parent / "data" / "bamsoo_sequences.json"
GRID = [10.0, 40.0, 160.0, 640.0]

# name -> (function, seed, budget, batch, options, screen threshold or None: a screen that rejects, with
# value -1, every rotation whose f falls below it); the GUIDED cases also have a guide whose model is f
# shifted into the pinch band above 0.2 (the top tenth of bumps3)
CASES: dict[str, tuple[str, int, int, int, dict[str, Any], float | None]] = {
    "default/bumps3/0": ("bumps3", 0, 300, 1, {}, None),
    "default/bumps5/1": ("bumps5", 1, 300, 1, {}, None),
    "default/multimodal/2": ("multimodal", 2, 300, 1, {}, None),
    "default/needle/3": ("needle", 3, 300, 1, {}, None),
    "s3-octree/bumps3/1": ("bumps3", 1, 300, 1, {"domain": "s3", "split": "octree"}, None),
    "s3-longest/multimodal/4": ("multimodal", 4, 300, 1, {"domain": "s3"}, None),
    "chart/bumps5/2": ("bumps5", 2, 300, 1, {"kernel": "chart"}, None),
    "paper/multimodal/0": ("multimodal", 0, 300, 1, {"domain": "s3", "split": "octree", "kernel": "chart"}, None),
    "batch4/bumps3/4": ("bumps3", 4, 300, 4, {}, None),
    "batch4-s3/multimodal/5": ("multimodal", 5, 300, 4, {"domain": "s3"}, None),
    "batch4-chart/needle/1": ("needle", 1, 300, 4, {"kernel": "chart", "domain": "s3"}, None),
    "rank/bumps5/3": ("bumps5", 3, 300, 1, {"warp": "rank"}, None),
    "grid/multimodal/1": ("multimodal", 1, 300, 1, {"kappa_grid": GRID}, None),
    "grid-chart/bumps3/5": ("bumps3", 5, 300, 1, {"kappa_grid": GRID, "kernel": "chart", "refit_every": 10}, None),
    "rank-grid-batch4/needle/2": ("needle", 2, 300, 4, {"warp": "rank", "kappa_grid": GRID}, None),
    "local/bumps3/6": ("bumps3", 6, 300, 1, {"local_every": 2}, None),
    "grid-local/bumps5/7": ("bumps5", 7, 300, 1, {"kappa_grid": GRID, "local_every": 2}, None),
    "explore/multimodal/8": ("multimodal", 8, 300, 1, {"explore_every": 5}, None),
    "forced-octree-hmax/bumps5/4": ("bumps5", 4, 300, 1, {"max_nodes_per_evaluation": 5, "split": "octree",
                                                           "h_max": 6}, None),
    "screen/bumps3/9": ("bumps3", 9, 300, 1, {}, 0.3),
    "screen-rank-grid-batch4/bumps5/5": ("bumps5", 5, 300, 4, {"warp": "rank", "kappa_grid": GRID}, 0.3),
    "guide-screen/bumps3/9": ("bumps3", 9, 300, 1, {}, 0.01),
    "budget1000/bumps3/0": ("bumps3", 0, 1000, 1, {}, None),
    "budget1000-chart-s3/multimodal/1": ("multimodal", 1, 1000, 1, {"kernel": "chart", "domain": "s3"}, None),
    "budget1000-rank-grid-batch4/bumps5/2": ("bumps5", 2, 1000, 4, {"warp": "rank", "kappa_grid": GRID}, None),
}
GUIDED = {"guide-screen/bumps3/9"}


def run_case(name: str) -> tuple[str, int]:
    """The case's digest and the number of values it recorded."""
    function_name, seed, budget, batch, options, threshold = CASES[name]
    f = make_function(function_name, seed)
    screen = None if threshold is None else (lambda q: -1.0 if f(q) < threshold else None)
    guide = Guide(lambda q: f(q) + (3.0 if f(q) > 0.2 else 0.0), GuideSettings()) if name in GUIDED else None
    optimizer = create_optimizer("bamsoo", budget, seed, screen=screen, guide=guide, **options)
    digest = hashlib.sha256()
    while proposals := optimizer.ask(batch):
        digest.update(np.int64(len(proposals)).tobytes())
        for proposal in proposals:
            value = f(proposal.quaternion.copy())
            digest.update(np.ascontiguousarray(proposal.quaternion, dtype=np.float64).tobytes())
            digest.update(np.float64(value).tobytes())
            optimizer.tell(proposal, value)
    for evaluation in optimizer.history:
        digest.update(np.ascontiguousarray(evaluation.quaternion, dtype=np.float64).tobytes())
        digest.update(np.float64(evaluation.value).tobytes())
        digest.update(bytes([evaluation.screened] + ([evaluation.guided] if guide is not None else [])))
    return digest.hexdigest(), len(optimizer.history)


def environment() -> dict[str, str]:
    """What the digests depend on besides the code."""
    import scipy

    blas = np.show_config(mode="dicts").get("Build Dependencies", {}).get("blas", {})
    return {"numpy": np.__version__, "scipy": scipy.__version__, "python": platform.python_version(),
            "machine": platform.machine(), "blas": f"{blas.get('name', '?')} {blas.get('version', '?')}"}


def recorded() -> dict[str, Any]:
    return json.loads(DATA.read_text(encoding="utf-8"))


def test_every_case_is_recorded():
    assert sorted(recorded()["cases"]) == sorted(CASES)


@pytest.mark.parametrize("name", list(CASES))
def test_proposals_and_values_are_bit_for_bit_those_recorded(name):
    data = recorded()
    if data["environment"] != environment():
        pytest.skip(f"recorded with {data['environment']}; this environment is {environment()}")
    expected = data["cases"][name]
    digest, count = run_case(name)
    assert (digest, count) == (expected["sha256"], expected["values"]), (
        f"{name} differs from its recorded sequence (recorded with {data['environment']}, "
        f"now {environment()})")


if __name__ == "__main__" and sys.argv[1:] == ["--record"]:
    cases = {}
    for case in CASES:
        digest, count = run_case(case)
        cases[case] = {"sha256": digest, "values": count}
        print(case, count, digest, flush=True)
    DATA.write_text(json.dumps({"environment": environment(), "cases": cases}, indent=1) + "\n", encoding="utf-8")

"""What blind sampling would find: the rim-grasp rate per simulated grasp of unguided random search, per rim
point, and the share of searches a blind sampler at that rate would end with a rim grasp at each budget.

Unguided random search simulates uniform orientations that pass the collision screen, so the share of its
simulated grasps that are rim grasps (objective >= 3) is, per rim point, the share of collision-free
orientations inside a window of good grasps. A search that draws n such orientations blindly ends with a rim
grasp with probability 1 - (1 - r)^n. Averaged over the rim points this is the rim-grasp share to compare a
search with: a search that learns where the windows are should beat it.

    python scripts/blind_sampling.py runs/fourth --best-known docs/study/fourth/best_known.json
    python scripts/blind_sampling.py runs/a runs/b --best-known a.json --best-known b.json --budgets 150,300
    python scripts/blind_sampling.py runs/fourth --json          # without yardsticks; JSON on stdout

Sweep folders and best-known files pair up as in `quatgrasp study` (several folders: one file each, objects
named `folder/object`). A rim point counts when the best-known search or any search of the sweeps found a rim
grasp there (the study's feasible rim points) and unguided random search simulated grasps there; its draws
are pooled over seeds and budgets. Pans are the objects whose name starts with "pan". tests/test_scripts_study.py
runs it on a tiny sweep.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:  # run as a script from a checkout: import the checkout's package
    sys.path.insert(0, str(ROOT))

from quatgrasp.errors import InputError  # noqa: E402
from quatgrasp.records import BestKnownPoint  # noqa: E402
from quatgrasp.sim.objective import is_rim_grasp  # noqa: E402
from quatgrasp.study.comparison import pooled_searches  # noqa: E402
from quatgrasp.study.criteria import feasible_rim_points  # noqa: E402
from quatgrasp.study.tables import RimSearch  # noqa: E402

BUDGETS = (60, 150, 300, 600, 1000)


def is_pan(object_name: str) -> bool:
    """Whether an object (possibly `folder/object`) is a pan."""
    return object_name.split("/")[-1].startswith("pan")


def window_rates(searches: Iterable[RimSearch], best_known: dict[tuple[str, int], BestKnownPoint]
                 ) -> dict[tuple[str, int], tuple[int, int]]:
    """Per feasible rim point (object, rim index): (rim grasps, simulated grasps) of unguided random search."""
    searches = list(searches)
    feasible = feasible_rim_points(searches, best_known)
    counts: dict[tuple[str, int], tuple[int, int]] = {}
    for search in searches:
        key = (search.object, search.rim_index)
        if search.algorithm != "random" or search.guided or key not in feasible:
            continue
        hits, simulated = counts.get(key, (0, 0))
        counts[key] = (hits + int(np.sum(is_rim_grasp(search.objectives))), simulated + int(search.objectives.size))
    return dict(sorted(counts.items()))


def expected_found(rates: Sequence[float], budget: int) -> float | None:
    """The mean over rim points of 1 - (1 - r)^budget: the share of blind searches that find a rim grasp."""
    return float(np.mean(1.0 - (1.0 - np.asarray(rates, dtype=float)) ** budget)) if len(rates) else None


def summary(counts: dict[tuple[str, int], tuple[int, int]], budgets: Sequence[int] = BUDGETS) -> dict:
    """The rates and the blind expectation per budget, over every rim point and over the pans'."""
    rates = {key: hits / simulated for key, (hits, simulated) in counts.items() if simulated}
    pans = [rate for (name, _), rate in rates.items() if is_pan(name)]
    every = list(rates.values())
    return {
        "rim_points": len(every), "pan_rim_points": len(pans),
        "median_rate": float(np.median(every)) if every else None,
        "median_pan_rate": float(np.median(pans)) if pans else None,
        "found": {str(b): {"all": expected_found(every, b), "pans": expected_found(pans, b)} for b in budgets},
        "points": [{"object": name, "rim_index": rim, "rim_grasps": counts[(name, rim)][0],
                    "simulated": counts[(name, rim)][1], "rate": rate} for (name, rim), rate in rates.items()],
    }


def _percent(value: float | None) -> str:
    return "-" if value is None else f"{value:.1%}"


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweep_dirs", nargs="+", type=Path, help="sweep folders, e.g. runs/fourth")
    parser.add_argument("--best-known", action="append", type=Path, default=[],
                        help="a best-known file (one per folder when several folders are given)")
    parser.add_argument("--budgets", default=",".join(map(str, BUDGETS)), help="comma-separated budgets")
    parser.add_argument("--json", action="store_true", help="print the summary as JSON")
    args = parser.parse_args(argv)
    try:
        budgets = [int(part) for part in args.budgets.split(",") if part.strip()]
        searches, best_known, _ = pooled_searches(args.sweep_dirs, args.best_known)
    except (InputError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    result = summary(window_rates(searches, best_known), budgets)
    if args.json:
        print(json.dumps(result, indent=1))
        return 0
    if not result["rim_points"]:
        print("no feasible rim point with unguided random-search grasps")
        return 0
    print(f"{result['rim_points']} rim points ({result['pan_rim_points']} on pans): median rim-grasp rate "
          f"{_percent(result['median_rate'])} per simulated grasp (pans {_percent(result['median_pan_rate'])})")
    for budget, found in result["found"].items():
        print(f"{budget}: a blind search ends with a rim grasp on {_percent(found['all'])} of searches "
              f"(pans {_percent(found['pans'])})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

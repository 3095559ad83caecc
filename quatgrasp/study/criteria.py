"""The study's judgement: per-search scores against the yardsticks, paired comparisons, and the criteria.

Every search (one rim point of one run: object, rim index, optimiser seed, method) is scored on
  (1) its recommended grasp's local success under perturbation (the run's 50-trial study), and whether
      that reaches R* - `ROBUST_TOLERANCE` (R*: the best-known file's best local success at that point);
  (2) whether its best grasp is a rim grasp (objective >= 3: a local, undisturbed success), at which
      simulated grasp it found its first one, what share of its simulated grasps are rim grasps, and how
      many distinct windows (rim grasps at least 10 degrees apart) it found;
  (3) the epsilon of its best grasp after half its budget and after all of it (simulated grasps only,
      screened ones do not count), as a share of the best-known epsilon: 0 when the best so far is not a
      rim grasp, a negative epsilon counting as 0;
  (4) per object, how many of its rim points have a rim grasp with epsilon > 0 in the median seed (of an
      even number of seeds the lower middle one), among the points where the best-known search found one.
A rim point is *feasible* when the best-known search or any search of the study found a rim grasp there;
the rim-grasp shares count the searches at feasible rim points (the others are reported apart).
The base method (BaMSOO at its defaults) is paired with each peer at its own budget on the same (object,
rim point, seed); the intervals are `quatgrasp.study.bootstrap`'s, resampling rim points. The yardstick of
finding is unguided random search at the base's budget: the base must find its first window in a fifth of
random search's simulated grasps (median), and twice its distinct windows (mean).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from quatgrasp.records import BestKnownPoint
from quatgrasp.sim.objective import RIM_GRASP_OBJECTIVE, is_rim_grasp
from quatgrasp.study.bootstrap import LEVEL, RESAMPLES, SEED, clustered_interval
from quatgrasp.study.tables import RimSearch, known_entry

#: How far below R* a recommended grasp's local success may be and still count as reaching it.
ROBUST_TOLERANCE = 0.05
#: The criteria: shares of the base method's searches, and rim points per object.
ROBUST_SHARE_NEEDED = 0.80
RIM_GRASP_SHARE_NEEDED = 0.98
PAN_RIM_GRASP_SHARE_NEEDED = 0.95  # on the objects whose name starts with "pan"
POINTS_PER_OBJECT_NEEDED = 4
#: Against unguided random search at the same budget: first window at most 1/FIRST_WINDOW_RATIO of its
#: simulated grasps (medians), at least WINDOWS_RATIO times its distinct windows (means).
FIRST_WINDOW_RATIO = 5.0
WINDOWS_RATIO = 2.0
#: The paired metrics, in table order: (key, title). The criteria pair on local success and rim grasp.
PAIRED_METRICS = (("local_success", "local success"), ("reaches_robust", f"reaches R* - {ROBUST_TOLERANCE:g}"),
                  ("rim_grasp", "rim grasp"), ("windows", "windows"), ("rim_grasp_share", "rim grasps per sim"),
                  ("epsilon_share_half", "eps share, half budget"), ("epsilon_share_full", "eps share, full budget"))


@dataclass(frozen=True)
class SearchScore:
    """One search's scores (module docstring), as comparison.json's `searches` lists them; a score is None
    where its yardstick or the search's study is missing."""

    object: str
    rim_index: int
    seed: int
    method: str
    algorithm: str  # the optimiser behind the method's label
    guided: bool  # led by the kinematic guide
    budget: int
    feasible: bool  # the best-known search or some search of the study found a rim grasp at this rim point
    local_success: float | None  # the recommended grasp's local success
    robust_yardstick: float | None  # R* at this rim point
    reaches_robust: float | None  # 1.0 when local_success >= R* - ROBUST_TOLERANCE, else 0.0
    rim_grasp: float  # 1.0 when the best grasp is a rim grasp
    first_rim_grasp: int | None  # the simulated grasp (1-based) that was the first rim grasp
    windows: int  # distinct rim grasps, at least 10 degrees apart
    rim_grasp_share: float  # rim grasps per simulated grasp
    rim_epsilon: float  # the best grasp's epsilon if it is a rim grasp with epsilon > 0, else 0
    epsilon_share_half: float | None  # rim_epsilon after half the budget / the best-known epsilon
    epsilon_share_full: float | None
    known_rim_grasp: bool  # the best-known search found a rim grasp with epsilon > 0
    kinematic_evaluations: int  # orientations the guide put to the kinematic model


@dataclass(frozen=True)
class Yardstick:
    """A rim point's yardsticks, as comparison.json's `yardsticks` lists them."""

    object: str
    rim_index: int
    best_objective: float
    best_epsilon: float
    robust_local_success: float | None  # R*
    robust_candidates: int  # the rim grasps measured for R*


def known_rim_epsilon(entry: BestKnownPoint | None) -> float | None:
    """The best-known epsilon a search's is a share of: that of a rim grasp with epsilon > 0, else None."""
    if entry is None or entry.best_objective < RIM_GRASP_OBJECTIVE or not entry.best_epsilon > 0:
        return None
    return float(entry.best_epsilon)


def rim_epsilon(search: RimSearch, evaluations: int | None = None) -> float:
    """The epsilon of the best grasp among the first `evaluations` (all by default) if it is a rim grasp
    with epsilon > 0, else 0: what the search has of the yardstick's kind of grasp."""
    objectives = search.objectives[:evaluations]
    best = int(np.argmax(objectives))
    return max(float(search.epsilons[best]), 0.0) if objectives[best] >= RIM_GRASP_OBJECTIVE else 0.0


def score_search(search: RimSearch, entry: BestKnownPoint | None, feasible: bool) -> SearchScore:
    """One search's scores (module docstring) against its rim point's best-known `entry` (None: none);
    `feasible`: whether its rim point is."""
    robust = None if entry is None else entry.robust_local_success
    known = known_rim_epsilon(entry)
    half = max(1, search.budget // 2)
    rim_grasps = is_rim_grasp(search.objectives)
    return SearchScore(
        object=search.object, rim_index=search.rim_index, seed=search.seed, method=search.method,
        algorithm=search.algorithm, guided=search.guided, budget=search.budget, feasible=feasible,
        local_success=search.local_success,
        robust_yardstick=robust,
        reaches_robust=(None if robust is None or search.local_success is None
                        else float(search.local_success >= robust - ROBUST_TOLERANCE)),
        rim_grasp=float(search.objectives.max() >= RIM_GRASP_OBJECTIVE),
        first_rim_grasp=search.first(rim_grasps), windows=search.windows(),
        rim_grasp_share=float(np.mean(rim_grasps)),
        rim_epsilon=rim_epsilon(search),
        epsilon_share_half=None if known is None else rim_epsilon(search, half) / known,
        epsilon_share_full=None if known is None else rim_epsilon(search) / known,
        known_rim_grasp=known is not None, kinematic_evaluations=search.kinematic_evaluations)


def _mean(values: Sequence[float | None]) -> float | None:
    present = [value for value in values if value is not None]
    return float(np.mean(present)) if present else None


def _median_first(members: Sequence[SearchScore]) -> float | None:
    """The median simulated grasp of the first rim grasp; a search without one counts as budget + 1 (it
    would have needed more), so that missing windows weigh against a method rather than dropping out."""
    firsts = [score.first_rim_grasp if score.first_rim_grasp is not None else score.budget + 1 for score in members]
    return float(np.median(firsts)) if firsts else None


def method_rows(scores: Sequence[SearchScore]) -> list[dict[str, Any]]:
    """Per method over every object: searches, the mean of each score (over the searches that have it), the
    rim-grasp share at feasible rim points, the median first rim grasp and the kinematic model's share."""
    rows = []
    for method in sorted({score.method for score in scores}):
        members = [score for score in scores if score.method == method]
        feasible = [score for score in members if score.feasible]
        rows.append({"method": method, "searches": len(members), "feasible": len(feasible),
                     "with_robust_yardstick": sum(score.reaches_robust is not None for score in members),
                     **{key: _mean([getattr(score, key) for score in members]) for key, _ in PAIRED_METRICS},
                     "rim_grasp_feasible": _mean([score.rim_grasp for score in feasible]),
                     "median_first_rim_grasp": _median_first(feasible),
                     "kinematic_evaluations": _mean([float(score.kinematic_evaluations) for score in members])})
    return rows


def paired_rows(scores: Sequence[SearchScore], base: str) -> list[dict[str, Any]]:
    """Per peer of `base` at the base's budget: each metric's mean difference base - peer over the (object,
    rim point, seed) both searched and both have the metric for, with its rim-point-clustered bootstrap
    interval; `guided` says whether the peer was led by the kinematic guide."""
    by_method: dict[str, dict[tuple[str, int, int], SearchScore]] = {}
    for score in scores:
        by_method.setdefault(score.method, {})[(score.object, score.rim_index, score.seed)] = score
    base_scores = by_method.get(base, {})
    budget = next(iter(base_scores.values())).budget if base_scores else None
    rows = []
    for peer in sorted(method for method in by_method if method != base):
        theirs_all = by_method[peer]
        if next(iter(theirs_all.values())).budget != budget:
            continue
        row: dict[str, Any] = {"peer": peer, "guided": next(iter(theirs_all.values())).guided}
        for key, _ in PAIRED_METRICS:
            pairs = [(getattr(mine, key) - getattr(theirs, key), search[:2])
                     for search, mine in sorted(base_scores.items())
                     if (theirs := theirs_all.get(search)) is not None
                     and getattr(mine, key) is not None and getattr(theirs, key) is not None]
            row[key] = clustered_interval([diff for diff, _ in pairs], [cluster for _, cluster in pairs])
        rows.append(row)
    return rows


def object_rows(scores: Sequence[SearchScore]) -> list[dict[str, Any]]:
    """Per object and method: of the rim points where the best-known search or any search found a rim grasp
    with epsilon > 0, how many have one in the method's median seed."""
    rows = []
    for object_name in sorted({score.object for score in scores}):
        mine = [score for score in scores if score.object == object_name]
        eligible = sorted({score.rim_index for score in mine if score.known_rim_grasp or score.rim_epsilon > 0})
        points = sorted({score.rim_index for score in mine})
        row: dict[str, Any] = {"object": object_name, "rim_points": len(points), "eligible": len(eligible),
                               "needed": min(POINTS_PER_OBJECT_NEEDED, len(eligible)), "methods": {}}
        for method in sorted({score.method for score in mine}):
            held = 0
            for rim_index in eligible:
                values = sorted(score.rim_epsilon for score in mine
                                if score.method == method and score.rim_index == rim_index)
                held += bool(values) and values[(len(values) - 1) // 2] > 0
            row["methods"][method] = held
        rows.append(row)
    return rows


def _criterion(name: str, text: str, value: float | None, needed: float, detail: str, form: str,
               passed: bool | None = None) -> dict[str, Any]:
    """One criterion; `form` says how its value and need read ("share", "ratio", "count" or "bound"); it
    passes when value >= needed unless `passed` says otherwise."""
    if passed is None and value is not None:
        passed = bool(value >= needed)
    return {"name": name, "text": text, "value": value, "needed": needed, "passed": passed, "detail": detail,
            "form": form}


def _share(values: Sequence[float]) -> float | None:
    return float(np.mean(values)) if values else None


def reference_method(scores: Sequence[SearchScore], budget: int) -> str | None:
    """The yardstick of finding: the label of unguided random search at `budget`, None if the study has none."""
    labels = sorted({score.method for score in scores
                     if score.algorithm == "random" and not score.guided and score.budget == budget})
    return labels[0] if labels else None


def criteria(scores: Sequence[SearchScore], paired: Sequence[dict[str, Any]], objects: Sequence[dict[str, Any]],
             base: str) -> list[dict[str, Any]]:
    """The study's criteria for `base`, each with its value, what it needs and pass / fail (None: no data)."""
    mine = [score for score in scores if score.method == base]
    budget = mine[0].budget if mine else 0
    feasible = [score for score in mine if score.feasible]
    robust = [score.reaches_robust for score in mine if score.reaches_robust is not None]
    rim = [score.rim_grasp for score in feasible]
    pans = [score.rim_grasp for score in feasible if score.object.split("/")[-1].startswith("pan")]
    found = [
        _criterion("reaches_robust", f"{base}'s recommended grasp holds locally at least R* - "
                   f"{ROBUST_TOLERANCE:g} on at least {ROBUST_SHARE_NEEDED:.0%} of its searches",
                   _share(robust), ROBUST_SHARE_NEEDED,
                   f"{int(sum(robust))} of {len(robust)} searches (those at rim points with an R*)", "share"),
        _criterion("rim_grasp", f"{base} ends with a rim grasp on at least {RIM_GRASP_SHARE_NEEDED:.0%} of its "
                   "searches at feasible rim points", _share(rim), RIM_GRASP_SHARE_NEEDED,
                   f"{int(sum(rim))} of {len(rim)} searches ({len(mine) - len(feasible)} at rim points where "
                   "no search found one)", "share"),
    ]
    if pans:
        found.append(_criterion("rim_grasp:pans", f"{base} ends with a rim grasp on at least "
                                f"{PAN_RIM_GRASP_SHARE_NEEDED:.0%} of its searches on the pans", _share(pans),
                                PAN_RIM_GRASP_SHARE_NEEDED, f"{int(sum(pans))} of {len(pans)} searches", "share"))
    reference = reference_method(scores, budget)
    if reference is not None and reference != base:
        theirs = [score for score in scores if score.method == reference and score.feasible]
        mine_first, their_first = _median_first(feasible), _median_first(theirs)
        found.append(_criterion(
            "first_window", f"{base} finds its first rim grasp within a {FIRST_WINDOW_RATIO:g}th of the simulated "
            f"grasps unguided random search needs (medians, feasible rim points)",
            None if not mine_first or their_first is None else their_first / mine_first, FIRST_WINDOW_RATIO,
            f"median {_cell(mine_first, '{:.0f}')} against {reference}'s {_cell(their_first, '{:.0f}')}", "ratio"))
        mine_windows = _mean([float(score.windows) for score in mine])
        their_windows = _mean([float(score.windows) for score in scores if score.method == reference])
        found.append(_criterion(
            "windows", f"{base} finds at least {WINDOWS_RATIO:g}x the distinct windows (rim grasps 10 degrees "
            "apart) of unguided random search (means)",
            None if mine_windows is None or not their_windows else mine_windows / their_windows, WINDOWS_RATIO,
            f"{_cell(mine_windows, '{:.2f}')} against {reference}'s {_cell(their_windows, '{:.2f}')}", "ratio"))
        short = sorted({score.budget for score in scores if score.algorithm == mine[0].algorithm
                        and score.guided == mine[0].guided and score.budget < budget})
        if short:
            label = base.rsplit("@", 1)[0] + f"@{short[0]}"
            quick = [score.rim_grasp for score in scores if score.method == label and score.feasible]
            their_rim = [score.rim_grasp for score in theirs]
            found.append(_criterion(
                "short_budget", f"{label} ends with a rim grasp at least as often as {reference} (feasible rim "
                "points)", _share(quick), _share(their_rim) if their_rim else float("inf"),
                f"{int(sum(quick))} of {len(quick)} against {int(sum(their_rim))} of {len(their_rim)}", "share"))
    for row in objects:
        held = row["methods"].get(base)
        found.append(_criterion(
            f"points:{row['object']}", f"{row['object']}: {base} has a rim grasp with eps > 0 in the median "
            f"seed at {POINTS_PER_OBJECT_NEEDED} of the rim points where one was found (all when fewer)",
            None if held is None or not row["eligible"] else float(held), float(row["needed"]),
            f"{held} of {row['eligible']} rim points (of {row['rim_points']})", "count"))
    for row in paired:
        intervals = [row["local_success"], row["rim_grasp"]]
        lows, highs = [interval["low"] for interval in intervals], [interval["high"] for interval in intervals]
        if row["guided"]:  # a guided peer: not behind it (no interval entirely below zero)
            found.append(_criterion(
                f"level:{row['peer']}", f"{base} not behind {row['peer']} on local success or on rim grasps "
                f"(neither paired {LEVEL:.0%} interval below zero)", None if None in highs else min(highs), 0.0,
                "upper bounds: local success {}, rim grasp {}".format(*(
                    "-" if high is None else f"{high:+.3f}" for high in highs)), "bound"))
            continue
        found.append(_criterion(
            f"ahead:{row['peer']}", f"{base} ahead of {row['peer']} on local success and on rim grasps, both "
            f"paired {LEVEL:.0%} intervals above zero", None if None in lows else min(lows), 0.0,
            "lower bounds: local success {}, rim grasp {}".format(*(
                "-" if low is None else f"{low:+.3f}" for low in lows)), "bound",
            passed=None if None in lows else bool(min(lows) > 0)))
    return found


def yardstick_rows(best_known: dict[tuple[str, int], BestKnownPoint],
                   searches: Sequence[RimSearch]) -> list[Yardstick]:
    """The yardsticks of the rim points the searches searched: best-known objective and epsilon, and R*."""
    keys = sorted({(search.object, search.rim_index) for search in searches})
    return [Yardstick(object=name, rim_index=rim, best_objective=entry.best_objective,
                      best_epsilon=entry.best_epsilon, robust_local_success=entry.robust_local_success,
                      robust_candidates=len(entry.robust_candidates or ()))
            for name, rim in keys if (entry := best_known.get((name, rim))) is not None]


def feasible_rim_points(searches: Sequence[RimSearch], best_known: dict[tuple[str, int], BestKnownPoint]
                        ) -> set[tuple[str, int]]:
    """The (object, rim index) pairs where the best-known search or any of `searches` found a rim grasp."""
    feasible = {(search.object, search.rim_index) for search in searches
                if search.objectives.size and search.objectives.max() >= RIM_GRASP_OBJECTIVE}
    feasible |= {key for key, entry in best_known.items() if entry.best_objective >= RIM_GRASP_OBJECTIVE}
    return feasible


def judgement(searches: Sequence[RimSearch], best_known: dict[tuple[str, int], BestKnownPoint],
              base: str) -> dict[str, Any]:
    """Everything comparison.json holds of the study's protocol: scores, tables and criteria (the scores
    and the yardsticks as dataclasses: `comparison.write_study` writes them as objects of their fields)."""
    feasible = feasible_rim_points(searches, best_known)
    scores = [score_search(search, known_entry(search, best_known), (search.object, search.rim_index) in feasible)
              for search in searches]
    paired = paired_rows(scores, base)
    objects = object_rows(scores)
    verdicts = criteria(scores, paired, objects, base)
    return {"base": base, "bootstrap": {"resamples": RESAMPLES, "seed": SEED, "level": LEVEL, "cluster": "rim point"},
            "robust_tolerance": ROBUST_TOLERANCE, "criteria": verdicts,
            "passed": all(verdict["passed"] is True for verdict in verdicts),
            "methods": method_rows(scores), "paired": paired, "objects": objects,
            "yardsticks": yardstick_rows(best_known, searches), "searches": scores}


def _cell(value: float | None, form: str) -> str:
    return "-" if value is None else form.format(value)


def _interval(interval: dict[str, Any]) -> str:
    if interval["mean"] is None:
        return "-"
    return f"{interval['mean']:+.3f} [{interval['low']:+.3f}, {interval['high']:+.3f}]"


def judgement_markdown(result: dict[str, Any], half: int, full: int) -> str:
    """The criteria and the protocol's tables as Markdown (half and full: the budgets of metric 3)."""
    base = result["base"]
    verdict = {True: "**pass**", False: "**fail**", None: "n/a"}
    lines = [f"**Verdict: {'pass' if result['passed'] else 'fail'}** (every criterion must pass).", "",
             "| criterion | value | needs | verdict | detail |", "|---|---|---|---|---|"]
    formats = {"share": ("{:.0%}", ">= {:.0%}"), "ratio": ("{:.1f}x", ">= {:g}x"), "count": ("{:.0f}", ">= {:.0f}"),
               "bound": ("{:+.3f}", None)}
    for item in result["criteria"]:
        value_form, need_form = formats[item["form"]]
        if need_form is None:  # an interval bound: ahead needs the lower one above 0, level the upper one not below
            needs = "> 0" if item["name"].startswith("ahead:") else ">= 0"
        else:
            needs = need_form.format(item["needed"])
        lines.append(f"| {item['text']} | {_cell(item['value'], value_form)} | {needs} | {verdict[item['passed']]} | "
                     f"{item['detail']} |")
    titles = [title.replace("half budget", f"{half}").replace("full budget", f"{full}") for _, title in PAIRED_METRICS]
    lines += ["", "Per method, all objects (means over searches; eps share at "
              f"{half} and {full} simulated grasps):", "",
              "| method | searches | with R* | " + " | ".join(titles)
              + " | rim grasp, feasible | median 1st rim grasp | kinematic evaluations |",
              "|---" * (6 + len(titles)) + "|"]
    for row in result["methods"]:
        cells = [_cell(row[key], "{:.0%}" if key in ("reaches_robust", "rim_grasp") else "{:.3f}")
                 for key, _ in PAIRED_METRICS]
        cells += [f"{_cell(row['rim_grasp_feasible'], '{:.0%}')} of {row['feasible']}",
                  _cell(row["median_first_rim_grasp"], "{:.0f}"), _cell(row["kinematic_evaluations"], "{:.0f}")]
        lines.append(f"| {row['method']} | {row['searches']} | {row['with_robust_yardstick']} | " + " | ".join(cells) + " |")
    bootstrap = result["bootstrap"]
    lines += ["", f"Paired against {base} ({base} minus peer, same object, rim point and seed; mean "
              f"[{bootstrap['level']:.0%} interval], {bootstrap['resamples']} bootstrap resamples of rim points, "
              f"seed {bootstrap['seed']}):", "",
              "| peer | pairs | " + " | ".join(titles) + " |", "|---" * (2 + len(titles)) + "|"]
    for row in result["paired"]:
        cells = [_interval(row[key]) for key, _ in PAIRED_METRICS]
        lines.append(f"| {row['peer']} | {row['rim_grasp']['pairs']} | " + " | ".join(cells) + " |")
    methods = sorted({method for row in result["objects"] for method in row["methods"]})
    lines += ["", "Rim points with a rim grasp of eps > 0 in the median seed, of those with a best-known one:",
              "", "| object | best known has one | " + " | ".join(methods) + " |", "|---" * (2 + len(methods)) + "|"]
    for row in result["objects"]:
        cells = [str(row["methods"].get(method, "-")) for method in methods]
        lines.append(f"| {row['object']} | {row['eligible']} of {row['rim_points']} | " + " | ".join(cells) + " |")
    lines += ["", "The yardsticks (R*: best local success of the best-known search's top distinct rim grasps):", "",
              "| object | rim | best-known objective | best-known eps | R* | rim grasps measured for R* |",
              "|---|---|---|---|---|---|"]
    for row in result["yardsticks"]:
        lines.append(f"| {row.object} | {row.rim_index} | {row.best_objective:.4f} | {row.best_epsilon:.4f} | "
                     f"{_cell(row.robust_local_success, '{:.2f}')} | {row.robust_candidates} |")
    return "\n".join(lines) + "\n"

"""Replay the answer stage of logged searches under other settings: what a change of `robustness` would have
recommended, without simulating the searches again.

Each rim point's logged search (a run folder's evaluations.mcap) is handed to the answer stage
(`quatgrasp.analysis.answer`) with the run's own `robustness` settings, changed by `--set`, and with
`--race-seed-shift` another race seed; the stage's simulations run afresh (one process per run folder).
Only finished runs are replayed. Every setting's study of its recommended grasp is on the same draws (the
study's seed is the search's), so two replays of the same searches compare paired. The race's draws are
not: the race seed alone moves a pooled local success by a few hundredths, so replay a setting under
several shifts before you believe it.
`--fresh` re-studies each recommended grasp on other draws as well (50 trials, seed + 7,777,777), to check
the stage's own figure.

    python scripts/replay_answers.py runs/dev_race --out base.json
    python scripts/replay_answers.py runs/dev_race --set robustness.turn_trials=0 --race-seed-shift 17 --out b.json
    python scripts/replay_answers.py --compare b.json base.json       # b minus base, paired per search
    python scripts/replay_answers.py runs/fourth --runs "*optimizer-bamsoo_budget-300*" --out test.json

A replay with the run's own settings and no shift repeats the logged answers exactly (tests/test_scripts_answer.py
runs it on a tiny sweep and checks that).
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from quatgrasp.errors import InputError  # noqa: E402

#: The fresh study's seed offset and trials (`--fresh`).
FRESH_SEED_OFFSET = 7_777_777
FRESH_TRIALS = 50


def changed_section(section: dict[str, Any], settings: list[str]) -> dict[str, Any]:
    """The run's `robustness` section with `robustness.KEY=VALUE` (or `robustness.race.KEY=VALUE`) applied,
    checked by the config's own validation."""
    from quatgrasp.experiment.config import ConfigError, RobustnessConfig, apply_overrides

    for setting in settings:
        if not setting.startswith("robustness."):
            raise InputError(f"--set {setting!r}: expected robustness.KEY=VALUE")
    try:
        changed = apply_overrides({"robustness": section}, settings)["robustness"]
    except ConfigError as error:  # the config's own --set parsing, one line per bad setting
        raise InputError(str(error).splitlines()[0]) from None
    try:
        return RobustnessConfig(**changed).model_dump()
    except Exception as error:  # pydantic's ValidationError: one line for the user
        raise InputError(f"--set: {str(error).splitlines()[-1].strip()}") from None


def replay_run(folder: str, settings: list[str], shift: int, fresh: bool) -> list[dict[str, Any]]:
    """Every rim point's answer of one run folder replayed; one row per rim point that had candidates."""
    import yaml

    from quatgrasp.analysis.answer import AnswerSettings, AnswerStage
    from quatgrasp.analysis.robustness import perturbation_trials
    from quatgrasp.analysis.work import answer
    from quatgrasp.experiment.log import read_evaluations
    from quatgrasp.experiment.problem import grasp_problem
    from quatgrasp.objects import rim_points_from_config

    run = Path(folder)
    config = yaml.safe_load((run / "config.yaml").read_text(encoding="utf-8"))
    section = changed_section(config["robustness"], settings)
    stage_settings = AnswerSettings.from_config(section)
    problem = grasp_problem(run / "config.yaml", rim=0)
    simulator = problem.simulator
    points = rim_points_from_config(problem.config["rim_points"], simulator.obj)
    seed = int(config["optimizer"]["seed"])
    records, _ = read_evaluations(run / "evaluations.mcap")
    rows = []
    for rim_index, point in enumerate(points):
        stage = AnswerStage(stage_settings, rim_index, point, [r for r in records if r.rim_index == rim_index], seed)
        stage.race_seed += shift
        generator = stage.run()
        try:
            requests = next(generator)
            while True:
                requests = generator.send([answer(request, simulator) for request in requests])
        except StopIteration as stop:
            record = stop.value
        if record is None:
            continue
        row = {"run": run.name, "object": config["name"], "seed": seed, "rim_index": rim_index,
               "local_success": record.study.local_success_rate, "simulations": record.simulations,
               "quaternion": list(record.chosen.quaternion)}
        if fresh:
            trials = perturbation_trials(simulator, np.asarray(point), np.asarray(record.chosen.quaternion),
                                         trials=FRESH_TRIALS, seed=seed + FRESH_SEED_OFFSET,
                                         **{key: section[key] for key in ("position_noise", "angle_noise_deg",
                                                                          "friction_scale")})
            row["fresh_local_success"] = float(np.mean([t.local_success for t in trials.samples()]))
        rows.append(row)
    return rows


def replay(sweep: Path, settings: list[str], shift: int = 0, fresh: bool = False, jobs: int = 2,
           runs: str = "*") -> list[dict]:
    """Every run folder of a sweep folder whose name matches the glob `runs` (or one run folder) replayed."""
    folders = [sweep] if (sweep / "evaluations.mcap").is_file() else sorted(
        path.parent for path in sweep.glob(f"{runs}/evaluations.mcap"))
    folders = [folder for folder in folders if _finished(folder)]
    if not folders:
        raise InputError(f"{sweep}: no finished run folder (summary.json complete) matching {runs!r}")
    changed_section(_first_section(folders[0]), settings)  # a bad --set fails here, before any work
    arguments = ([str(f) for f in folders], [settings] * len(folders), [shift] * len(folders), [fresh] * len(folders))
    if jobs <= 1:
        return [row for part in map(replay_run, *arguments) for row in part]
    with ProcessPoolExecutor(jobs) as pool:
        return [row for part in pool.map(replay_run, *arguments) for row in part]


def _finished(folder: Path) -> bool:
    """Whether a run folder's summary says its run is complete (a running or killed run is left out)."""
    try:
        return bool(json.loads((folder / "summary.json").read_text(encoding="utf-8")).get("complete"))
    except (OSError, ValueError):
        return False


def _first_section(folder: Path) -> dict[str, Any]:
    import yaml

    return yaml.safe_load((folder / "config.yaml").read_text(encoding="utf-8"))["robustness"]


def compare(new: list[dict], base: list[dict], key: str = "local_success") -> dict[str, Any]:
    """`key` of `new` minus `base`, paired per search (object, seed, rim point), with the study's cluster
    bootstrap interval over rim points."""
    from quatgrasp.study.bootstrap import clustered_interval

    before = {(r["object"], r["seed"], r["rim_index"]): r for r in base}
    pairs = [(r, before[(r["object"], r["seed"], r["rim_index"])]) for r in new
             if (r["object"], r["seed"], r["rim_index"]) in before and r.get(key) is not None]
    interval = clustered_interval([a[key] - b[key] for a, b in pairs],
                                  [(a["object"], a["rim_index"]) for a, _ in pairs])
    return {"new": float(np.mean([a[key] for a, _ in pairs])) if pairs else None,
            "base": float(np.mean([b[key] for _, b in pairs])) if pairs else None,
            "new_simulations_median": float(np.median([a["simulations"] for a, _ in pairs])) if pairs else None,
            **interval}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("sweep", nargs="?", type=Path, help="a sweep folder (or one run folder) to replay")
    parser.add_argument("--set", dest="settings", action="append", default=[], metavar="robustness.KEY=VALUE")
    parser.add_argument("--race-seed-shift", type=int, default=0, help="added to every race seed")
    parser.add_argument("--fresh", action="store_true", help="also study each recommended grasp on other draws")
    parser.add_argument("--runs", default="*", help="only the run folders whose name matches this glob")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", type=Path, help="write the rows here (JSON)")
    parser.add_argument("--compare", nargs=2, type=Path, metavar=("NEW", "BASE"), help="pair two replays")
    parser.add_argument("--key", default="local_success", choices=["local_success", "fresh_local_success"])
    args = parser.parse_args(argv)
    try:
        if args.compare:
            new, base = (json.loads(path.read_text(encoding="utf-8")) for path in args.compare)
            result = compare(new, base, args.key)
            print(json.dumps(result))
            return 0
        if args.sweep is None:
            raise InputError("give a sweep folder to replay, or --compare NEW BASE")
        os.environ.setdefault("MUJOCO_GL", "egl")
        rows = replay(args.sweep, args.settings, args.race_seed_shift, args.fresh, args.jobs, args.runs)
    except (InputError, OSError, ValueError) as error:
        print(f"error: {error}", file=sys.stderr)
        return 2
    if args.out:
        args.out.write_text(json.dumps(rows) + "\n", encoding="utf-8")
    rates = [r["local_success"] for r in rows if r["local_success"] is not None]
    print(f"{len(rows)} answers replayed: local success {np.mean(rates):.3f}, simulated grasps per rim point "
          f"median {np.median([r['simulations'] for r in rows]):.0f}" if rows else "no answer to replay")
    return 0


if __name__ == "__main__":
    sys.exit(main())

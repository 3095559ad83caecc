"""`quatgrasp bench`: the optimiser benchmark as a command, printing a table and writing CSV + JSON."""

from __future__ import annotations

import csv
import json
import os
import platform
import time
from dataclasses import asdict
from pathlib import Path
from typing import Annotated, Any, Optional

import typer

from quatgrasp.errors import InputError


def _names(text: Optional[str]) -> list[str] | None:
    return [part.strip() for part in text.split(",") if part.strip()] if text else None


def _integers(text: str, what: str) -> list[int]:
    try:
        values = [int(part) for part in text.split(",") if part.strip()]
    except ValueError:
        raise InputError(f"{what}: expected comma-separated positive integers, got '{text}'") from None
    if any(value < 1 for value in values):
        raise InputError(f"{what}: expected positive integers, got '{text}'")
    return values


def print_table(rows: list[dict[str, Any]], budgets: list[int]) -> None:
    """Median regret per budget, basin rate and overhead at the largest budget, one row per variant."""
    from rich.console import Console
    from rich.table import Table

    from quatgrasp.bench.functions import FUNCTIONS
    from quatgrasp.bench.runner import VARIANTS

    largest = max(budgets)
    table = Table(title="median simple regret f* - f+ (basin: share of runs above every other local maximum)")
    for column in ["function", "variant", *[f"regret@{b}" for b in budgets], f"basin@{largest}",
                   f"overhead ms/eval@{largest}", "cpu ms/eval", "runs"]:
        table.add_column(column, justify="left" if column in ("function", "variant") else "right")
    index = {(r["function"], r["variant"], r["budget"]): r for r in rows}
    keys = sorted({(r["function"], r["variant"]) for r in rows},
                  key=lambda k: (list(FUNCTIONS).index(k[0]) if k[0] in FUNCTIONS else -1, list(VARIANTS).index(k[1])))
    for function, variant in keys:
        last = index[(function, variant, largest)]
        table.add_row(function, variant, *[f"{index[(function, variant, b)]['median_regret']:.1e}" for b in budgets],
                      f"{last['basin_rate']:.0%}", f"{1e3 * last['overhead_s_per_eval']:.3f}",
                      f"{1e3 * last['overhead_cpu_s_per_eval']:.3f}", str(last["runs"]))
    Console(width=max(Console().width, 150)).print(table)


def bench_command(
    out: Annotated[Path, typer.Option("--out", help="Folder for summary.csv and bench.json.")] = Path("runs/bench"),
    quick: Annotated[bool, typer.Option(
        "--quick", help="A short run: smooth functions, 4 methods, 3 seeds, budgets 50,100.")] = False,
    functions: Annotated[Optional[str], typer.Option(
        "--functions", help="Comma-separated subset of the test functions (see --list).")] = None,
    methods: Annotated[Optional[str], typer.Option(
        "--methods", help="Comma-separated subset of the variants (see --list).")] = None,
    seeds: Annotated[int, typer.Option(
        "--seeds", min=1, help="Seeds (= function instances) per function and variant.")] = 10,
    budgets: Annotated[str, typer.Option(
        "--budgets", help="Budgets to report (one run at the largest).")] = "50,100,300",
    scaling: Annotated[str, typer.Option(
        "--scaling", help="Budgets for BaMSOO's overhead growth ('' = skip).")] = "300,1000,3000",
    jobs: Annotated[int, typer.Option(
        "--jobs", min=1, help="Worker processes (overhead figures are best with 1).")] = 1,
    list_variants: Annotated[bool, typer.Option("--list", help="List functions and variants, then exit.")] = False,
    grasp: Annotated[bool, typer.Option(
        "--grasp", help="Benchmark the grasp simulator instead: every bundled goblet and pan, 5 rim points x 300 "
                        "random orientations (--quick: 30); writes grasp_summary.csv and grasp_bench.json.")] = False,
    overhead: Annotated[Optional[Path], typer.Option(
        "--overhead", help="Profile a run config instead (e.g. configs/example.yaml): milliseconds per evaluation "
                           "in mj_step and outside it, median of --repeats in-process runs; writes "
                           "overhead.json.")] = None,
    repeats: Annotated[int, typer.Option("--repeats", min=1, help="Runs of --overhead (medians are reported).")] = 3,
    physics: Annotated[Optional[str], typer.Option(
        "--physics", help="Compare simulation settings with the defaults instead: comma-separated candidates, "
                          "'noise' or 'all' (see docs/physics.md); every bundled object; writes "
                          "physics.json.")] = None,
    orientations: Annotated[int, typer.Option(
        "--orientations", min=1, help="Grasps per rim point of --physics.")] = 20,
    objects: Annotated[Optional[str], typer.Option(
        "--objects", help="Comma-separated bundled objects of --physics or --kinematic.")] = None,
    kinematic: Annotated[bool, typer.Option(
        "--kinematic", help="Judge the kinematic grasp model instead: its score against the simulated outcome "
                            "of free uniform orientations at each object's rim points (goblet_tall, pan_medium, "
                            "mug unless --objects); writes kinematic.json.")] = False,
    draws: Annotated[int, typer.Option(
        "--draws", min=1, help="Uniform orientations per rim point of --kinematic (--quick: 40).")] = 1200,
) -> None:
    """Run every optimiser on test functions over SO(3) with known maxima; print and save the table."""
    if kinematic:
        kinematic_command(out, _names(objects), 40 if quick else draws)
        return
    if physics is not None:
        physics_command(physics, out, 2 if quick else orientations, _names(objects), 2 if quick else None)
        return
    if grasp:
        grasp_bench(out, orientations=30 if quick else 300)
        return
    if overhead is not None:
        overhead_bench(overhead, out, repeats)
        return
    optimizer_bench(out, quick, _names(functions), _names(methods), seeds, budgets, scaling, jobs, list_variants)


def optimizer_bench(out: Path, quick: bool, functions: list[str] | None, methods: list[str] | None, seeds: int,
                    budgets: str, scaling: str, jobs: int, list_variants: bool) -> None:
    """`quatgrasp bench` itself: every optimiser variant on the test functions, printed and saved (its modules
    load here, so that the other commands start without them)."""
    from quatgrasp.bench.functions import FUNCTIONS, SMOOTH_FUNCTIONS
    from quatgrasp.bench.runner import QUICK_VARIANTS, VARIANTS, overhead_scaling, run_benchmark, select, summarise

    if list_variants:
        for name, text in FUNCTIONS.items():
            typer.echo(f"function {name}: {text}")
        for label, (method, options) in VARIANTS.items():
            typer.echo(f"variant {label}: {method} {options}")
        return
    chosen_functions = select(functions or (list(SMOOTH_FUNCTIONS) if quick else None), FUNCTIONS, "--functions")
    chosen_variants = select(methods or (list(QUICK_VARIANTS) if quick else None), VARIANTS, "--methods")
    seed_count = min(seeds, 3) if quick else seeds
    chosen_budgets = _integers("50,100" if quick and budgets == "50,100,300" else budgets, "--budgets")
    scaling_budgets = [] if quick else (_integers(scaling, "--scaling") if scaling.strip() else [])
    if not chosen_budgets:
        raise InputError("--budgets: give at least one budget")
    started = time.perf_counter()
    runs = run_benchmark(chosen_functions, chosen_variants, list(range(seed_count)), chosen_budgets, jobs)
    rows = summarise(runs)
    growth = overhead_scaling(scaling_budgets)
    print_table(rows, sorted(chosen_budgets))
    for row in growth:
        typer.echo(f"bamsoo overhead at budget {row['budget']}: {1e3 * row['overhead_s_per_eval']:.3f} ms/eval wall, "
                   f"{1e3 * row['overhead_cpu_s_per_eval']:.3f} ms/eval cpu")
    out.mkdir(parents=True, exist_ok=True)
    with open(out / "summary.csv", "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=list(rows[0]))
        writer.writeheader()
        writer.writerows(rows)
    settings = {"functions": chosen_functions, "variants": {v: VARIANTS[v] for v in chosen_variants},
                "seeds": seed_count, "budgets": sorted(chosen_budgets), "jobs": jobs,
                "machine": {"cpus": os.cpu_count(), "python": platform.python_version()},
                "wall_time_s": time.perf_counter() - started}
    (out / "bench.json").write_text(json.dumps(
        {"settings": settings, "summary": rows, "overhead_scaling": growth, "runs": [asdict(r) for r in runs]},
        indent=1))
    typer.echo(str(out))


def physics_command(candidates: str, out: Path, orientations: int, objects: list[str] | None,
                    rim_count: int | None) -> None:
    """`quatgrasp bench --physics`: candidates' statuses, epsilon, penetration, slip and steps, printed and saved."""
    from quatgrasp.bench.physics import physics_bench, print_physics, select_candidates
    from quatgrasp.sim.bench import machine_info

    report = physics_bench(select_candidates(candidates), orientations, objects, rim_count,
                           progress=lambda name: typer.echo(f"measured {name}", err=True))
    report["machine"] = machine_info()
    print_physics(report)
    out.mkdir(parents=True, exist_ok=True)
    (out / "physics.json").write_text(json.dumps(report, indent=1))
    typer.echo(str(out / "physics.json"))


def overhead_bench(config: Path, out: Path, repeats: int) -> None:
    """`quatgrasp bench --overhead CONFIG`: where a run's time goes per evaluation, printed and saved."""
    from quatgrasp.bench.overhead import profile_run
    from quatgrasp.sim.bench import machine_info

    profile = profile_run(config, repeats)
    profile["machine"] = machine_info()
    median = profile["median"]
    typer.echo(f"{config}: {median['evaluations']:.0f} simulated grasps, {median['screened']:.0f} screened "
               f"orientations and {median['kinematic']:.0f} kinematic-model grasps in one process, CPU time per "
               f"simulated grasp, median of {repeats} runs "
               f"(load {profile['machine']['load_average_1_5_15']})")
    labels = {"mj_step_ms": "mj_step", "other_mujoco_ms": "other MuJoCo calls", "hull_ms": "GWS hull and merge",
              "simulator_python_ms": "simulator Python", "screening_ms": "screening prechecks",
              "kinematic_ms": "kinematic model (the guide)",
              "optimiser_logging_ms": "optimiser, records, MCAP, run files",
              "outside_mj_step_ms": "everything outside mj_step"}
    for key, label in labels.items():
        typer.echo(f"  {label:38s} {median[key]:7.3f} ms/eval")
    typer.echo(f"  {'run':38s} {median['wall_s']:7.2f} s wall, {median['cpu_s']:.2f} s CPU "
               f"(object and simulator set-up {median['setup_s']:.2f} s, not per evaluation)")
    out.mkdir(parents=True, exist_ok=True)
    (out / "overhead.json").write_text(json.dumps(profile, indent=1))
    typer.echo(str(out / "overhead.json"))


def kinematic_command(out: Path, objects: list[str] | None, draws: int) -> None:
    """`quatgrasp bench --kinematic`: the kinematic model's ranking and cost per object, printed and saved."""
    from quatgrasp.bench.kinematic import DEFAULT_OBJECTS, TOP_SHARE, kinematic_bench
    from quatgrasp.objects import bundled_names
    from quatgrasp.sim.bench import machine_info

    chosen = objects or list(DEFAULT_OBJECTS)
    unknown = sorted(set(chosen) - set(bundled_names()))
    if unknown:
        raise InputError(f"--objects: not bundled: {', '.join(unknown)} (known: {', '.join(bundled_names())})")
    rows = kinematic_bench(chosen, draws)
    machine = machine_info()
    typer.echo(f"kinematic model against the simulator, {draws} uniform orientations per rim point, the free ones "
               f"measured ({machine['cpus']} cpus, load {machine['load_average_1_5_15']}):")
    for row in rows:
        typer.echo(f"  {row['object']:12s} {row['free_orientations']:5d} free, rim grasps {row['base_rate']:6.1%}; "
                   f"top {TOP_SHARE:.0%} {row['top_rate']:6.1%} ({row['top_ratio']:.1f}x); pinch band "
                   f"{row['pinch_share']:5.1%} of them, {row['pinch_rate']:6.1%} rim grasps; AUC {row['auc']:.2f}; "
                   f"{row['model_ms']:.2f} ms against {row['simulation_ms']:.1f} ms CPU ({row['cost_ratio']:.3f}x)")
        typer.echo(f"  {'':12s} with the lift check: pinch band {row['lift_pinch_share']:5.1%}, "
                   f"{row['lift_pinch_rate']:6.1%} rim grasps; top {TOP_SHARE:.0%} {row['lift_top_rate']:6.1%} "
                   f"({row['lift_top_ratio']:.1f}x); AUC {row['lift_auc']:.2f}")
    out.mkdir(parents=True, exist_ok=True)
    (out / "kinematic.json").write_text(json.dumps({"draws": draws, "machine": machine, "objects": rows}, indent=1))
    typer.echo(str(out / "kinematic.json"))


def grasp_bench(out: Path, orientations: int) -> None:
    """`quatgrasp bench --grasp`: simulator speed and outcomes per bundled goblet and pan, printed and saved."""
    from rich.console import Console
    from rich.table import Table

    from quatgrasp.sim.bench import bench_bundled, machine_info, write_grasp_bench

    started = time.perf_counter()
    rows = write_grasp_bench(bench_bundled(n=orientations), out, time.perf_counter() - started)
    machine = machine_info()
    table = Table(title=f"grasp simulator, SDH par, {rows[0]['evaluations']} evaluations per object "
                        f"({machine['cpus']} cpus, load {machine['load_average_1_5_15']})")
    columns = {"object": "object", "mean_cpu_ms": "cpu ms mean", "mean_ms": "wall ms mean",
               "median_ms_success": "success", "median_ms_collision_initially": "collision",
               "median_ms_object_missed": "missed", "median_ms_object_dropped": "dropped",
               "time_share_mj_step": "mj_step", "time_share_precheck": "pre-check", "time_share_hull": "hull",
               "time_share_free_close_replay": "replay",
               "share_success": "success share", "points_with_positive_epsilon_success": "points eps>0"}
    for label in columns.values():
        table.add_column(label, justify="left" if label == "object" else "right")
    for row in rows:
        cells = []
        for key in columns:
            value = row[key]
            if value is None:
                cells.append("-")
            elif key.startswith(("time_share", "share_")):
                cells.append(f"{value:.0%}")
            elif key == "points_with_positive_epsilon_success":
                cells.append(f"{value} / {row['points']}")
            else:
                cells.append(str(value))
        table.add_row(*cells)
    Console(width=max(Console().width, 190)).print(table)
    typer.echo(str(out))

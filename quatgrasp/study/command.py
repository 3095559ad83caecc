"""`quatgrasp best-known` and `quatgrasp study`: the yardstick per rim point, and the comparison tables."""

from __future__ import annotations

import sys
from pathlib import Path
from typing import Annotated, Optional

import typer

from quatgrasp.errors import InputError
from quatgrasp.report.command import Renderer


def _echo(line: str) -> None:
    print(line, file=sys.stderr, flush=True)


def best_known_command(
    configs: Annotated[list[Path], typer.Argument(
        help="Run configs or sweep files; each distinct object / rim-point / gripper / sim setup is searched.")],
    out: Annotated[Path, typer.Option(help="The results file (JSON), e.g. docs/study/best_known.json.")],
    grid: Annotated[int, typer.Option(help="Rotations of the near-uniform SO(3) grid per rim point.")] = 5000,
    refine: Annotated[int, typer.Option(help="Local-refinement evaluations per rim point after the grid.")] = 300,
    starts: Annotated[int, typer.Option(help="Best grid points the refinement starts from.")] = 3,
    robust: Annotated[int, typer.Option(
        help="Also R*: the best local success under the configs' robustness perturbations among the top N "
             "distinct rim grasps of the grid and refinement (0: none).")] = 0,
    jobs: Annotated[Optional[int], typer.Option(help="Worker processes (default: one per core).")] = None,
) -> None:
    """Estimate the best achievable grasp at every rim point: a super-Fibonacci grid, then local refinement.

    Writes one entry per (object, rim point): best objective, its epsilon, status and quaternion; with
    --robust, also R* and the grasp that reached it.
    """
    from quatgrasp.study.best_known import best_known

    best_known(configs, out, grid=grid, refine=refine, starts=starts, robust=robust, jobs=jobs, echo=_echo)
    print(out)


def study_command(
    sweep_dirs: Annotated[list[Path], typer.Argument(
        help="A sweep folder, e.g. runs/heldout; several (test splits) are pooled, each with its own "
             "--best-known file.")],
    out: Annotated[Path, typer.Option(help="Folder for comparison.md, comparison.json, best_so_far.png.")],
    best_known: Annotated[Optional[list[Path]], typer.Option(
        help="A file `quatgrasp best-known` wrote (required unless --no-yardsticks). With one sweep folder, "
             "repeat it to set each rim point's yardstick to the best entry of several searches; with several "
             "folders, give one per folder, in their order.")] = None,
    figure: Annotated[bool, typer.Option(help="Also render figure2.png: each object with its best grasps.")] = True,
    base: Annotated[str, typer.Option(help="The method the criteria judge, paired against every other.")] = "bamsoo",
    figure_method: Annotated[Optional[str], typer.Option(
        help="The method whose runs figure2.png shows (default: the --base method).")] = None,
    renderer: Annotated[Renderer, typer.Option(help="How figure2.png's grasp pictures are drawn.")] = Renderer.auto,
    yardsticks: Annotated[bool, typer.Option(
        help="Judge against best-known files; --no-yardsticks compares the searches alone (a development "
             "sweep: rim grasps, first window, distinct windows, local success; no R*).")] = True,
) -> None:
    """Judge a sweep against the best-known yardsticks: the study's criteria, paired comparisons, tables, plots.

    Several sweep folders are pooled (objects named `folder/object`, so no two splits' rim points mix). A
    sweep with an `optimizer.budget` axis compares each method at each budget (`bamsoo@60`, ...), the
    criteria judging --base at the largest. figure2.png shows each object with its best grasps, from the run
    of the first sweep's lowest seed.
    """
    from quatgrasp.study.comparison import write_study
    from quatgrasp.study.figure import FIGURE_PNG, best_grasps_figure

    if yardsticks and not best_known:
        raise InputError("--best-known: give the yardsticks (a file `quatgrasp best-known` wrote), or "
                         "--no-yardsticks to compare the searches alone")
    if not yardsticks and best_known:
        raise InputError("--best-known: not used with --no-yardsticks; give one of them")
    known = list(best_known or [])
    for path in write_study(sweep_dirs, known, out, base=base):
        print(path)
    if figure:
        print(best_grasps_figure(sweep_dirs[0], out / FIGURE_PNG, method=figure_method or base,
                                 renderer=Renderer(renderer).value))

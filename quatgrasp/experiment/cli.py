"""`quatgrasp run` (and `--resume`) and `quatgrasp validate`: the experiment commands.

Progress goes to stderr (rich bars on a terminal, plain lines in CI or when piped), first of all the run
folder (`run folder: ...`), so that the last line of stdout is the run folder's path, ready for
`quatgrasp report "$(... | tail -n 1)"`.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, Any, Optional

import typer

from quatgrasp.errors import InputError

if TYPE_CHECKING:  # the config schema loads inside the commands, after `run` has started its workers
    from quatgrasp.experiment.config import Config
    from quatgrasp.records import EvaluationRecord

# Plain progress prints a line per rim point each time this fraction of its budget is done.
PLAIN_STEP_FRACTION = 0.1


def announce_folder(run_dir: Path) -> None:
    """Name the run folder on stderr as the run starts, so a run killed before its end (kill -9, no last
    line on stdout) can still be found and resumed."""
    print(f"run folder: {run_dir}", file=sys.stderr, flush=True)


class PlainProgress:
    """Progress as plain lines on stderr, for CI logs and pipes."""

    def __init__(self) -> None:
        self.totals: dict[int, int] = {}
        self.done: dict[int, int] = {}
        self.screened: dict[int, int] = {}
        self.best: dict[int, tuple[float, str]] = {}

    def start(self, run_dir: Path, totals: dict[int, int], done: dict[int, int]) -> None:
        """Name the folder, remember the budgets; say how much a resumed run already has."""
        announce_folder(run_dir)
        self.totals, self.done = dict(totals), dict(done)
        for index in totals:
            if done[index]:
                self._line(index, "replayed from the log")

    def update(self, record: EvaluationRecord) -> None:
        """Count the record (a screened one costs no budget); print a line every tenth of the budget and at
        the end."""
        index = record.rim_index
        if index not in self.best or record.objective > self.best[index][0]:
            self.best[index] = (record.objective, record.status)
        if record.screened:
            self.screened[index] = self.screened.get(index, 0) + 1
            return
        self.done[index] += 1
        step = max(1, round(self.totals[index] * PLAIN_STEP_FRACTION))
        if self.done[index] % step == 0 or self.done[index] == self.totals[index]:
            self._line(index)

    def _line(self, index: int, note: str = "") -> None:
        best = self.best.get(index)
        text = f"rim {index}: {self.done[index]}/{self.totals[index]} simulated"
        if self.screened.get(index):
            text += f", {self.screened[index]} screened"
        if best is not None:
            text += f", best objective {best[0]:.4g} ({best[1]})"
        print(f"{text}{', ' + note if note else ''}", file=sys.stderr, flush=True)

    def close(self) -> None:
        """Nothing to tear down for plain lines."""


class RichProgress:
    """One rich progress bar per rim point on stderr, with the best objective so far."""

    def __init__(self) -> None:
        from rich.console import Console
        from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn

        self.progress = Progress(TextColumn("rim {task.fields[rim]}"), BarColumn(), MofNCompleteColumn(),
                                 TimeElapsedColumn(), TextColumn("{task.fields[best]}"),
                                 console=Console(stderr=True))
        self.bars: dict[int, Any] = {}
        self.best: dict[int, float] = {}

    def start(self, run_dir: Path, totals: dict[int, int], done: dict[int, int]) -> None:
        """Name the folder, then a bar per rim point, already advanced by the replayed evaluations."""
        announce_folder(run_dir)
        self.progress.start()
        for index, total in totals.items():
            self.bars[index] = self.progress.add_task("", total=total, completed=done[index], rim=index, best="")

    def update(self, record: EvaluationRecord) -> None:
        """Advance the record's bar and show its best objective and status."""
        index = record.rim_index
        fields = {}
        if index not in self.best or record.objective > self.best[index]:
            self.best[index] = record.objective
            fields["best"] = f"best {record.objective:.4g} ({record.status})"
        # a screened orientation costs no budget: the bar counts simulated grasps
        self.progress.update(self.bars[index], advance=0 if record.screened else 1, **fields)

    def close(self) -> None:
        """Stop redrawing, leaving the final bars on the terminal."""
        self.progress.stop()


def make_progress() -> PlainProgress | RichProgress:
    """Rich bars on an interactive terminal, plain lines in CI (`CI` set) or when stderr is not a TTY."""
    if sys.stderr.isatty() and not os.environ.get("CI"):
        return RichProgress()
    return PlainProgress()


def run_command(
    config: Annotated[Optional[Path], typer.Argument(help="Experiment config (YAML).", show_default=False)] = None,
    out: Annotated[Path, typer.Option(help="Folder that receives the new run folder.")] = Path("runs"),
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", help="Override a config key, e.g. optimizer.budget=50 (repeatable).")] = None,
    jobs: Annotated[Optional[int], typer.Option(min=1, help="Worker processes (default: one per core).")] = None,
    scheduler: Annotated[Optional[str], typer.Option(
        help="Run the rim points on a Dask cluster (tcp://HOST:PORT) instead of local processes.")] = None,
    resume: Annotated[Optional[Path], typer.Option(help="Continue the interrupted run in RUN_DIR.")] = None,
) -> None:
    """Search grasp orientations at each rim point of CONFIG; print the new run folder last (and on stderr
    as the run starts).

    Writes RUN_DIR/config.yaml (resolved), evaluations.mcap (every evaluation) and summary.json.
    Exit 0 when done, 2 on bad input, 130 on Ctrl-C (the log is closed; continue with --resume RUN_DIR).
    """
    set_ = list(set_ or [])
    if (config is None) == (resume is None):
        raise InputError("run: give a CONFIG file or --resume RUN_DIR (exactly one)")
    if resume is not None and set_:
        raise InputError("--set: cannot change the config of a run being resumed")
    from quatgrasp.experiment.pool import workers_for

    try:
        # The workers start first: their imports overlap this process's, which come next.
        with workers_for(jobs, scheduler) as executor:
            from quatgrasp.experiment.config import load_config
            from quatgrasp.experiment.runner import RunInterrupted, resume_run, run_experiment

            try:
                if resume is not None:
                    run_dir = resume_run(resume, progress=make_progress(), executor=executor)
                else:
                    run_dir = run_experiment(load_config(config, set_), out, progress=make_progress(),
                                             executor=executor)
            except RunInterrupted as interrupted:
                typer.echo("interrupted: the log is closed; continue with: quatgrasp run --resume "
                           f"{interrupted.run_dir}", err=True)
                typer.echo(str(interrupted.run_dir))
                raise typer.Exit(130) from None
    except KeyboardInterrupt:
        typer.echo("interrupted before the run started: nothing was written", err=True)
        raise typer.Exit(130) from None
    typer.echo(str(run_dir))


def preview_image(config: Config, grasp_object, rim_points, path: Path) -> Path:
    """Draw the object's mesh with its numbered rim points (matplotlib, no GL needed) into `path`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    mesh = grasp_object.mesh
    figure = plt.figure(figsize=(6, 6), dpi=120)
    axes = figure.add_subplot(projection="3d")
    axes.add_collection3d(Poly3DCollection(mesh.triangles, facecolor=(0.62, 0.72, 0.85, 0.35),
                                           edgecolor=(0.3, 0.35, 0.45, 0.08), linewidth=0.2))
    axes.scatter(*rim_points.T, color="crimson", s=40, depthshade=False, label="rim points")
    for index, point in enumerate(rim_points):
        axes.text(*point, f" {index}", color="crimson", fontsize=11)
    low, high = mesh.bounds
    center, half = (low + high) / 2, (high - low).max() / 2
    for setter, axis in zip((axes.set_xlim, axes.set_ylim, axes.set_zlim), range(3)):
        setter(center[axis] - half, center[axis] + half)
    axes.set_box_aspect((1, 1, 1))
    axes.set_xlabel("x (m)")
    axes.set_ylabel("y (m)")
    axes.set_zlabel("z (m)")
    axes.set_title(f"{config.name}: {grasp_object.name}, {len(grasp_object.parts)} convex parts, "
                   f"{len(rim_points)} rim points")
    axes.legend(loc="upper left")
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path)
    plt.close(figure)
    return path


def validate_command(
    config: Annotated[Path, typer.Argument(help="Experiment config (YAML).")],
    set_: Annotated[Optional[list[str]], typer.Option(
        "--set", help="Override a config key, e.g. object.scale=0.001 (repeatable).")] = None,
    out: Annotated[Optional[Path], typer.Option(help="Preview image (default: runs/validate-<name>.png).")] = None,
) -> None:
    """Check CONFIG without running it: load the mesh, its decomposition, the gripper and the rim points.

    Prints the rim points and writes a preview image of the object with them.
    """
    from quatgrasp.experiment.config import load_config
    from quatgrasp.experiment.runner import prepare

    loaded = load_config(config, list(set_ or []))
    prepared = prepare(loaded)
    grasp_object = prepared.grasp_object
    typer.echo(f"config {config}: valid (digest {loaded.digest()})")
    typer.echo(f"object {grasp_object.path}: {len(grasp_object.mesh.faces)} faces, "
               f"{len(grasp_object.parts)} convex parts, mass {grasp_object.mass:.4g} kg, "
               f"extents {' x '.join(f'{value * 1000:.1f}' for value in grasp_object.extents)} mm")
    typer.echo(f"gripper {loaded.gripper.model} preset {loaded.gripper.preset}; optimizer "
               f"{loaded.optimizer.method}, budget {loaded.optimizer.budget}, seed {loaded.optimizer.seed}")
    for index, point in enumerate(prepared.rim_points):
        typer.echo(f"rim {index}: {point[0]:.4f} {point[1]:.4f} {point[2]:.4f}")
    target = out or Path("runs") / f"validate-{loaded.name}.png"
    image = preview_image(loaded, grasp_object, prepared.rim_points, target)
    typer.echo(str(image))

"""`quatgrasp show RUN_DIR`: replay one logged evaluation, in MuJoCo's viewer or as a PNG.

The evaluation is simulated again with a simulator built from the run's config.yaml, exactly as the
runner built it; a simulation depends only on (rim point, orientation), so the replay is the logged
episode. By default it is the best evaluation of rim point 0; `--iteration` picks any other, and
`--candidate` one of the ranked candidates when summary.json lists them per rim point.
"""

from __future__ import annotations

import os
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from enum import Enum
from pathlib import Path
from typing import Annotated, Any

import typer

from quatgrasp.errors import InputError
from quatgrasp.experiment.folders import RunFolder
from quatgrasp.experiment.log import read_kinematic
from quatgrasp.records import EvaluationRecord
from quatgrasp.report.data import RunData, load_run


class Stage(str, Enum):
    """Where in the episode to stop: hand placed, fingers closed, object lifted."""

    initial = "initial"
    closed = "closed"
    lifted = "lifted"


@dataclass
class Selection:
    """The evaluation to replay: its logged record (None for a candidate the search did not evaluate), its
    orientation, and a label for files."""

    rim_index: int
    record: EvaluationRecord | None
    quaternion: tuple[float, ...]
    label: str
    description: str


def _rim_range(run: RunData) -> str:
    """The run's rim indices as text for an error message."""
    indices = run.rim_indices
    return f"{indices[0]}-{indices[-1]}" if indices == list(range(indices[0], indices[-1] + 1)) else \
        ", ".join(map(str, indices))


def iteration_ranges(iterations: Sequence[int], near: int, shown: int = 8) -> str:
    """Sorted iterations as ranges, e.g. '1-3, 7, 9-12'. Past `shown` ranges only the `shown` nearest to
    `near` are listed, with the first and the last, and '...' for the others: one line even for a long search."""
    spans: list[list[int]] = []
    for value in iterations:
        if spans and value == spans[-1][1] + 1:
            spans[-1][1] = value
        else:
            spans.append([value, value])
    keep = set(range(len(spans)))
    if len(spans) > shown:
        nearest = min(range(len(spans)), key=lambda index: max(spans[index][0] - near, near - spans[index][1], 0))
        start = max(0, min(nearest - shown // 2, len(spans) - shown))
        keep = {0, *range(start, start + shown), len(spans) - 1}
    parts = []
    for index in sorted(keep):
        if parts and index - 1 not in keep:
            parts.append("...")
        low, high = spans[index]
        parts.append(str(low) if low == high else f"{low}-{high}")
    return ", ".join(parts)


def _missing_iteration(run: RunData, rim: int, iteration: int, records: Sequence[EvaluationRecord]) -> InputError:
    """The error for an iteration the rim point has no evaluation of: what it is instead (a kinematic-model
    answer, which is not simulated and not logged as an evaluation), and which iterations are logged."""
    modelled = {record.iteration for record in read_kinematic(RunFolder(run.run_dir).log_file)
                if record.rim_index == rim and not record.simulated}
    logged = sorted(record.iteration for record in records)
    if iteration in modelled:
        what = f"iteration {iteration} of rim point {rim} is an orientation the kinematic model answered, not simulated"
        note = ""
    else:
        what = f"rim point {rim} has no evaluation at iteration {iteration}"
        note = "; the iterations between them are orientations the kinematic model answered, not simulated" \
            if modelled else ""
    return InputError(f"--iteration {iteration}: {what}; its {len(logged)} logged evaluations are at iterations "
                      f"{iteration_ranges(logged, iteration)}{note}")


def select_evaluation(run: RunData, rim: int, iteration: int | None = None,
                      candidate: int | None = None) -> Selection:
    """The evaluation `show` replays; InputError naming the option when it does not exist.

    Without `iteration` or `candidate` it is the rim point's best (the one summary.json names).
    A candidate is entry `candidate` (0-based, in summary order) of the rim point's `candidates` list;
    when it names a logged `iteration`, that record (with its contacts) is used.
    """
    from quatgrasp.report.grasps import best_record, logged_candidate

    if iteration is not None and candidate is not None:
        raise InputError("--iteration and --candidate: give one of them, not both")
    if rim not in run.rim_indices:
        raise InputError(f"--rim {rim}: no such rim point in {run.run_dir} (it has {_rim_range(run)})")
    records = run.rim_records(rim)
    if candidate is not None:
        candidates = run.rim_summary(rim).candidates
        if not candidates:
            raise InputError(f"--candidate {candidate}: {run.run_dir}/summary.json lists no candidates for rim "
                             f"point {rim}; use --iteration")
        if not 0 <= candidate < len(candidates):
            raise InputError(f"--candidate {candidate}: rim point {rim} has candidates 0-{len(candidates) - 1}")
        return Selection(rim, logged_candidate(run, rim, candidate), candidates[candidate].quaternion,
                         f"candidate{candidate}", f"candidate {candidate} of rim point {rim}")
    if not records:
        raise InputError(f"--rim {rim}: rim point {rim} has no logged evaluations yet")
    if iteration is None:
        record = best_record(run, rim)
        return Selection(rim, record, record.quaternion, f"it{record.iteration}",
                         f"rim point {rim}, its best evaluation (iteration {record.iteration})")
    for record in records:
        if record.iteration == iteration:
            return Selection(rim, record, record.quaternion, f"it{iteration}", f"rim point {rim}, iteration {iteration}")
    raise _missing_iteration(run, rim, iteration, records)


def has_display() -> bool:
    """Whether an interactive window can be opened: an X11 or Wayland display is set."""
    return bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def _open_viewer(scene: Any, view: Any) -> None:
    """MuJoCo's interactive viewer on the replayed state (not stepped), with the contacts drawn, until closed."""
    import mujoco.viewer

    from quatgrasp.report.render import _add_contact_markers

    with mujoco.viewer.launch_passive(scene.model, scene.data) as viewer:
        camera = view.camera()
        viewer.cam.lookat[:], viewer.cam.distance = camera.lookat, camera.distance
        viewer.cam.azimuth, viewer.cam.elevation = camera.azimuth, camera.elevation
        with viewer.lock():
            viewer.user_scn.ngeom = 0
            _add_contact_markers(viewer.user_scn, scene.contacts)
        while viewer.is_running():
            viewer.sync()
            time.sleep(1 / 30)


def show_command(
    run_dir: Annotated[Path, typer.Argument(help="A run folder written by `quatgrasp run`.")],
    rim: Annotated[int, typer.Option(help="The rim point (its index, as in the report).")] = 0,
    iteration: Annotated[int | None, typer.Option(help="Replay the evaluation logged at this iteration (per rim "
                                                        "point) instead of the best.")] = None,
    candidate: Annotated[int | None, typer.Option(help="Replay this ranked candidate (0-based) of summary.json "
                                                        "instead of the best.")] = None,
    stage: Annotated[Stage, typer.Option(help="Where in the episode to stop.")] = Stage.closed,
    image: Annotated[Path | None, typer.Option(help="Write a PNG here instead of opening the viewer "
                                                     "(the default without a display).")] = None,
) -> None:
    """Replay one logged evaluation: MuJoCo's viewer with a display, else a PNG whose path is printed.

    By default the best evaluation of rim point 0, with the fingers closed. Without a display the PNG goes
    to RUN_DIR/report/show_rim{I}_{it N|candidate K}_{stage}.png; without OpenGL it is drawn by matplotlib.
    """
    from quatgrasp.report.grasps import render_scene, replay_scene, run_simulator, simulated_record
    from quatgrasp.report.render import png_bytes

    run = load_run(run_dir)
    selection = select_evaluation(run, rim, iteration, candidate)
    simulator = run_simulator(run)
    record = selection.record  # a candidate not in the log is simulated and scored again
    if record is None:
        record = simulated_record(simulator, run, selection.rim_index, selection.quaternion)
    scene, view = replay_scene(simulator, record, stage.value)
    status = f"{record.status}, epsilon {record.epsilon:.4g}"
    print(f"show: {selection.description}: {status}; stage {stage.value}", file=sys.stderr)
    if image is None and has_display():
        try:
            _open_viewer(scene, view)
            return
        except Exception as error:  # noqa: BLE001 - no GLFW window after all: write the picture instead
            print(f"show: MuJoCo's viewer did not open ({error}); writing a PNG instead", file=sys.stderr)
    path = image or run.run_dir / "report" / f"show_rim{selection.rim_index}_{selection.label}_{stage.value}.png"
    rgb, renderer, note = render_scene(scene, view, simulator.obj, simulator.index.object_body)
    if note:
        print(f"show: {note}", file=sys.stderr)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(png_bytes(rgb))
    except OSError as error:
        raise InputError(f"{path}: cannot write the picture ({error.strerror or error})") from error
    print(path)

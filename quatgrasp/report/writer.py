"""Write one run's report folder: index.html (self-contained) and the same pictures as PNG files."""

from __future__ import annotations

from pathlib import Path

from quatgrasp.errors import InputError
from quatgrasp.report.data import RunData
from quatgrasp.report.grasps import check_renderer, render_grasp_pictures, simulate_best_grasps
from quatgrasp.report.html import Picture, ReportPictures, build_html
from quatgrasp.report.plots import convergence_plot, epsilon_plot, orientation_plot, status_plot

INDEX_FILE = "index.html"


def run_pictures(run: RunData, renderer: str = "auto") -> ReportPictures:
    """Every picture of a run report: the plots, and the rendered best grasps and candidates when they can
    be made.

    Grasps cannot be rendered when the run's object or gripper no longer loads (a moved mesh); the report
    then says why instead of failing, since the plots and the table still hold.
    """
    check_renderer(renderer)
    pictures = ReportPictures(
        convergence=Picture(convergence_plot(run), "Best objective found so far against the evaluation number."),
        orientations=Picture(orientation_plot(run), "Every evaluated orientation by the direction of the palm "
                                                    "normal; colour: objective; star: the best."),
        statuses=Picture(status_plot(run), "How each evaluation ended, per rim point."),
        epsilon=Picture(epsilon_plot(run), "Epsilon of the best grasp so far (while it is a success): the "
                                           "progress in grasp quality the banded objective hides."),
    )
    try:
        best = simulate_best_grasps(run)
    except InputError as error:
        pictures.grasp_note = f"Grasps not rendered: {error}"
        return pictures
    if best is None:
        pictures.grasp_note = "No evaluations logged yet: no grasp to render."
        return pictures
    grasps = render_grasp_pictures(run, best, renderer)
    pictures.grasps, pictures.overview, pictures.candidates = grasps.grasps, grasps.overview, grasps.candidates
    pictures.grasp_note = " ".join(part for part in (grasps.note, f"Rendered with {grasps.renderer}."
                                                     if grasps.renderer else "") if part)
    return pictures


def write_run_report(run: RunData, out_dir: str | Path, renderer: str = "auto") -> Path:
    """Write `out_dir/index.html` and the pictures as PNG files beside it; return the index path."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    pictures = run_pictures(run, renderer)
    files = {"convergence.png": pictures.convergence, "orientations.png": pictures.orientations,
             "statuses.png": pictures.statuses}
    if pictures.epsilon is not None:
        files["epsilon.png"] = pictures.epsilon
    files.update({f"grasp_rim{i}.png": picture for i, picture in pictures.grasps.items()})
    files.update({f"grasp_rim{i}_cand{k}.png": picture
                  for i, by_candidate in pictures.candidates.items() for k, picture in by_candidate.items()})
    if pictures.overview is not None:
        files["overview.png"] = pictures.overview
    for name, picture in files.items():
        (out_dir / name).write_bytes(picture.png)
    index = out_dir / INDEX_FILE
    index.write_text(build_html(run, pictures), encoding="utf-8")
    return index

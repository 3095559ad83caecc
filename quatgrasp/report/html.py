"""Assemble a self-contained index.html (inline CSS, PNG images as base64) from a run and its pictures."""

from __future__ import annotations

import base64
import html
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quatgrasp.geometry.s3 import rotation_angle
from quatgrasp.records import Candidate, RimSummary
from quatgrasp.report.data import RunData, robustness_cell
from quatgrasp.report.plots import OTHER_STATUS_COLOR, STATUS_COLORS, ordered_statuses, status_counts

STYLE = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 1200px; color: #212121; }
h1 { margin-bottom: 0.2em; } h2 { margin-top: 1.6em; border-bottom: 1px solid #ddd; }
table { border-collapse: collapse; margin: 0.8em 0; font-size: 0.92em; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.7em; text-align: right; }
th { background: #f3f3f3; } td.text { text-align: left; }
.status { color: white; border-radius: 3px; padding: 0.1em 0.4em; white-space: nowrap; }
.banner { padding: 0.7em 1em; border-radius: 4px; margin: 1em 0; }
.incomplete { background: #fff3e0; border: 2px solid #ef6c00; }
.complete { background: #e8f5e9; border: 1px solid #2e7d32; }
.grid { display: grid; grid-template-columns: repeat(auto-fill, minmax(360px, 1fr)); gap: 1em; align-items: start; }
figure { margin: 0; } figcaption { font-size: 0.85em; color: #555; max-width: 720px; }
img { max-width: 100%; border: 1px solid #e0e0e0; }
.meta td { text-align: left; }
tr.recommended td { background: #e8f5e9; font-weight: 600; }
figure.recommended img { border: 3px solid #2e7d32; }
.pick { color: white; background: #2e7d32; border-radius: 3px; padding: 0.1em 0.4em; white-space: nowrap; }
"""


@dataclass
class Picture:
    """A PNG to embed, with its caption."""

    png: bytes
    caption: str


@dataclass
class ReportPictures:
    """Every picture a run report shows; grasp pictures may be missing (with `grasp_note` saying why)."""

    convergence: Picture
    orientations: Picture
    statuses: Picture
    grasps: dict[int, Picture] = field(default_factory=dict)
    overview: Picture | None = None
    grasp_note: str = ""
    epsilon: Picture | None = None
    candidates: dict[int, dict[int, Picture]] = field(default_factory=dict)  # rim index -> candidate -> picture


def format_cell(value: object, digits: int = 4) -> str:
    """A table cell (HTML or terminal): floats rounded to `digits` significant digits, None as a dash."""
    if value is None:
        return "-"
    if isinstance(value, float):
        return f"{value:.{digits}g}"
    return str(value)


def _finite(value: float) -> float | None:
    """A float for a table cell: None (a dash) where it is not finite."""
    return value if math.isfinite(value) else None


def is_recommended(row: RimSummary, candidate: int) -> bool:
    """Whether the answer recommends candidate `candidate` (0-based) of a rim point."""
    return row.recommended == candidate


def hits_text(hits: int, trials: int, percent: bool = True) -> str:
    """Hits among perturbed trials as 'hits/trials (percent)', a dash without trials."""
    if not trials:
        return "-"
    return f"{hits}/{trials} ({hits / trials:.0%})" if percent else f"{hits}/{trials}"


def studied_candidate(row: RimSummary) -> int | None:
    """The candidate whose study a rim point's row shows when that candidate is not the best grasp itself,
    else None. The study is the recommended candidate's; candidate 0 is the best grasp only when the
    candidates are in objective order."""
    chosen = row.recommended_candidate
    if chosen is None or row.robustness is None or chosen.iteration == row.best_iteration:
        return None
    return row.recommended


def status_badge(status: str | None) -> str:
    """A coloured status label."""
    label = status or "not started"
    color = STATUS_COLORS.get(label, OTHER_STATUS_COLOR)
    return f'<span class="status" style="background:{color}">{html.escape(label)}</span>'


def _image(picture: Picture, alt: str, attributes: str = "") -> str:
    """A <figure> (with already-escaped `attributes`) with the PNG inline as a data URI."""
    data = base64.b64encode(picture.png).decode("ascii")
    return (f'<figure{attributes}><img alt="{html.escape(alt)}" src="data:image/png;base64,{data}">'
            f"<figcaption>{html.escape(picture.caption)}</figcaption></figure>")


def _table(header: Sequence[str], rows: Sequence[Sequence[str]], text_columns: Sequence[int] = ()) -> str:
    """An HTML table from already-escaped cells."""
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    body = "".join(
        "<tr>" + "".join(f'<td class="text">{c}</td>' if i in text_columns else f"<td>{c}</td>"
                         for i, c in enumerate(row)) + "</tr>"
        for row in rows
    )
    return f"<table><tr>{head}</tr>{body}</table>"


def summary_table(run: RunData) -> str:
    """The per-rim-point table: the terminal table's columns plus the best objective and the median
    epsilon of the perturbed re-simulations."""
    rows = []
    for row in run.summary.rim_points:
        study = row.robustness
        robust = robustness_cell(row)
        rows.append([
            str(row.rim_index),
            html.escape(", ".join(f"{c:.4f}" for c in row.point)) if row.point else "-",
            status_badge(row.status),
            format_cell(row.best_objective),
            format_cell(row.best_epsilon),
            (f"{robust} ({study.success_rate:.0%})" + ("" if studied_candidate(row) is None
                                                       else f" of candidate {studied_candidate(row)}")
             if robust is not None else "-"),
            format_cell(_finite(study.epsilon_median) if study else None),
            format_cell(row.first_success),
            format_cell(row.evaluations),
            format_cell(row.wall_time_s, 3),
        ])
    header = ["rim", "point (m)", "best status", "best objective", "best epsilon", "success under perturbation",
              "perturbed epsilon (median)", "first success", "evaluations", "wall time (s)"]
    return _table(header, rows, text_columns=(1, 2))


def _vector(values: object, digits: int = 4) -> str:
    """A short list of numbers as text, a dash when missing."""
    if not values:
        return "-"
    return html.escape(", ".join(f"{float(v):.{digits}f}" for v in values))


def poses_table(run: RunData) -> str:
    """What a robot needs to execute each best grasp: flange pose, TCP and finger joints (object frame)."""
    rows = []
    for row in run.summary.rim_points:
        grasp = row.best_grasp
        joints = grasp.finger_joints if grasp else {}
        rows.append([
            str(row.rim_index), _vector(grasp.flange_pos if grasp else None),
            _vector(grasp.flange_quat if grasp else None), _vector(grasp.tcp if grasp else None),
            html.escape(", ".join(f"{name} {float(value):.3f}" for name, value in joints.items())) or "-",
        ])
    header = ["rim", "flange position (m)", "flange quaternion (w, x, y, z)", "TCP (m)", "finger joints (rad)"]
    return _table(header, rows, text_columns=(1, 2, 3, 4))


def counts_table(run: RunData) -> str:
    """Evaluations per status for each rim point."""
    counts = status_counts(run)
    statuses = ordered_statuses(counts)
    rows = [[str(i)] + [str(counts[i][s]) for s in statuses] + [str(sum(counts[i].values()))] for i in counts]
    header = ["rim"] + statuses + ["total"]
    return _table(header, rows)


def _meta(run: RunData) -> str:
    """Key facts of the run's config."""
    config = run.config
    optimizer = config.get("optimizer") or {}
    facts = [
        ("run folder", str(run.run_dir)),
        ("object", str((config.get("object") or {}).get("mesh", "-"))),
        ("gripper", " ".join(str((config.get("gripper") or {}).get(k, "")) for k in ("model", "preset")).strip() or "-"),
        ("optimizer", f"{optimizer.get('method', '-')}, budget {optimizer.get('budget', '-')}, "
                      f"seed {optimizer.get('seed', '-')}"),
        ("evaluations logged", str(len(run.records))),
        ("summary", run.summary_source),
    ]
    rows = "".join(f"<tr><th>{html.escape(k)}</th><td>{html.escape(v)}</td></tr>" for k, v in facts)
    return f'<table class="meta">{rows}</table>'


def _robustness_note(run: RunData) -> str:
    """What "success under perturbation" means, with the run's own noise settings (empty without a study)."""
    study = next((row.robustness for row in run.summary.rim_points if row.robustness is not None), None)
    if study is None:
        return ""
    return (f"<p>Success under perturbation: the recommended grasp (the best one unless a candidate below "
            f"says otherwise) re-simulated {study.trials} times on draws of its own with its "
            f"TCP moved within a {1000 * study.position_noise:g} mm ball, its orientation turned by up "
            f"to {study.angle_noise_deg:g}&deg; about a random axis and the friction of every hand-object contact "
            f"scaled by a factor in [{1 - study.friction_scale:g}, {1 + study.friction_scale:g}]"
            f"; the share of trials that still lift the object.</p>")


def _turned_from_first(entry: Candidate, first: Candidate) -> str:
    """Degrees a candidate's orientation is turned from candidate 0's (the first in the candidate order)."""
    angle = rotation_angle(np.asarray(entry.quaternion, dtype=float), np.asarray(first.quaternion, dtype=float))
    return f"{np.degrees(float(angle)):.1f}"


def evaluation_cell(entry: Candidate) -> str:
    """A candidate's evaluation: its iteration, or for a turned grasp the candidate it was turned from."""
    if entry.turned_from is not None:
        return f"centre of {entry.turned_from}"
    return format_cell(entry.iteration)


def race_cell(entry: Candidate) -> str:
    """How a candidate left the race: dropped after round r, or a dash."""
    return "-" if entry.dropped_after is None else f"dropped after round {entry.dropped_after + 1}"


def candidates_table(row: RimSummary) -> str:
    """One rim point's raced candidates: evaluation, score, how far from the best, how each held under the
    race's common perturbations and when the test dropped it; the recommended row is marked (class
    "recommended" and a label)."""
    candidates = row.candidates
    body = []
    for k, entry in enumerate(candidates):
        recommended = is_recommended(row, k)
        cells = [str(k), evaluation_cell(entry), status_badge(entry.status),
                 format_cell(entry.objective), format_cell(entry.epsilon),
                 _turned_from_first(entry, candidates[0]),
                 hits_text(entry.successes, entry.trials),
                 hits_text(entry.local_successes, entry.trials), race_cell(entry),
                 '<span class="pick">recommended</span>' if recommended else ""]
        attributes = ' class="recommended"' if recommended else ""
        body.append(f'<tr{attributes} data-candidate="{k}">'
                    + "".join(f'<td class="text">{c}</td>' if i in (2, 8, 9) else f"<td>{c}</td>"
                              for i, c in enumerate(cells)) + "</tr>")
    header = ["candidate", "iteration", "status", "objective", "epsilon", "turned from candidate 0 (deg)",
              "success under perturbation", "local success", "race", ""]
    head = "".join(f"<th>{html.escape(h)}</th>" for h in header)
    return f'<table class="candidates" data-rim="{row.rim_index}"><tr>{head}</tr>{"".join(body)}</table>'


def _candidates_section(run: RunData, pictures: ReportPictures) -> str:
    """Per rim point with candidates: their table and their close-ups side by side (empty without any)."""
    rows = [row for row in run.summary.rim_points if row.candidates]
    if not rows:
        return ""
    settings = run.config.get("robustness") if isinstance(run.config.get("robustness"), dict) else {}
    separation = settings.get("candidate_separation_deg")
    apart = f" at least {float(separation):g}&deg; apart" if separation is not None else ""
    parts = [f"<h2>Candidates per rim point</h2><p>The best distinct grasps of each rim point's best objective "
             f"band{apart}, in the candidate order, raced: round by round each candidate still in the race is "
             f"re-simulated under the same perturbation as the others, and a sequential test drops those that "
             f"clearly lose their rim grasp too often. <em>Local success</em>: the trial lifts the object with "
             f"every contact still near the rim point. The candidate with the most local successes wins, or, "
             f"where it was turned towards the side its trials held on and the turned grasp is still a rim grasp "
             f"(a <em>centre of K</em> row), the turned grasp. The success under perturbation in the first table "
             f"is the recommended grasp's own study, on draws of its own; a turned grasp's row shows that study. "
             f"<code>quatgrasp show RUN_DIR --rim I --candidate K</code> replays one.</p>"]
    for row in rows:
        rim_index = row.rim_index
        figures = []
        for k, picture in sorted(pictures.candidates.get(rim_index, {}).items()):
            recommended = ' class="recommended"' if is_recommended(row, k) else ""
            figures.append(_image(picture, f"rim point {rim_index} candidate {k}",
                                  f'{recommended} data-rim="{rim_index}" data-candidate="{k}"'))
        parts.append(f"<h3>Rim point {rim_index}</h3>{candidates_table(row)}"
                     f'<div class="grid candidate-grid">{"".join(figures)}</div>')
    return "\n".join(parts)


def build_html(run: RunData, pictures: ReportPictures) -> str:
    """The whole report page as one string."""
    if run.complete:
        banner = '<div class="banner complete">Run complete.</div>'
    else:
        notes = "".join(f"<li>{html.escape(n)}</li>" for n in run.notes)
        banner = (f'<div class="banner incomplete"><strong>INCOMPLETE run</strong>: the numbers below are '
                  f"recomputed from the evaluations that were logged.<ul>{notes}</ul></div>")
    grasp_figures = "".join(_image(p, f"best grasp at rim point {i}") for i, p in sorted(pictures.grasps.items()))
    overview = _image(pictures.overview, "overview of all best grasps") if pictures.overview else ""
    note = f"<p>{html.escape(pictures.grasp_note)}</p>" if pictures.grasp_note else ""
    epsilon = _image(pictures.epsilon, "best epsilon so far") if pictures.epsilon else ""
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>quatgrasp report: {html.escape(run.name)}</title>
<style>{STYLE}</style></head><body>
<h1>quatgrasp report: {html.escape(run.name)}</h1>
{banner}
{_meta(run)}
<h2>Best grasp per rim point</h2>
{summary_table(run)}
{_robustness_note(run)}
<h2>Best grasps</h2>
{note}
{overview}
<div class="grid">{grasp_figures}</div>
{_candidates_section(run, pictures)}
<h2>Best grasp poses (object frame)</h2>
{poses_table(run)}
<h2>Convergence</h2>
<div class="grid">{_image(pictures.convergence, "convergence plot")}{epsilon}</div>
<h2>Evaluated orientations</h2>
{_image(pictures.orientations, "evaluated orientations")}
<h2>Outcomes</h2>
{counts_table(run)}
{_image(pictures.statuses, "status counts")}
</body></html>
"""

"""`quatgrasp study`'s files: a sweep folder and its best-known file -> comparison.md, comparison.json and
best_so_far.png, holding the study's criteria with their verdicts, the protocol's tables
(`quatgrasp.study.criteria`) and the search statistics per object and method (`quatgrasp.study.tables`)."""

from __future__ import annotations

import json
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402 - after choosing the non-GUI backend

from quatgrasp.errors import InputError  # noqa: E402
from quatgrasp.sim.objective import RIM_GRASP_OBJECTIVE  # noqa: E402
from quatgrasp.study.best_known import merge_best_known  # noqa: E402
from quatgrasp.study.criteria import judgement, judgement_markdown  # noqa: E402
from quatgrasp.study.tables import best_so_far_figure, comparison_rows, load_searches, markdown_table  # noqa: E402

COMPARISON_MD, COMPARISON_JSON, BEST_SO_FAR_PNG = "comparison.md", "comparison.json", "best_so_far.png"
#: The method the criteria judge; every other method of the sweep is its peer.
BASE_METHOD = "bamsoo"


def write_study(sweep_dir: Path, best_known_paths: Path | Sequence[Path], out_dir: Path,
                base: str = BASE_METHOD) -> list[Path]:
    """Write comparison.md, comparison.json and best_so_far.png for a sweep folder into `out_dir`.

    Only searches that spent their whole budget count. With several best-known files, each rim point's
    yardstick is the best entry among them. The runs and every best-known file must share one results
    version, and `base` must be one of the sweep's methods (InputError otherwise; nothing is written).
    """
    if isinstance(best_known_paths, (str, Path)):
        best_known_paths = [best_known_paths]
    logged = load_searches(sweep_dir)
    searches = [search for search in logged if search.complete]
    if not searches:
        raise InputError(f"{sweep_dir}: no rim point of this sweep has finished its budget yet")
    versions = sorted({search.results_version for search in searches})
    if len(versions) > 1:
        raise InputError(f"{sweep_dir}: its runs mix results versions {versions}; compare runs of one version")
    methods = sorted({search.method for search in searches})
    if base not in methods:
        raise InputError(f"--base: {sweep_dir} has no finished search of method {base} (it has {', '.join(methods)})")
    best_known = merge_best_known([Path(path) for path in best_known_paths], results_version=versions[0])
    per_object = comparison_rows(searches, best_known)
    overall = comparison_rows(searches, best_known, group_by="all")
    judged = judgement(searches, best_known, base)
    full = min(search.budget for search in searches)
    seeds = sorted({search.seed for search in searches})
    objects = sorted({search.object for search in searches})
    header = (f"Sweep `{Path(sweep_dir).name}`: {len(searches)} finished searches (run x rim point; "
              f"{len(logged) - len(searches)} unfinished left out) on {', '.join(objects)}; seeds {seeds}; "
              f"methods {', '.join(methods)}. Yardsticks: the best per rim point of "
              f"{', '.join(f'`{Path(path).name}`' for path in best_known_paths)}. Rim grasp = objective >= "
              f"{RIM_GRASP_OBJECTIVE:g} (a local, undisturbed success). Local success: the recommended grasp's "
              "study under perturbation.\n\n")
    markdown = (header + judgement_markdown(judged, max(1, full // 2), full) + "\nSearch statistics, all objects:\n\n"
                + markdown_table(overall) + "\nPer object:\n\n" + markdown_table(per_object))
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    paths = [out_dir / COMPARISON_MD, out_dir / COMPARISON_JSON, out_dir / BEST_SO_FAR_PNG]
    paths[0].write_text(markdown, encoding="utf-8")
    paths[1].write_text(json.dumps({**judged, "overall": overall, "per_object": per_object}, indent=1) + "\n",
                        encoding="utf-8")
    figure = best_so_far_figure(searches, best_known)
    figure.savefig(paths[2], dpi=80)
    plt.close(figure)
    return paths

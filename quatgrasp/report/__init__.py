"""`quatgrasp report`: a run's table, plots, rendered best grasps and a self-contained index.html.

Run-level pieces stay separate so a sweep report can reuse them: `load_run` reads a run folder,
`run_pictures` makes its pictures, `build_html` lays them out, `write_run_report` does all three.
"""

from quatgrasp.report.data import RunData, load_run
from quatgrasp.report.writer import run_pictures, write_run_report

__all__ = ["RunData", "load_run", "run_pictures", "write_run_report"]

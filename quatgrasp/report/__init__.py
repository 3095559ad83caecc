"""`quatgrasp report`: a run's table, plots, rendered best grasps and a self-contained index.html.

Run-level pieces stay separate so a sweep report can reuse them: `load_run` reads a run folder,
`run_pictures` makes its pictures, `build_html` lays them out, `write_run_report` does all three.
The picture makers (matplotlib, MuJoCo scenes) load on first use: the CLI, and so every spawned worker of
a run, imports this package without needing them.
"""

from quatgrasp.report.data import RunData, load_run

__all__ = ["RunData", "load_run", "run_pictures", "write_run_report"]


def __getattr__(name: str):
    """`run_pictures` and `write_run_report`, imported from quatgrasp.report.writer when first asked for."""
    if name in ("run_pictures", "write_run_report"):
        from quatgrasp.report import writer

        return getattr(writer, name)
    raise AttributeError(f"module 'quatgrasp.report' has no attribute {name!r}")

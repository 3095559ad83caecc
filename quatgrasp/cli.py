"""The `quatgrasp` command line: each command lives in its own module and is registered here.

Exit codes: 0 success, 1 a verdict failed (e.g. `sweep --fail-under`), 2 bad input, 130 interrupted.
"""

from __future__ import annotations

import typer

app = typer.Typer(
    name="quatgrasp",
    help="Grasp orientation search with BaMSOO on S^3, simulated in MuJoCo, scored by GWS quality.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def main() -> None:
    """quatgrasp: find good grasp orientations at points near an object's rim, and say why they are good."""


# Commands register themselves below (one module each).

"""The `quatgrasp` command line: each command lives in its own module and is registered here.

Exit codes: 0 success, 1 a verdict failed (e.g. `sweep --fail-under`), 2 bad input, 130 interrupted.
"""

from __future__ import annotations

import os
import sys

# One OpenBLAS thread per process unless the user chose otherwise. The optimisers' matrices are small (a GP
# of a few hundred points), so a second BLAS thread only idles, spinning on a core a worker needs: one
# thread cuts the CPU of the example run by 3-4 % with one job and 6-7 % with two, records unchanged. Set
# before numpy loads; the worker processes a run or a sweep spawns inherit it.
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import click  # noqa: E402 - after the BLAS setting, which must precede numpy
import typer  # noqa: E402
from typer.core import TyperGroup  # noqa: E402

try:  # typer 0.2x parses with its own copy of click; earlier versions with click itself
    from typer._click.exceptions import UsageError  # noqa: E402
except ImportError:  # pragma: no cover - depends on the installed typer
    from click.exceptions import UsageError  # noqa: E402

from quatgrasp.errors import InputError  # noqa: E402


class _Commands(TyperGroup):
    """Turns bad input raised anywhere below a command into `error: ...` lines and exit status 2: a config
    or file the command could not use, and a command line it could not parse (one line naming the option,
    instead of the usage text in a box)."""

    def invoke(self, ctx: click.Context):  # noqa: D401 - click API
        try:
            return super().invoke(ctx)
        except InputError as exc:
            for line in str(exc).splitlines() or ["bad input"]:
                click.echo(f"error: {line}", err=True)
            ctx.exit(2)
        except UsageError as exc:
            where = (exc.ctx or ctx).command_path
            message = "; ".join(line.strip() for line in exc.format_message().splitlines() if line.strip())
            click.echo(f"error: {where}: {message} (see {where} --help)", err=True)
            ctx.exit(exc.exit_code)


app = typer.Typer(
    name="quatgrasp",
    cls=_Commands,
    help="Grasp orientation search with BaMSOO on S^3, simulated in MuJoCo, scored by GWS quality.",
    no_args_is_help=True,
    add_completion=False,
    pretty_exceptions_enable=False,
)


@app.callback()
def main() -> None:
    """quatgrasp: find good grasp orientations at points near an object's rim, and say why they are good."""
    if "--help" in sys.argv[1:]:
        return  # a command's help needs no simulator: it is not worth the second these imports take
    from quatgrasp.interrupts import import_fragile_modules

    try:
        import_fragile_modules()  # before any command imports them: a Ctrl-C in there would be lost
    except KeyboardInterrupt:
        typer.echo("interrupted before the command started: nothing was written", err=True)
        raise typer.Exit(130) from None


# Commands register themselves below (one module each).

from quatgrasp.experiment.cli import run_command, validate_command  # noqa: E402 - registered after the app exists

app.command("run")(run_command)
app.command("validate")(validate_command)

from quatgrasp.report.command import report_command  # noqa: E402 - registered after the app exists

app.command("report")(report_command)

from quatgrasp.report.show import show_command  # noqa: E402 - registered after the app exists

app.command("show")(show_command)

from quatgrasp.bench.cli import bench_command  # noqa: E402 - registered after the app exists

app.command("bench")(bench_command)

from quatgrasp.sweep.command import sweep_command  # noqa: E402 - registered after the app exists

app.command("sweep")(sweep_command)

from quatgrasp.study.command import best_known_command  # noqa: E402 - registered after the app exists

app.command("best-known")(best_known_command)

from quatgrasp.study.command import study_command  # noqa: E402 - registered after the app exists

app.command("study")(study_command)


def entry() -> None:
    """The console command: the app, whose Ctrl-C exit is made 130 for certain.

    MuJoCo's bindings run Python code through `PyRun_String`; when Ctrl-C's KeyboardInterrupt is raised in
    there, CPython remembers it as unhandled and, at exit, kills itself with SIGINT, although the command
    handled the interrupt and closed its log. So exit 130 leaves the process directly, once the output
    is flushed (the logs are closed before the command raises it).
    """
    try:
        app()
    except SystemExit as exit_:
        if exit_.code == 130:
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(130)
        raise

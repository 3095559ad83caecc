"""`python -m quatgrasp`, and the `quatgrasp` console command (`[project.scripts]` in pyproject.toml)."""

import sys


def main() -> None:
    """Load the command line and run it. A Ctrl-C while it loads (its first second: typer, pydantic, numpy)
    exits 130 without a traceback, as one during a command does."""
    try:
        from quatgrasp.cli import entry
    except KeyboardInterrupt:
        sys.exit(130)
    entry()


if __name__ == "__main__":
    main()

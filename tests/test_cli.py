"""The command line as a whole: choices are checked by Typer, and every command module is in one style."""

from __future__ import annotations

import ast
from pathlib import Path

from typer.testing import CliRunner

from quatgrasp.cli import app

ROOT = Path(__file__).resolve().parents[1]


def test_an_unknown_renderer_exits_2_naming_the_option_and_its_choices(tmp_path: Path):
    for command in (["report", str(tmp_path)], ["study", str(tmp_path)]):
        result = CliRunner().invoke(app, [*command, "--renderer", "povray"])
        assert result.exit_code == 2, result.output
        assert "--renderer" in result.output and "matplotlib" in result.output


def test_command_parameters_are_declared_with_annotated():
    """Options as `name: Annotated[type, typer.Option(...)] = default`, never as the default itself."""
    offenders = []
    for path in sorted((ROOT / "quatgrasp").rglob("*.py")):
        if path.name not in ("command.py", "cli.py"):
            continue
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if isinstance(node, ast.FunctionDef):
                for default in node.args.defaults + node.args.kw_defaults:
                    if isinstance(default, ast.Call) and getattr(default.func, "attr", "") in ("Option", "Argument"):
                        offenders.append(f"{path.relative_to(ROOT)}:{default.lineno} {node.name}")
    assert not offenders, offenders


def test_a_command_line_that_does_not_parse_is_one_error_line_naming_the_option():
    for args, named in ((["run", "--bogus"], "--bogus"), (["show", "x", "--stage", "bogus"], "--stage"),
                        (["bogus"], "bogus")):
        result = CliRunner().invoke(app, args)
        lines = result.stderr.strip().splitlines()
        assert result.exit_code == 2 and len(lines) == 1, result.output
        assert lines[0].startswith("error: ") and named in lines[0] and "--help" in lines[0]

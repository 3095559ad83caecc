"""What the package imports is what it declares: a wheel installed without extras must start."""

from __future__ import annotations

import ast
import re
import sys
import tomllib
from importlib import metadata
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _name(requirement: str) -> str:
    """The normalised distribution name of a requirement string ('PyYAML>=6' -> 'pyyaml')."""
    return re.sub(r"[-_.]+", "-", re.match(r"[A-Za-z0-9_.-]+", requirement).group(0)).lower()


def _imports() -> list[tuple[Path, str, bool]]:
    """(file, top-level module, at module level?) of every absolute import outside the standard library."""
    found = []
    for path in sorted((ROOT / "quatgrasp").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        top_level = {id(node) for node in tree.body}
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                modules = [alias.name for alias in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                modules = [node.module]
            else:
                continue
            for module in modules:
                top = module.split(".")[0]
                if top not in sys.stdlib_module_names and top != "quatgrasp":
                    found.append((path.relative_to(ROOT), top, id(node) in top_level))
    return found


def test_every_import_is_a_declared_dependency_and_extras_are_imported_lazily():
    project = tomllib.loads((ROOT / "pyproject.toml").read_text(encoding="utf-8"))["project"]
    required = {_name(requirement) for requirement in project["dependencies"]}
    optional = {_name(requirement) for extra, requirements in project["optional-dependencies"].items()
                if extra != "test" for requirement in requirements}
    distributions = metadata.packages_distributions()
    problems = []
    for path, module, at_module_level in _imports():
        names = {_name(name) for name in distributions.get(module, [module])}
        if names & required:
            continue
        if names & optional and not at_module_level:
            continue
        problems.append(f"{path}: imports {module} ({', '.join(sorted(names))}), "
                        + ("an extra's package at module level" if names & optional else "not a declared dependency"))
    assert not problems, "\n".join(problems)

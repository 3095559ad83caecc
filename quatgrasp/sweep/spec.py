"""Sweep files: base config(s) x a matrix of dotted overrides -> one planned run per combination.

A sweep file (YAML, read safely)::

    name: ci                       # optional; the sweep folder's name, default the file's stem
    base: ../example.yaml          # one config, or a list of configs (then `base` is a matrix axis)
    matrix:                        # dotted config keys -> lists of values; their Cartesian product
      optimizer.method: [bamsoo, random]
      optimizer.seed: [0, 1]
      optimizer:                   # a mapping value sets several keys below its key at once;
        - {label: paper, method: bamsoo, options.domain: s3}   # `label` names it in run names
    set:                           # optional overrides applied to every run
      optimizer.budget: 20

Paths in a sweep file (`base`, and path values such as `object.mesh`) are relative to the sweep file, paths
given with `--set` to the working folder. Each run is named by its matrix values plus the digest of its
resolved config, so re-running a sweep finds the runs it already has and a changed matrix adds only new ones.
"""

from __future__ import annotations

import itertools
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from quatgrasp.errors import InputError
from quatgrasp.experiment.config import (BUNDLED_GRIPPERS, PATH_KEYS, Config, ConfigError, apply_overrides,
                                         load_config, read_yaml_mapping)
from quatgrasp.report.sweep_rows import BASE_AXIS, value_label

SWEEP_KEYS = ("name", "base", "matrix", "set")
#: The entry of a mapping matrix value that names it (not a config key).
LABEL_KEY = "label"
_NAME_PATTERN = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")


@dataclass(frozen=True)
class RunPlan:
    """One run of a sweep: its folder name, matrix values, the overrides that made it, and its config."""

    name: str
    matrix_values: dict[str, Any]
    base: Path
    overrides: tuple[str, ...]
    config: Config = field(compare=False, repr=False)

    @property
    def digest(self) -> str:
        """The hash of the run's resolved config (also the tail of its folder name)."""
        return self.config.digest()


@dataclass(frozen=True)
class SweepSpec:
    """A parsed, validated sweep file and the runs it expands to, in matrix order."""

    name: str
    path: Path
    bases: tuple[Path, ...]
    matrix: dict[str, list[Any]]
    settings: dict[str, Any]
    runs: tuple[RunPlan, ...]

    @property
    def axes(self) -> list[str]:
        """The matrix keys that name a run (with `base` first when there are several base configs)."""
        return ([BASE_AXIS] if len(self.bases) > 1 else []) + list(self.matrix)


def _reads_back(text: str) -> bool:
    """Whether plain `text` parses as YAML to the same string (so it needs no quotes; blanks always do)."""
    try:
        return text == text.strip() and "\n" not in text and yaml.safe_load(text) == text
    except yaml.YAMLError:
        return False


def format_override(key: str, value: Any) -> str:
    """`key=value` with the value written so the config's YAML override parser reads back exactly `value`."""
    if isinstance(value, str):
        text = value if _reads_back(value) else yaml.safe_dump(value, width=10_000).strip()
    else:
        text = yaml.safe_dump(value, default_flow_style=True, width=10_000).strip()
    text = text.removesuffix("\n...").removesuffix("...").strip()
    return f"{key}={text}"


def run_name(matrix_values: dict[str, Any], digest: str) -> str:
    """The run's folder name: matrix key leaves and values, then the digest (`method-soo_seed-0_1a2b3c4d`)."""
    labels = [f"{key.rpartition('.')[2]}-{value_label(value)}" for key, value in matrix_values.items()]
    return "_".join(labels + [digest[:8]])


def _absolute_path_value(key: str, value: Any, folder: Path) -> Any:
    """A path-valued override (`object.mesh`, a gripper MJCF) made absolute against the sweep file's folder."""
    if key not in PATH_KEYS or not isinstance(value, str):
        return value
    if key == "gripper.model" and value in BUNDLED_GRIPPERS:
        return value
    return str((folder / Path(value).expanduser()).resolve())


def _parse_bases(raw: Any, path: Path, problems: list[str]) -> list[Path]:
    """The base config paths, resolved against the sweep file's folder and checked to exist."""
    entries = [raw] if isinstance(raw, str) else raw
    if not isinstance(entries, list) or not entries or not all(isinstance(entry, str) for entry in entries):
        problems.append(f"{path}: base: must be a config path or a non-empty list of config paths")
        return []
    bases = [(path.parent / entry).resolve() for entry in entries]
    for entry, base in zip(entries, bases):
        if not base.is_file():
            problems.append(f"{path}: base: config file not found: {entry} ({base})")
    stems = [base.stem for base in bases]
    if len(set(stems)) != len(stems):
        problems.append(f"{path}: base: two configs share a file name ({', '.join(stems)}); runs would collide")
    return bases


def _resolve_matrix_value(key: str, value: Any, folder: Path) -> Any:
    """A matrix value with its path values made absolute; mapping values per sub-key."""
    if isinstance(value, dict):
        return {sub: _absolute_path_value(f"{key}.{sub}", item, folder) for sub, item in value.items()}
    return _absolute_path_value(key, value, folder)


def value_overrides(key: str, value: Any) -> list[str]:
    """The overrides of one matrix value: `key=value`, or `key.sub=item` per entry of a mapping value."""
    if isinstance(value, dict):
        return [format_override(f"{key}.{sub}", item) for sub, item in value.items() if sub != LABEL_KEY]
    return [format_override(key, value)]


def matrix_label(value: Any) -> Any:
    """How a matrix value appears in run names and tables: a mapping by its `label` (or its values joined)."""
    if isinstance(value, dict):
        return value.get(LABEL_KEY) or "-".join(value_label(item) for sub, item in value.items() if sub != LABEL_KEY)
    return value


def _parse_matrix(raw: Any, path: Path, problems: list[str]) -> dict[str, list[Any]]:
    """The matrix: dotted keys -> non-empty lists of distinct values, path values made absolute."""
    if not isinstance(raw, dict) or not raw:
        problems.append(f"{path}: matrix: is empty; give at least one key with a list of values, "
                        "e.g. optimizer.seed: [0, 1]")
        return {}
    matrix: dict[str, list[Any]] = {}
    for key, values in raw.items():
        if not isinstance(key, str) or not key.strip() or key == BASE_AXIS:
            problems.append(f"{path}: matrix: invalid key {key!r} (use dotted config keys; list configs in 'base')")
            continue
        if not isinstance(values, list) or not values:
            problems.append(f"{path}: matrix.{key}: must be a non-empty list of values")
            continue
        if any(isinstance(value, dict) and (not value or not all(isinstance(sub, str) for sub in value))
               for value in values):
            problems.append(f"{path}: matrix.{key}: a mapping value needs one or more dotted keys")
            continue
        resolved = [_resolve_matrix_value(key, value, path.parent) for value in values]
        labels = [value_label(matrix_label(value)) for value in resolved]
        repeated = sorted({label for label in labels if labels.count(label) > 1})
        if repeated:
            problems.append(f"{path}: matrix.{key}: two values share the name '{repeated[0]}'; give distinct "
                            "values (or distinct `label`s to mapping values)")
            continue
        matrix[key] = resolved
    return matrix


def _parse_settings(raw: Any, path: Path, problems: list[str]) -> dict[str, Any]:
    """The `set:` overrides for every run: a mapping of dotted keys to values."""
    if raw is None:
        return {}
    if not isinstance(raw, dict) or not all(isinstance(key, str) for key in raw):
        problems.append(f"{path}: set: must be a mapping of dotted config keys to values")
        return {}
    return {key: _absolute_path_value(key, value, path.parent) for key, value in raw.items()}


def _config_problem_lines(error: ConfigError, run_label: str) -> list[str]:
    """A ConfigError's lines with the run that caused them; the 'invalid config' header line is dropped."""
    lines = str(error).splitlines()
    details = [line for line in lines if not line.endswith(": invalid config")] or lines
    return [f"{line} (run {run_label})" for line in details]


def load_sweep(path: Path, overrides: list[str] = ()) -> SweepSpec:
    """Parse and validate a sweep file and expand it into runs; InputError lists every problem at once.

    `overrides` (`--set K=V`, relative paths against the working folder) apply to every run after `set:`.
    Every run's config is validated now, so a typo in a matrix key fails before anything runs.
    """
    path = Path(path).resolve()
    raw = read_yaml_mapping(path, "sweep file", "a mapping with 'base' and 'matrix'", empty_ok=False)
    problems = [f"{path}: unknown key '{key}'; a sweep file has {', '.join(SWEEP_KEYS)}"
                for key in raw if key not in SWEEP_KEYS]
    name = raw.get("name", path.stem)
    if not isinstance(name, str) or not _NAME_PATTERN.match(name):
        problems.append(f"{path}: name: must be letters, digits, '_', '.', '-' (a folder name)")
    if "base" not in raw:
        problems.append(f"{path}: base: required (the config file(s) every run starts from)")
    bases = _parse_bases(raw.get("base"), path, problems) if "base" in raw else []
    matrix = _parse_matrix(raw.get("matrix"), path, problems)
    settings = _parse_settings(raw.get("set"), path, problems)
    if problems:
        raise InputError("\n".join(problems))

    fixed = [format_override(key, value) for key, value in settings.items()] + list(overrides)
    try:
        apply_overrides({}, fixed)
    except ConfigError as error:
        raise InputError(str(error)) from None

    runs: list[RunPlan] = []
    seen_problems: dict[str, None] = {}
    for base in bases:
        for combination in itertools.product(*matrix.values()):
            values = {key: matrix_label(value) for key, value in zip(matrix, combination)}
            matrix_overrides = [override for key, value in zip(matrix, combination)
                                for override in value_overrides(key, value)]
            label = ", ".join(f"{key}={value_label(value)}" for key, value in values.items())
            if len(bases) > 1:
                values = {BASE_AXIS: base.stem, **values}
                label = f"base={base.stem}, {label}"
            # `set:` first, then the matrix, then the command line: the most specific source wins.
            run_overrides = tuple(fixed[: len(settings)] + matrix_overrides + fixed[len(settings):])
            try:
                config = load_config(base, run_overrides)
            except ConfigError as error:
                seen_problems.update(dict.fromkeys(_config_problem_lines(error, label)))
                continue
            runs.append(RunPlan(name=run_name(values, config.digest()), matrix_values=values, base=base,
                                overrides=run_overrides, config=config))
    if seen_problems:
        raise InputError("\n".join(f"{path}: {line}" for line in _merge_run_problems(list(seen_problems))))
    digests = {}
    for run in runs:
        if run.digest in digests:
            raise InputError(f"{path}: runs {digests[run.digest]} and {run.name} have the same resolved config; "
                             "a matrix key has no effect (or `set:` / --set overrides it)")
        digests[run.digest] = run.name
    return SweepSpec(name=name, path=path, bases=tuple(bases), matrix=matrix, settings=settings,
                     runs=tuple(runs))


def _merge_run_problems(lines: list[str]) -> list[str]:
    """Each distinct problem once, with the first run it occurred in and how many more share it."""
    by_problem: dict[str, list[str]] = {}
    for line in lines:
        problem, _, run = line.rpartition(" (run ")
        by_problem.setdefault(problem, []).append(run.removesuffix(")"))
    merged = []
    for problem, runs in by_problem.items():
        more = f" and {len(runs) - 1} more" if len(runs) > 1 else ""
        merged.append(f"{problem} (run {runs[0]}{more})")
    return merged

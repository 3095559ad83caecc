"""Experiment configs: safe YAML, validated by pydantic, every problem reported at once.

A config names an object mesh, how its rim points are chosen, the gripper, the optimiser and the simulator
settings. Paths inside a file are relative to that file; paths given with `--set` are relative to the
working folder. Unknown keys are rejected so a typo never silently falls back to a default.
"""

from __future__ import annotations

import copy
import dataclasses
import functools
import hashlib
import json
import math
import re
from pathlib import Path
from typing import Any, Literal

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, ValidationInfo, field_validator, model_validator

from quatgrasp.errors import InputError
from quatgrasp.resources import models_dir

# Keys holding file paths, as dotted locations; their values are made absolute while loading.
PATH_KEYS = ("object.mesh", "gripper.model")
# Free-form sections checked by their owners (SimSettings, the optimiser), whose messages start "key: ...".
NESTED_SECTIONS = ("sim", "optimizer.options")
_NESTED_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*): (.*)$", re.DOTALL)
# Gripper names resolved by quatgrasp.sim.load_gripper; any other value of gripper.model is a path.
BUNDLED_GRIPPERS = ("sdh", "parallel_jaw")


class ConfigError(InputError):
    """A config file or override is invalid; the message has one line per problem, naming the field."""


class _Section(BaseModel):
    """Base of every config section: unknown keys are errors, values are checked on assignment too."""

    model_config = ConfigDict(extra="forbid", validate_assignment=True)


class ObjectConfig(_Section):
    """The object to grasp: its mesh (metres after `scale`), which axis is up, mass or density, friction."""

    mesh: Path
    scale: float = Field(1.0, gt=0)
    up_axis: Literal["auto", "x", "y", "z", "-x", "-y", "-z"] = "auto"
    mass: float | None = Field(None, gt=0)
    density: float | None = Field(None, gt=0)
    friction: float = Field(0.8, ge=0)

    @field_validator("mesh")
    @classmethod
    def _mesh_exists(cls, mesh: Path) -> Path:
        if not mesh.is_file():
            raise ValueError(f"file not found: {mesh}")
        return mesh

    @model_validator(mode="after")
    def _mass_or_density(self) -> ObjectConfig:
        if self.mass is not None and self.density is not None:
            raise ValueError("give mass or density, not both")
        return self


class RimPointsConfig(_Section):
    """Where the gripper is placed: `count` points of `kinds` sampled with `seed`, or an explicit xyz list.

    Explicit `points` win: `count` then becomes their number (so `--set rim_points.points=...` works on a
    config that has a count).

    Kinds (see quatgrasp.objects.rim): "lip" (the top), "boundary" (open mesh edges), "edges" (sharp
    feature edges such as a goblet's stem joints).
    """

    count: int = Field(5, ge=1)
    seed: int = Field(0, ge=0)
    kinds: list[Literal["lip", "boundary", "edges"]] = Field(["lip", "boundary"], min_length=1)
    points: list[tuple[float, float, float]] | None = None

    @model_validator(mode="after")
    def _count_from_points(self) -> RimPointsConfig:
        if self.points is not None:
            if not self.points:
                raise ValueError("points: give at least one point or leave it out")
            object.__setattr__(self, "count", len(self.points))
        return self


class ApproachCone(_Section):
    """Orientations whose palm normal lies within `half_angle_deg` of `axis` (object frame), as grasp planners
    let their users restrict the approach direction; every method searches only these."""

    axis: tuple[float, float, float]
    half_angle_deg: float = Field(gt=0, le=180, allow_inf_nan=False)

    @field_validator("axis")
    @classmethod
    def _nonzero(cls, axis: tuple[float, float, float]) -> tuple[float, float, float]:
        if not all(map(math.isfinite, axis)) or math.hypot(*axis) < 1e-9:
            raise ValueError("must be a finite, non-zero direction [x, y, z]")
        return axis


class GripperConfig(_Section):
    """The hand: a bundled model name or an MJCF path, its grasp preset, the approach distance (m), and an
    optional cone of approach directions (`approach_cone`)."""

    model: str = "sdh"
    preset: str = "par"
    approach: float = Field(0.0, ge=0)
    approach_cone: ApproachCone | None = None


class GuideOptions(_Section):
    """When the guide sends an orientation to simulation (`quatgrasp.optim.guide`): its model score reaches
    `accept_above`, or `patience` model scores came in a row; at most `ratio` model scores per unit of
    budget, after which every orientation is simulated."""

    accept_above: float = Field(3.0, allow_inf_nan=False)
    patience: int = Field(7, ge=0)
    ratio: int = Field(20, ge=0)


class OptimizerConfig(_Section):
    """The search: method, budget (simulated grasps per rim point), seed, screening, batch size and options.

    `options` are the method's (`domain`, `split`, `kernel`, `eta`, `h_max`, ...; see `quatgrasp.optim`),
    validated by the method's options type and stored with its defaults filled in, so the resolved config
    pins every setting. `screen` answers orientations whose open hand already collides without simulating
    or spending budget; `batch` is how many orientations the optimiser proposes at a time; `guide`
    `kinematic` puts every orientation the screen lets through to the kinematic grasp model first
    (`quatgrasp.sim.kinematic`) and simulates it only where the model (`guide_options`) says so;
    `kinematic-lift` does the same with a model whose pinches must also hold the object's weight.
    """

    method: str = "bamsoo"
    budget: int = Field(300, gt=0)
    seed: int = Field(0, ge=0)
    screen: bool = True
    batch: int = Field(1, ge=1, le=1024)
    guide: Literal["kinematic", "kinematic-lift", "none"] = "kinematic"
    guide_options: GuideOptions = Field(default_factory=lambda: GuideOptions())
    options: dict[str, Any] = Field(default_factory=dict, validate_default=True)

    @field_validator("method")
    @classmethod
    def _known_method(cls, method: str) -> str:
        from quatgrasp.optim import method_spec

        try:
            method_spec(method)
        except InputError as error:
            raise ValueError(str(error).removeprefix("method: ")) from None
        return method

    @field_validator("budget")
    @classmethod
    def _budget_the_method_holds(cls, budget: int, info: ValidationInfo) -> int:
        from quatgrasp.optim import check_budget

        method = info.data.get("method")
        if method is not None:
            try:
                check_budget(method, budget)
            except InputError as error:
                raise ValueError(str(error).removeprefix("budget: ")) from None
        return budget

    @field_validator("options")
    @classmethod
    def _options_of_the_method(cls, options: dict[str, Any], info: ValidationInfo) -> dict[str, Any]:
        from quatgrasp.optim import OptionError, build_options

        method = info.data.get("method")
        if method is None:
            return options
        try:
            return dataclasses.asdict(build_options(method, options))
        except OptionError as error:
            raise ValueError(f"{error.option}: {error.detail} (method {method})") from None


class RaceConfig(_Section):
    """The answer stage's race (`quatgrasp.analysis.answer`): at most `trials` perturbed trials among the
    candidates, one round at a time on common draws; a sequential test drops a candidate whose rim-grasp rate
    under perturbation looks like `p0` or less and accepts one at `p1` or more, with Wald's error rates
    `alpha` (accepting a poor one) and `beta` (dropping a good one)."""

    trials: int = Field(30, ge=1)
    p0: float = Field(0.7, gt=0, lt=1)
    p1: float = Field(0.9, gt=0, lt=1)
    alpha: float = Field(0.05, gt=0, lt=0.5)
    beta: float = Field(0.1, gt=0, lt=0.5)

    @model_validator(mode="after")
    def _good_above_poor(self) -> RaceConfig:
        if self.p1 <= self.p0:
            raise ValueError(f"p1 ({self.p1:g}) must be above p0 ({self.p0:g})")
        return self


class RobustnessConfig(_Section):
    """Each rim point's answer (`quatgrasp.analysis.answer`): candidates raced under perturbation, the winner
    turned into its window, and the recommended grasp studied; `trials` 0 switches the stage off.

    Position noise is the radius (m) of a ball around the rim point, angle noise the largest rotation
    (degrees), friction scale the half-width of the factor range [1 - s, 1 + s]. Up to `candidates` distinct
    grasps of the best band (at least `candidate_separation_deg` apart, in `candidate_order`: by objective,
    or clearest of the band's edge first) are raced (`race`); with `recenter`, the winner's trials go on to
    `turn_trials`, it is turned towards the middle of its window as they saw it, and the turned grasp,
    simulated once, is recommended instead when it stays in the band. Then `trials` perturbations on draws
    of their own study the recommended grasp.
    """

    trials: int = Field(50, ge=0)
    candidates: int = Field(4, ge=1, le=50)
    candidate_separation_deg: float = Field(10.0, ge=0, le=180, allow_inf_nan=False)
    candidate_order: Literal["objective", "clearance"] = "clearance"
    race: RaceConfig = Field(default_factory=lambda: RaceConfig())
    recenter: bool = True
    turn_trials: int = Field(25, ge=0, le=1000)
    position_noise: float = Field(0.005, ge=0, allow_inf_nan=False)
    angle_noise_deg: float = Field(5.0, ge=0, le=180, allow_inf_nan=False)
    friction_scale: float = Field(0.3, ge=0, lt=1)

    @model_validator(mode="after")
    def _settings_that_act(self) -> RobustnessConfig:
        """Settings that would silently do nothing are errors: a race without one full round, a turn without
        race trials to turn by."""
        if self.trials and self.candidates > 1 and self.race.trials < self.candidates:
            raise ValueError(f"race.trials ({self.race.trials}) is fewer than one round of the {self.candidates} "
                             "candidates: the race would never run")
        if self.trials and self.recenter and self.candidates == 1:
            raise ValueError("recenter needs race trials to turn by, and one candidate is not raced: "
                             "give candidates >= 2 or recenter: false")
        # (the default is let through: a resolved config, read back on resume, holds every key)
        if not self.recenter and self.turn_trials not in (0, type(self).model_fields["turn_trials"].default):
            raise ValueError(f"turn_trials ({self.turn_trials}) are the turned winner's: they do nothing with "
                             "recenter: false")
        return self


class LogConfig(_Section):
    """What the run's MCAP log holds beyond the evaluations.

    `scene: true` adds the run as a Foxglove 3-D scene (object, table, hand posed per evaluation, contacts
    as arrows); off by default, as it grows the log by more than half (docs/how-to/viewing.md).
    """

    scene: bool = False


class Config(_Section):
    """A whole experiment. Defaults follow the paper: 5 rim points, 300 evaluations, BaMSOO, SDH PAR."""

    name: str = Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$", max_length=80)
    object: ObjectConfig
    rim_points: RimPointsConfig = Field(default_factory=RimPointsConfig)
    gripper: GripperConfig = Field(default_factory=GripperConfig)
    optimizer: OptimizerConfig = Field(default_factory=OptimizerConfig)
    sim: dict[str, Any] = Field(default_factory=dict, validate_default=True)
    robustness: RobustnessConfig = Field(default_factory=RobustnessConfig)
    log: LogConfig = Field(default_factory=LogConfig)

    @field_validator("sim", mode="after")
    @classmethod
    def _known_sim_settings(cls, sim: dict[str, Any]) -> dict[str, Any]:
        from quatgrasp.sim import SimSettings

        if "approach" in sim:
            raise ValueError("approach: set it as gripper.approach")
        known = [field.name for field in dataclasses.fields(SimSettings) if field.name != "approach"]
        unknown = sorted(set(sim) - set(known))
        if unknown:
            raise ValueError(f"unknown key(s) {', '.join(unknown)}; known: {', '.join(known)}")
        try:
            settings = SimSettings(**sim)
        except (TypeError, ValueError) as error:
            raise ValueError(str(error).removeprefix("sim.")) from None
        return {name: getattr(settings, name) for name in known}

    def resolved(self) -> dict[str, Any]:
        """The full config with defaults filled in and absolute paths, ready for JSON or YAML."""
        return self.model_dump(mode="json")

    def digest(self) -> str:
        """A short hash of the resolved config: equal configs give equal digests."""
        return config_digest(self.resolved())


def config_digest(resolved: dict[str, Any]) -> str:
    """12 hex digits of SHA-256 over the canonical JSON of a resolved config (key order does not matter).

    The digest names sweep runs, so it must not depend on where the checkout or the install lives: each
    path-valued key is hashed as what it points to (`location_free`), never as its absolute path.
    """
    canonical = json.dumps(location_free(resolved), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canonical.encode()).hexdigest()[:12]


def location_free(resolved: dict[str, Any]) -> dict[str, Any]:
    """A copy of a (possibly partial) resolved config whose paths are replaced by what identifies the file.

    A file inside the bundled models folder becomes `bundled:<path inside models/>`; any other existing
    file becomes `sha256:<content hash>` (a gripper: of every file in the folder holding its gripper.yaml,
    since its MJCF and meshes sit there); a path to nothing stays as it is. Bundled gripper names stay.
    """
    moved = copy.deepcopy(resolved)
    for dotted in PATH_KEYS:
        section, key = dotted.split(".")
        node = moved.get(section)
        if not isinstance(node, dict) or not isinstance(node.get(key), str):
            continue
        if dotted == "gripper.model" and node[key] in BUNDLED_GRIPPERS:
            continue
        node[key] = _file_identity(Path(node[key]), whole_folder=dotted == "gripper.model")
    return moved


def _file_identity(path: Path, whole_folder: bool) -> str:
    """`bundled:<relative>` for a bundled file, else `sha256:<hex>` of its content, else the path itself."""
    try:
        resolved = path.resolve()
        return "bundled:" + resolved.relative_to(models_dir().resolve()).as_posix()
    except (ValueError, FileNotFoundError, OSError):
        pass
    if whole_folder and path.is_file():
        path = path.parent
    if path.is_dir():
        files = sorted(file for file in path.rglob("*") if file.is_file())
        stamps = tuple((file.relative_to(path).as_posix(), *_stamp(file)) for file in files)
        return "sha256:" + _tree_hash(str(path), stamps)
    if path.is_file():
        return "sha256:" + _content_hash(str(path), *_stamp(path))
    return str(path)


def _stamp(path: Path) -> tuple[int, int]:
    """Size and modification time: a changed file is hashed again, an unchanged one is not."""
    stat = path.stat()
    return stat.st_size, stat.st_mtime_ns


@functools.lru_cache(maxsize=256)
def _content_hash(path: str, size: int, mtime_ns: int) -> str:
    """SHA-256 of a file's bytes (cached per size and modification time: sweeps digest each run's config)."""
    digest = hashlib.sha256()
    with open(path, "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


@functools.lru_cache(maxsize=64)
def _tree_hash(root: str, stamps: tuple[tuple[str, int, int], ...]) -> str:
    """SHA-256 over the relative names and contents of a folder's files."""
    digest = hashlib.sha256()
    for name, size, mtime_ns in stamps:
        digest.update(name.encode() + b"\0" + _content_hash(str(Path(root) / name), size, mtime_ns).encode())
    return digest.hexdigest()


def _plain(bound: Any) -> str:
    """A numeric bound as people write it: 0 rather than 0.0."""
    return f"{bound:g}" if isinstance(bound, float) else str(bound)


def _describe(error: dict[str, Any]) -> str:
    """One pydantic error as 'dotted.path: message', worded for people rather than for pydantic."""
    location = ".".join(str(part) for part in error["loc"])
    kind, context = error["type"], error.get("ctx", {})
    messages = {
        "missing": "required",
        "extra_forbidden": "unknown key",
        "greater_than": f"must be > {_plain(context.get('gt'))}",
        "greater_than_equal": f"must be >= {_plain(context.get('ge'))}",
        "less_than": f"must be < {_plain(context.get('lt'))}",
        "less_than_equal": f"must be <= {_plain(context.get('le'))}",
        "literal_error": f"must be one of {context.get('expected')}",
        "int_parsing": "must be an integer",
        "int_type": "must be an integer",
        "int_from_float": "must be an integer",
        "float_parsing": "must be a number",
        "float_type": "must be a number",
        "finite_number": "must be a finite number",
        "string_type": "must be a string",
        "model_type": "must be a mapping of keys to values",
        "dict_type": "must be a mapping of keys to values",
        "string_pattern_mismatch": "must be letters, digits, '_', '.', '-' (a folder name)",
    }
    if kind in messages:
        message = messages[kind]
    else:
        message = str(error["msg"]).removeprefix("Value error, ")
        nested = _NESTED_KEY.match(message)
        if location in NESTED_SECTIONS and nested:
            return f"{location}.{nested.group(1)}: {nested.group(2)}"
    return f"{location}: {message}" if location else message


def _parse_override(override: str) -> tuple[list[str], Any]:
    """Split 'a.b.c=value' into its key path and its value, parsed as a YAML scalar."""
    key, separator, text = override.partition("=")
    if not separator or not key.strip():
        raise ConfigError(f"--set {override}: expected KEY=VALUE, e.g. optimizer.budget=50")
    try:
        value = yaml.safe_load(text) if text.strip() else None
    except yaml.YAMLError as error:
        raise ConfigError(f"--set {override}: value is not valid YAML ({error.problem})") from error
    return [part.strip() for part in key.split(".")], value


def apply_overrides(raw: dict, overrides: list[str]) -> dict:
    """A copy of `raw` with each 'a.b.c=value' override set (intermediate mappings created as needed)."""
    result = copy.deepcopy(raw)
    problems = []
    for override in overrides:
        try:
            keys, value = _parse_override(override)
        except ConfigError as error:
            problems.append(str(error))
            continue
        node = result
        for depth, key in enumerate(keys[:-1]):
            child = node.setdefault(key, {})
            if not isinstance(child, dict):
                problems.append(f"--set {override}: {'.'.join(keys[: depth + 1])} is not a mapping")
                break
            node = child
        else:
            node[keys[-1]] = value
    if problems:
        raise ConfigError("\n".join(problems))
    return result


def _absolute_paths(raw: dict, base: Path) -> dict:
    """Make the path-valued keys of `raw` absolute against `base` (in place); bundled gripper names stay."""
    for dotted in PATH_KEYS:
        *parents, leaf = dotted.split(".")
        node = raw
        for key in parents:
            node = node.get(key) if isinstance(node, dict) else None
        if not isinstance(node, dict) or not isinstance(node.get(leaf), str):
            continue
        value = node[leaf]
        if dotted == "gripper.model" and value in BUNDLED_GRIPPERS:
            continue
        node[leaf] = str((base / Path(value).expanduser()).resolve())
    return raw


def read_yaml_mapping(path: Path, what: str = "config file", shape: str = "a mapping of keys to values",
                      empty_ok: bool = True) -> dict:
    """The top-level mapping of a YAML file (safe loader), or one ConfigError line naming the file.

    `what` names the kind of file in messages ("config file", "sweep file"); `shape` says what it must be.
    """
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError as error:
        raise ConfigError(f"{path}: {what} not found") from error
    except (OSError, UnicodeDecodeError) as error:
        raise ConfigError(f"{path}: cannot read {what} ({error})") from error
    try:
        raw = yaml.safe_load(text)
    except yaml.YAMLError as error:
        mark = getattr(error, "problem_mark", None)
        where = f"{path}:{mark.line + 1}" if mark is not None else str(path)
        raise ConfigError(f"{where}: invalid YAML ({getattr(error, 'problem', error)})") from error
    if raw is None and empty_ok:
        raw = {}
    if not isinstance(raw, dict):
        raise ConfigError(f"{path}: the {what} must be {shape}")
    return raw


def validate_config(raw: dict, source: str = "config") -> Config:
    """A `Config` from an already path-resolved dict, or ConfigError listing every problem."""
    try:
        return Config.model_validate(raw)
    except ValidationError as error:
        lines = [_describe(problem) for problem in error.errors(include_url=False)]
        raise ConfigError(f"{source}: invalid config\n" + "\n".join(lines)) from None


def load_config(path: Path, overrides: list[str] = ()) -> Config:
    """Read, override and validate a config file; raises ConfigError with one line per problem."""
    path = Path(path)
    raw = _absolute_paths(read_yaml_mapping(path), path.resolve().parent)
    raw = _absolute_paths(apply_overrides(raw, list(overrides)), Path.cwd())
    return validate_config(raw, source=str(path))

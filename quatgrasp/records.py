"""The records quatgrasp writes and reads: one typed definition each, their JSON form and JSON schema.

An `EvaluationRecord` is one orientation of one rim point's search, as the MCAP log holds it: where and
which orientation (rim point, iteration, quaternion, chart angles, tree cell), and the simulated grasp's
`GraspResult` (status, objective, epsilon, contacts, poses, ...). The search builds it with `from_result`,
the log writes `to_dict()` and readers (report, study, show, resume) get records back with `from_dict`,
so every module reads fields by name, never by string key. The log's JSON schema is generated from the
same definitions (`json_schema`).

JSON conventions: tuples are arrays; a float that is not finite (a volume that was not scored, the rim
distance of a grasp without contacts) is null and reads back as NaN; a field marked `omit_default` (an
evaluation's `screened`) is written only when it differs from its default. `to_dict` writes the fields in
their declared order, so a record read and written again gives the same bytes.
"""

from __future__ import annotations

import dataclasses
import math
import numbers
import types
import typing
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, ClassVar, TypeVar

import numpy as np

from quatgrasp.errors import InputError
from quatgrasp.sim.objective import (COLLISION_OBJECTIVE, DISTURBED_SUCCESS_OBJECTIVE, DROPPED_OBJECTIVE,
                                     MISSED_OBJECTIVE, NOT_LOCAL_SUCCESS_OBJECTIVE, RIM_GRASP_OBJECTIVE,
                                     SIMULATION_FAILURE_OBJECTIVE, SLIPPED_OBJECTIVE)
from quatgrasp.sim.result import STATUSES, GraspResult

Vector3 = tuple[float, float, float]
Quaternion = tuple[float, float, float, float]
R = TypeVar("R", bound="Record")



def doc(text: str, **extra: Any) -> Any:
    """A dataclass field's description (for the schema) and its other metadata."""
    return {"description": text, **extra}


def _finite_or_none(value: float) -> float | None:
    return value if math.isfinite(value) else None


class Record:
    """Base of the typed records: `from_dict`, `to_dict` and `json_schema` from the dataclass fields."""

    SCHEMA_NAME: ClassVar[str] = ""
    _codecs: ClassVar[tuple[tuple[str, Any, Any, bool, Any], ...] | None] = None

    @classmethod
    def _fields(cls) -> tuple[tuple[str, Any, Any, bool, Any], ...]:
        """(name, to-JSON, from-JSON, omit_default, default) per field, built once per class."""
        if cls.__dict__.get("_codecs") is None:
            hints = typing.get_type_hints(cls)
            codecs = []
            for item in dataclasses.fields(cls):
                encode, decode = _codec(hints[item.name])
                default = item.default if item.default is not dataclasses.MISSING else (
                    item.default_factory() if item.default_factory is not dataclasses.MISSING else dataclasses.MISSING)
                codecs.append((item.name, encode, decode, bool(item.metadata.get("omit_default")), default))
            cls._codecs = tuple(codecs)
        return cls._codecs

    def __eq__(self, other: object) -> bool:
        """Equal when their JSON forms are: NaN (null) equals NaN, as the log stores it."""
        if type(other) is not type(self):
            return NotImplemented
        return self.to_dict() == other.to_dict()

    __hash__ = None  # type: ignore[assignment]

    def to_dict(self) -> dict[str, Any]:
        """The JSON-ready form, fields in declared order."""
        out = {}
        for name, encode, _decode, omit, default in self._fields():
            value = getattr(self, name)
            if omit and value == default:
                continue
            out[name] = encode(value)
        return out

    @classmethod
    def from_dict(cls: type[R], data: Mapping[str, Any]) -> R:
        """A record from its JSON form; a missing field takes its default, a missing required one raises
        InputError naming it (as do unknown keys)."""
        if not isinstance(data, Mapping):
            raise InputError(f"{cls.SCHEMA_NAME or cls.__name__}: expected a mapping, got {type(data).__name__}")
        values = {}
        for name, _encode, decode, _omit, default in cls._fields():
            if name in data:
                value = data[name]
                try:
                    values[name] = decode(value) if value is not None else _decode_none(decode, name, cls)
                except (TypeError, ValueError) as error:
                    raise InputError(f"{cls.SCHEMA_NAME or cls.__name__}: field '{name}': {error}") from None
            elif default is dataclasses.MISSING:
                raise InputError(f"{cls.SCHEMA_NAME or cls.__name__}: missing field '{name}'")
        unknown = set(data) - {name for name, *_ in cls._fields()}
        if unknown:
            raise InputError(f"{cls.SCHEMA_NAME or cls.__name__}: unknown field(s) {', '.join(sorted(unknown))}")
        return cls(**values)

    @classmethod
    def json_schema(cls) -> dict[str, Any]:
        """The JSON schema (draft 2020-12) of `to_dict`'s output, from the fields, their types and docs."""
        hints = typing.get_type_hints(cls)
        properties, required = {}, []
        for item in dataclasses.fields(cls):
            prop = _schema_of(hints[item.name])
            if "description" in item.metadata:
                prop = {**prop, "description": item.metadata["description"]}
            if "enum" in item.metadata:
                prop = {**prop, "enum": list(item.metadata["enum"])}
            properties[item.name] = prop
            if item.default is dataclasses.MISSING and item.default_factory is dataclasses.MISSING:
                required.append(item.name)
        schema = {"type": "object", "properties": properties, "required": required}
        if cls.SCHEMA_NAME:
            schema = {"$schema": "https://json-schema.org/draft/2020-12/schema", "title": cls.SCHEMA_NAME,
                      "description": (cls.__doc__ or "").strip().split("\n\n")[0].replace("\n", " "), **schema}
        return schema


def _decode_none(decode: Any, name: str, cls: type) -> Any:
    """What a JSON null reads as: NaN for a float, None where the type allows it."""
    if decode is _read_float:
        return math.nan
    if getattr(decode, "optional", False):
        return None
    raise InputError(f"{cls.SCHEMA_NAME or cls.__name__}: field '{name}' must not be null")


def _optional(decode: Any) -> Any:
    def read(value: Any) -> Any:
        return None if value is None else decode(value)
    read.optional = True  # type: ignore[attr-defined]
    return read


def _strict(kind: type) -> Any:
    """The JSON reader of a scalar: the value as `kind`, or TypeError when JSON holds another type (a bool is
    no number, a number no text), so that a damaged log says which field is wrong instead of coercing it."""
    def read(value: Any) -> Any:
        truth = isinstance(value, (bool, np.bool_))
        if kind is float and isinstance(value, numbers.Real) and not truth:
            return float(value)
        if kind is int and isinstance(value, numbers.Integral) and not truth:
            return int(value)
        if (kind is bool and truth) or (kind is str and isinstance(value, str)):
            return kind(value)
        raise TypeError(f"expected {_JSON_TYPE_NAMES[kind]}, got {_shown(value)}")
    return read


_JSON_TYPE_NAMES = {float: "a number", int: "an integer", str: "text", bool: "true or false"}
_read_float = _strict(float)


def _shown(value: Any) -> str:
    """A value as an error message quotes it: its repr, cut at 40 characters."""
    text = repr(value)
    return text if len(text) <= 40 else text[:37] + "..."


def _codec(hint: Any) -> tuple[Any, Any]:
    """(to-JSON, from-JSON) for a field type."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        inner = [arg for arg in args if arg is not type(None)]
        encode, decode = _codec(inner[0])
        return (lambda value: None if value is None else encode(value)), _optional(decode)
    if hint is float:
        return _finite_or_none, _read_float
    if hint in (int, str, bool):
        return (lambda value: value), _strict(hint)
    if isinstance(hint, type) and issubclass(hint, Record):
        return (lambda value: value.to_dict()), hint.from_dict
    if origin is tuple:
        item = args[0]
        if item is float:
            return (lambda value: [v if math.isfinite(v) else None for v in value]), (
                lambda value: tuple(math.nan if v is None else _read_float(v) for v in _json_list(value)))
        encode, decode = _codec(item)
        return (lambda value: [encode(v) for v in value]), (lambda value: tuple(decode(v) for v in _json_list(value)))
    if origin is dict and args[1] is int:
        read_int = _strict(int)
        return (lambda value: dict(value)), (lambda value: {str(k): read_int(v) for k, v in _json_map(value).items()})
    if origin is dict and args[1] is not float:  # text values (package versions): as they are
        return (lambda value: dict(value)), (lambda value: {str(k): v for k, v in _json_map(value).items()})
    if origin is dict:
        return (lambda value: {k: _finite_or_none(v) for k, v in value.items()}), (
            lambda value: {str(k): math.nan if v is None else _read_float(v) for k, v in _json_map(value).items()})
    raise TypeError(f"records: no JSON form for {hint!r}")


def _json_list(value: Any) -> list[Any]:
    if not isinstance(value, (list, tuple)):
        raise TypeError(f"expected a list, got {_shown(value)}")
    return value


def _json_map(value: Any) -> Mapping[str, Any]:
    if not isinstance(value, Mapping):
        raise TypeError(f"expected a mapping, got {_shown(value)}")
    return value


def _schema_of(hint: Any) -> dict[str, Any]:
    """The JSON schema of one field type."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        inner = _schema_of([arg for arg in args if arg is not type(None)][0])
        if "type" in inner:
            return {**inner, "type": [inner["type"], "null"]}
        return {"anyOf": [inner, {"type": "null"}]}
    if hint is float:
        return {"type": ["number", "null"]}
    if hint is int:
        return {"type": "integer"}
    if hint is str:
        return {"type": "string"}
    if hint is bool:
        return {"type": "boolean"}
    if isinstance(hint, type) and issubclass(hint, Record):
        return hint.json_schema()
    if origin is tuple:
        if len(args) == 2 and args[1] is Ellipsis:
            return {"type": "array", "items": _schema_of(args[0])}
        return {"type": "array", "items": _schema_of(args[0]), "minItems": len(args), "maxItems": len(args)}
    if origin is dict and args[1] is int:
        return {"type": "object", "additionalProperties": {"type": "integer"}}
    if origin is dict and args[1] is not float:
        return {"type": "object", "additionalProperties": {"type": ["string", "null"]}}
    if origin is dict:
        return {"type": "object", "additionalProperties": {"type": ["number", "null"]}}
    raise TypeError(f"records: no schema for {hint!r}")


def _floats(values: Any) -> tuple[float, ...]:
    """A tuple of Python floats from an array or sequence (exact: numpy's `tolist`)."""
    return tuple(np.asarray(values, dtype=float).tolist())


# --------------------------------------------------------------------------------------------- evaluations
@dataclass(frozen=True, kw_only=True, eq=False)
class ContactRecord(Record):
    """A hand-object contact in the object frame, as the GWS scored it."""

    point: Vector3 = field(metadata=doc("the contact point, object frame (m)"))
    normal: Vector3 = field(metadata=doc("unit normal pointing into the object"))
    mu: float = field(metadata=doc("sliding friction coefficient"))
    torsion: float = field(default=0.0, metadata=doc("torsional friction (m) the GWS scored; 0 for a point contact"))


@dataclass(frozen=True, kw_only=True, eq=False)
class CellRecord(Record):
    """A tree cell of the partition: its depth and chart bounds (phi, psi, theta), radians."""

    depth: int = field(metadata=doc("depth in the partition tree (the root is 0)"))
    lower: Vector3 = field(metadata=doc("lower chart bounds (phi, psi, theta), radians"))
    upper: Vector3 = field(metadata=doc("upper chart bounds (phi, psi, theta), radians"))

    @classmethod
    def of(cls, cell: Any) -> CellRecord | None:
        """The record of an optimiser's cell (None for methods without cells)."""
        if cell is None:
            return None
        return cls(depth=int(cell.depth), lower=_floats(cell.lower), upper=_floats(cell.upper))


@dataclass(frozen=True, kw_only=True, eq=False)
class GraspPose(Record):
    """What a robot needs to execute a grasp, object frame: the flange pose, the TCP, the finger joints when
    closed, and where the object was then."""

    flange_pos: Vector3 = field(metadata=doc("the flange position, object frame (m)"))
    flange_quat: Quaternion = field(metadata=doc("unit quaternion (w, x, y, z)"))
    tcp: Vector3 = field(metadata=doc("the tool centre point, object frame (m)"))
    finger_joints: dict[str, float] = field(metadata=doc("rad or m"))
    object_pos: Vector3 = field(metadata=doc("the object's position after closing"))
    object_quat: Quaternion = field(metadata=doc("the object's orientation after closing (w, x, y, z)"))


#: The objective's range per band: (status, rim_local, disturbed) of a success, or the status alone.
_SUCCESS_BANDS = {(True, False): (RIM_GRASP_OBJECTIVE, RIM_GRASP_OBJECTIVE + 1.0),
                  (False, False): (NOT_LOCAL_SUCCESS_OBJECTIVE, RIM_GRASP_OBJECTIVE),
                  (True, True): (DISTURBED_SUCCESS_OBJECTIVE, NOT_LOCAL_SUCCESS_OBJECTIVE),
                  (False, True): (DISTURBED_SUCCESS_OBJECTIVE, NOT_LOCAL_SUCCESS_OBJECTIVE)}
_BANDS = {"object_slipped": (SLIPPED_OBJECTIVE, SLIPPED_OBJECTIVE + 1.0),
          "object_dropped": (DROPPED_OBJECTIVE, SLIPPED_OBJECTIVE),
          "object_missed": (MISSED_OBJECTIVE - 1.0, MISSED_OBJECTIVE),
          "collision_initially": (COLLISION_OBJECTIVE - 1.0, COLLISION_OBJECTIVE),
          "simulation_failure": (SIMULATION_FAILURE_OBJECTIVE, SIMULATION_FAILURE_OBJECTIVE)}


def objective_range(status: str, rim_local: bool = False, disturbed: bool = False) -> tuple[float, float]:
    """The closed range of objectives a grasp of this status (and, for a success, locality and disturbance)
    can have (`quatgrasp.sim.objective`)."""
    if status == "success":
        return _SUCCESS_BANDS[(bool(rim_local), bool(disturbed))]
    return _BANDS[status]


@dataclass(frozen=True, kw_only=True, eq=False)
class EvaluationRecord(Record):
    """One simulated grasp orientation at one rim point, with everything needed to rescore it."""

    SCHEMA_NAME: ClassVar[str] = "quatgrasp.Evaluation"

    rim_index: int = field(metadata=doc("which rim point of the run (0-based)"))
    rim_point: Vector3 = field(metadata=doc("the TCP position, object frame (m)"))
    iteration: int | None = field(metadata=doc("1-based per rim point; null for a grasp of the answer stage"))
    quaternion: Quaternion = field(metadata=doc("the flange orientation asked for: unit quaternion (w, x, y, z)"))
    angles: Vector3 = field(metadata=doc("hyperspherical chart (phi, psi, theta) of the quaternion, radians"))
    cell: CellRecord | None = field(default=None, metadata=doc("the tree cell it was asked for (tree methods)"))
    status: str = field(metadata=doc("the grasp's outcome", enum=STATUSES))
    objective: float = field(metadata=doc("the value the optimiser maximised (quatgrasp.sim.objective)"))
    epsilon: float = field(metadata=doc("signed GWS epsilon of the contacts after closing"))
    volume: float = field(default=math.nan, metadata=doc("GWS volume of a success; null when not scored"))
    center: Vector3 = field(metadata=doc("the object's centre of mass, the wrenches' origin"))
    torque_scale: float = field(metadata=doc("1 / r_max: torques in the wrench space are scaled by it"))
    cone_edges: int = field(metadata=doc("edges of each linearised friction cone"))
    flange_pos: Vector3 = field(metadata=doc("the flange position, object frame (m)"))
    flange_quat: Quaternion = field(metadata=doc("the flange orientation, unit quaternion (w, x, y, z)"))
    tcp: Vector3 = field(metadata=doc("the tool centre point, object frame (m)"))
    finger_joints: dict[str, float] = field(metadata=doc("finger joint values when closed (rad or m)"))
    object_pos: Vector3 = field(metadata=doc("the object's position after closing"))
    object_quat: Quaternion = field(metadata=doc("the object's orientation after closing"))
    steps: int = field(default=0, metadata=doc("simulated time of the episode, in steps"))
    wall_time_s: float = field(default=0.0, metadata=doc("the episode's wall time"))
    penetration: float = field(default=0.0, metadata=doc("deepest initial hand-object/table penetration (m)"))
    miss_distance: float = field(default=0.0, metadata=doc("closest hand-object distance after closing on air (m)"))
    slip: float = field(default=0.0, metadata=doc("object motion relative to the hand during the lift (m)"))
    rim_distance: float = field(default=math.nan, metadata=doc("farthest contact from the rim point (m)"))
    rim_local: bool = field(default=False, metadata=doc("every contact within the rim radius"))
    close_steps: int = field(default=0, metadata=doc("steps spent closing and settling"))
    replayed_steps: int = field(default=0, metadata=doc("of those, free-closing steps replayed, not simulated"))
    object_shift: float = field(default=0.0, metadata=doc("centre-of-mass shift of the object when closed (m)"))
    object_tilt: float = field(default=0.0, metadata=doc("tilt of the object's up axis when closed (rad)"))
    disturbed: bool = field(default=False, metadata=doc("shift or tilt beyond the sim settings' limits"))
    message: str = field(default="", metadata=doc("why a simulation failed"))
    timings: dict[str, float] = field(default_factory=dict, metadata=doc("seconds per part of the episode"))
    contacts: tuple[ContactRecord, ...] = field(default=(), metadata=doc("merged hand-object contacts"))
    screened: bool = field(default=False, metadata=doc(
        "answered by the collision precheck: not simulated, no budget", omit_default=True))

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise InputError(f"evaluation: unknown status {self.status!r} (expected one of {', '.join(STATUSES)})")
        low, high = objective_range(self.status, self.rim_local, self.disturbed)
        if not low <= self.objective <= high:
            raise InputError(f"evaluation: objective {self.objective} is outside [{low}, {high}], the band of a "
                             f"{self.status} (rim_local {self.rim_local}, disturbed {self.disturbed})")

    @classmethod
    def from_result(cls, rim_index: int, rim_point: Sequence[float], iteration: int | None,
                    quaternion: Sequence[float], result: GraspResult, cell: Any = None,
                    screened: bool = False) -> EvaluationRecord:
        """The record of `result`, simulated (or screened) at `rim_point` for `quaternion` (as asked: the
        optimiser's canonical quaternion), iteration `iteration` of the search, in tree cell `cell`."""
        from quatgrasp.geometry.s3 import to_hyperspherical

        q = np.asarray(quaternion, dtype=float)
        return cls(
            rim_index=int(rim_index), rim_point=_floats(rim_point), iteration=iteration,
            quaternion=_floats(q), angles=_floats(to_hyperspherical(q)), cell=CellRecord.of(cell),
            status=result.status, objective=float(result.objective), epsilon=float(result.epsilon),
            volume=float(result.volume), center=_floats(result.center), torque_scale=float(result.torque_scale),
            cone_edges=int(result.cone_edges), flange_pos=_floats(result.flange_pos),
            flange_quat=_floats(result.flange_quat), tcp=_floats(result.tcp),
            finger_joints={name: float(value) for name, value in result.finger_joints.items()},
            object_pos=_floats(result.object_pos), object_quat=_floats(result.object_quat),
            steps=int(result.steps), wall_time_s=float(result.wall_time_s), penetration=float(result.penetration),
            miss_distance=float(result.miss_distance), slip=float(result.slip),
            rim_distance=float(result.rim_distance), rim_local=bool(result.rim_local),
            close_steps=int(result.close_steps), replayed_steps=int(result.replayed_steps),
            object_shift=float(result.object_shift), object_tilt=float(result.object_tilt),
            disturbed=bool(result.disturbed), message=str(result.message),
            timings={name: float(value) for name, value in result.timings.items()},
            contacts=tuple(ContactRecord(point=_floats(c.point), normal=_floats(c.normal), mu=float(c.mu),
                                         torsion=float(c.torsion)) for c in result.contacts),
            screened=bool(screened))

    @property
    def is_rim_grasp(self) -> bool:
        """A local, undisturbed success: the objective's top band."""
        return self.objective >= RIM_GRASP_OBJECTIVE

    @property
    def band(self) -> tuple[str, bool, bool]:
        """The objective band: the status and, for a success, whether it is local and whether disturbed.
        Grasps of one band differ only by their epsilon."""
        success = self.status == "success"
        return self.status, success and self.rim_local, success and self.disturbed

    def grasp(self) -> GraspPose:
        """What a robot needs to execute it."""
        return GraspPose(flange_pos=self.flange_pos, flange_quat=self.flange_quat, tcp=self.tcp,
                         finger_joints=dict(self.finger_joints), object_pos=self.object_pos,
                         object_quat=self.object_quat)

    def rescored_volume(self) -> float:
        """The GWS volume of the logged contacts (0.0 without contacts): what the simulator reports for a
        success with `score_volume` on, bit for bit, for a record logged with it off."""
        from quatgrasp.quality import volume as gws_volume

        if not self.contacts:
            return 0.0
        points = np.array([c.point for c in self.contacts], dtype=float)
        normals = np.array([c.normal for c in self.contacts], dtype=float)
        mu = np.array([c.mu for c in self.contacts], dtype=float)
        torsion = np.array([c.torsion for c in self.contacts], dtype=float)
        return gws_volume(points, normals, mu, np.asarray(self.center, dtype=float), float(self.torque_scale),
                          int(self.cone_edges), torsion)

    def reported_volume(self) -> float | None:
        """The volume of a success as reported: the logged one, else rescored from the contacts; None for
        other statuses."""
        if self.status != "success":
            return None
        return float(self.volume) if math.isfinite(self.volume) else float(self.rescored_volume())


# ----------------------------------------------------------------------------------------- kinematic model
@dataclass(frozen=True, kw_only=True, eq=False)
class KinematicRecord(Record):
    """One orientation put to the kinematic grasp model by the search's guide, and whether it was simulated."""

    SCHEMA_NAME: ClassVar[str] = "quatgrasp.Kinematic"

    rim_index: int = field(metadata=doc("which rim point of the run (0-based)"))
    iteration: int = field(metadata=doc("the search's iteration it was asked at (its evaluation's, if simulated)"))
    quaternion: Quaternion = field(metadata=doc("the flange orientation: unit quaternion (w, x, y, z)"))
    score: float = field(metadata=doc("the model's score, told to the optimiser when not simulated"))
    band: str = field(metadata=doc("pinch, weak (kinematic-lift only), wide, touch or reach"))
    fingers: int = field(metadata=doc("fingers touching the object when closed"))
    rim_local: bool = field(metadata=doc("every contact within the rim radius"))
    epsilon: float = field(default=math.nan, metadata=doc("GWS epsilon of a (weak) pinch's contacts; null below"))
    rim_distance: float = field(default=math.nan, metadata=doc("farthest contact from the rim point (m)"))
    energy: float = field(default=0.0, metadata=doc("contact energy of the fingers that do not touch (m)"))
    simulated: bool = field(metadata=doc("whether the guide sent it to simulation"))
    passes: int = field(default=0, metadata=doc("collision passes the model took"))
    wall_time_s: float = field(default=0.0, metadata=doc("the model's wall time"))

    @classmethod
    def from_grasp(cls, rim_index: int, iteration: int, quaternion: Sequence[float], grasp: Any,
                   simulated: bool) -> KinematicRecord:
        """The record of a `quatgrasp.sim.kinematic.KinematicGrasp`."""
        return cls(rim_index=int(rim_index), iteration=int(iteration), quaternion=_floats(quaternion),
                   score=float(grasp.score), band=str(grasp.band), fingers=int(grasp.fingers),
                   rim_local=bool(grasp.rim_local), epsilon=float(grasp.epsilon),
                   rim_distance=float(grasp.rim_distance), energy=float(grasp.energy), simulated=bool(simulated),
                   passes=int(grasp.passes), wall_time_s=float(grasp.wall_time_s))


# --------------------------------------------------------------------------------- the answer stage
@dataclass(frozen=True, kw_only=True, eq=False)
class Trial(Record):
    """One re-simulation of a grasp under pose and friction noise (`quatgrasp.analysis.robustness`)."""

    status: str = field(metadata=doc("the perturbed grasp's status"))
    epsilon: float = field(metadata=doc("the perturbed grasp's signed GWS epsilon"))
    rim_local: bool = field(metadata=doc("every contact of the perturbed grasp within the rim radius"))
    position_offset: Vector3 = field(metadata=doc("TCP offset, object frame (m)"))
    rotation_vector: Vector3 = field(metadata=doc("turn applied on the left, object frame (rad)"))
    friction_factor: float = field(metadata=doc("every hand friction coefficient multiplied by it"))

    @property
    def local_success(self) -> bool:
        """A success with every contact local to the rim point: the rim grasp held."""
        return self.status == "success" and self.rim_local


@dataclass(frozen=True, kw_only=True, eq=False)
class Study(Record):
    """A perturbation study of one grasp: its noise, seed and trials, and what they add up to."""

    trials: int = field(metadata=doc("perturbed trials"))
    success_rate: float = field(metadata=doc("share of trials that succeed (null without trials)"))
    local_success_rate: float = field(metadata=doc("share of trials that stay rim grasps (null without trials)"))
    status_counts: dict[str, int] = field(metadata=doc("trials per status"))
    epsilon_mean: float = field(default=math.nan, metadata=doc("mean epsilon of the trials (null without trials)"))
    epsilon_q10: float = field(default=math.nan, metadata=doc("10 % quantile of the trials' epsilon"))
    epsilon_median: float = field(default=math.nan, metadata=doc("median of the trials' epsilon"))
    epsilon_q90: float = field(default=math.nan, metadata=doc("90 % quantile of the trials' epsilon"))
    position_noise: float = field(metadata=doc("radius of the TCP's ball (m)"))
    angle_noise_deg: float = field(metadata=doc("largest turn (degrees)"))
    friction_scale: float = field(metadata=doc("half-width of the friction factor's range"))
    seed: int = field(metadata=doc("seed of the trials' draws"))
    samples: tuple[Trial, ...] = field(default=(), metadata=doc("every trial (left out of summary.json)",
                                                                 omit_default=True))

    def without_samples(self) -> Study:
        """The statistics alone, as summary.json holds them."""
        return dataclasses.replace(self, samples=())

    @classmethod
    def of(cls, samples: Sequence[Trial], position_noise: float, angle_noise_deg: float, friction_scale: float,
           seed: int) -> Study:
        """The study of these trials: success shares, status counts and epsilon quantiles (10, 50, 90 %)."""
        count = len(samples)
        epsilons = np.array([t.epsilon for t in samples], dtype=float)
        finite = epsilons[np.isfinite(epsilons)]
        quantiles = np.quantile(finite, (0.1, 0.5, 0.9)) if finite.size else np.full(3, math.nan)
        counts: dict[str, int] = {}
        for trial in samples:
            counts[trial.status] = counts.get(trial.status, 0) + 1
        return cls(trials=count,
                   success_rate=sum(t.status == "success" for t in samples) / count if count else math.nan,
                   local_success_rate=sum(t.local_success for t in samples) / count if count else math.nan,
                   status_counts=counts, epsilon_mean=float(finite.mean()) if finite.size else math.nan,
                   epsilon_q10=float(quantiles[0]), epsilon_median=float(quantiles[1]),
                   epsilon_q90=float(quantiles[2]), position_noise=float(position_noise),
                   angle_noise_deg=float(angle_noise_deg), friction_scale=float(friction_scale), seed=int(seed),
                   samples=tuple(samples))


@dataclass(frozen=True, kw_only=True, eq=False)
class Candidate(Record):
    """A distinct grasp of the search's best band put to the answer stage's race, or the race's winner turned
    into its window (`iteration` null, `turned_from` the candidate it came from)."""

    iteration: int | None = field(metadata=doc("the search's evaluation; null for a turned grasp"))
    turned_from: int | None = field(default=None, metadata=doc("the candidate a turned grasp came from",
                                                               omit_default=True))
    quaternion: Quaternion = field(metadata=doc("the flange orientation: unit quaternion (w, x, y, z)"))
    objective: float = field(metadata=doc("its objective when simulated without perturbation"))
    epsilon: float = field(metadata=doc("its signed GWS epsilon without perturbation"))
    volume: float = field(default=math.nan, metadata=doc("GWS volume of a success, rescored from its contacts"))
    status: str = field(metadata=doc("its status without perturbation"))
    rim_local: bool = field(default=False, metadata=doc("every contact within the rim radius"))
    disturbed: bool = field(default=False, metadata=doc("closing moved or tilted the object beyond the limits"))
    grasp: GraspPose = field(metadata=doc("what a robot needs to execute it"))
    trials: int = field(metadata=doc("its perturbed trials: race rounds, or its study for a turned grasp"))
    successes: int = field(metadata=doc("trials that succeeded"))
    local_successes: int = field(metadata=doc("trials that stayed rim grasps (success, every contact local)"))
    dropped_after: int | None = field(default=None, metadata=doc(
        "the round after which the race dropped it", omit_default=True))
    samples: tuple[Trial, ...] = field(default=(), metadata=doc("its race trials, one a draw; not in summary.json",
                                                                 omit_default=True))

    @property
    def success_rate(self) -> float:
        return self.successes / self.trials if self.trials else math.nan

    @property
    def local_success_rate(self) -> float:
        return self.local_successes / self.trials if self.trials else math.nan

    @property
    def band(self) -> tuple[str, bool, bool]:
        """The objective band, as `EvaluationRecord.band`."""
        success = self.status == "success"
        return self.status, success and self.rim_local, success and self.disturbed

    def with_trials(self, samples: Sequence[Trial]) -> Candidate:
        """This candidate with these trials (a turned grasp's are its study's)."""
        return dataclasses.replace(self, trials=len(samples), successes=sum(t.status == "success" for t in samples),
                                   local_successes=sum(t.local_success for t in samples), samples=tuple(samples))

    @classmethod
    def of(cls, record: EvaluationRecord, samples: Sequence[Trial] = (), turned_from: int | None = None,
           dropped_after: int | None = None) -> Candidate:
        """A candidate from its evaluation (the search's, or a turned grasp's) and its trials."""
        return cls(iteration=record.iteration, turned_from=turned_from, quaternion=record.quaternion,
                   objective=record.objective, epsilon=record.epsilon,
                   volume=record.reported_volume() if record.status == "success" else math.nan,
                   status=record.status, rim_local=record.rim_local, disturbed=record.disturbed,
                   grasp=record.grasp(), trials=len(samples), successes=sum(t.status == "success" for t in samples),
                   local_successes=sum(t.local_success for t in samples), dropped_after=dropped_after,
                   samples=tuple(samples))


@dataclass(frozen=True, kw_only=True, eq=False)
class AnswerRecord(Record):
    """A rim point's answer: the candidates raced under common perturbations, the recommended one (maybe the
    winner turned into its window) and its own, fresh study."""

    SCHEMA_NAME: ClassVar[str] = "quatgrasp.Answer"

    rim_index: int = field(metadata=doc("which rim point of the run (0-based)"))
    rim_point: Vector3 = field(metadata=doc("the TCP position, object frame (m)"))
    candidates: tuple[Candidate, ...] = field(metadata=doc("the raced candidates, then the turned grasp"))
    recommended: int = field(metadata=doc("index into candidates"))
    rounds: int = field(metadata=doc("race rounds run: each gave every candidate still in it one trial"))
    race_seed: int = field(metadata=doc("seed of the race's perturbation stream"))
    stream: int = field(metadata=doc("the race's draws: round r is draw r of a stream this long"))
    study: Study = field(metadata=doc("the recommended grasp's study, on draws of its own"))
    simulations: int = field(metadata=doc("every grasp the answer stage simulated: race, turn, study"))
    wall_time_s: float = field(default=0.0, metadata=doc("the answer stage's wall time"))

    @property
    def chosen(self) -> Candidate:
        return self.candidates[self.recommended]


# -------------------------------------------------------------------------------------------- summaries
@dataclass(frozen=True, kw_only=True, eq=False)
class RimSummary(Record):
    """One rim point in summary.json: the best grasp its search found, what the search spent, and its answer
    (the raced candidates, the recommended one and its study)."""

    rim_index: int = field(metadata=doc("which rim point of the run (0-based)"))
    point: Vector3 | None = field(metadata=doc("the rim point, object frame (m); null when not known"))
    best_quaternion: Quaternion | None = field(default=None, metadata=doc("the best grasp's orientation (w, x, y, z)"))
    best_objective: float | None = field(default=None, metadata=doc("the best objective the search found"))
    best_epsilon: float | None = field(default=None, metadata=doc("the best grasp's signed GWS epsilon"))
    best_volume: float | None = field(default=None, metadata=doc("GWS volume of a best grasp that is a success"))
    status: str | None = field(default=None, metadata=doc("the best grasp's status; null before any evaluation"))
    best_iteration: int | None = field(default=None, metadata=doc("the best grasp's iteration (the earliest on ties)"))
    evaluations: int = field(default=0, metadata=doc("simulated grasps: what the budget counts"))
    screened: int = field(default=0, metadata=doc("orientations the collision precheck answered"))
    screen_limit_reached: bool = field(default=False, metadata=doc(
        "the screen's limit of rejections ended the search"))
    kinematic_evaluations: int = field(default=0, metadata=doc("orientations the guide put to the kinematic model"))
    first_success: int | None = field(default=None, metadata=doc(
        "simulated grasps up to and including the first success"))
    wall_time_s: float = field(default=0.0, metadata=doc("the rim point's wall time (s)"))
    best_grasp: GraspPose | None = field(default=None, metadata=doc("the best grasp's pose"))
    robustness: Study | None = field(default=None, metadata=doc("the recommended grasp's study, without trials"))
    candidates: tuple[Candidate, ...] = field(default=(), metadata=doc("the answer's candidates, without trials"))
    recommended: int | None = field(default=None, metadata=doc("index into candidates"))
    answer_simulations: int = field(default=0, metadata=doc("grasps the answer stage simulated"))

    @property
    def recommended_candidate(self) -> Candidate | None:
        """The candidate the answer recommends, None without an answer."""
        if self.recommended is None or not 0 <= self.recommended < len(self.candidates):
            return None
        return self.candidates[self.recommended]


@dataclass(frozen=True, kw_only=True, eq=False)
class RunSummary(Record):
    """A run's summary.json: per rim point its best grasp and answer, and the run's provenance."""

    name: str = field(metadata=doc("the config's name"))
    config_digest: str = field(metadata=doc("12 hex digits of the resolved config's digest"))
    method: str = field(metadata=doc("optimizer.method"))
    budget: int = field(metadata=doc("optimizer.budget"))
    seed: int = field(metadata=doc("optimizer.seed"))
    results_version: int = field(metadata=doc("the results version that made it (quatgrasp.RESULTS_VERSION)"))
    complete: bool = field(metadata=doc("every rim point's search ran to its end"))
    evaluations: int = field(metadata=doc("simulated grasps of every rim point's search"))
    screened: int = field(metadata=doc("orientations the collision precheck answered"))
    kinematic_evaluations: int = field(default=0, metadata=doc("orientations the guide put to the kinematic model"))
    wall_time_s: float = field(metadata=doc("the run's wall time (s); a resumed run's: its last resume alone"))
    rim_points: tuple[RimSummary, ...] = field(metadata=doc("one entry per rim point, in order"))
    versions: dict[str, str] = field(default_factory=dict, metadata=doc("quatgrasp, Python and packages"))
    git: str | None = field(default=None, metadata=doc(
        "commit of the checkout ('-dirty' with local changes); null outside one"))

    def rim(self, index: int) -> RimSummary:
        """The summary of rim point `index`; KeyError when the run has none."""
        for row in self.rim_points:
            if row.rim_index == index:
                return row
        raise KeyError(index)


# ----------------------------------------------------------------------------------------- sweep verdict
@dataclass(frozen=True, kw_only=True, eq=False)
class SweepVerdict(Record):
    """The CI verdict of a sweep, as its summary.json holds it: failed when more than `fail_share` of the rim
    points have best epsilon below `fail_under` (`quatgrasp.sweep.results.verdict`)."""

    fail_under: float | None = field(metadata=doc("the best-epsilon threshold; null: no verdict was asked for"))
    fail_share: float = field(metadata=doc("the share of rim points allowed below it"))
    below: int = field(metadata=doc("rim points below it (or without any epsilon)"))
    total: int
    failed: bool
    message: str = field(metadata=doc("one line for the terminal and the report"))


# ------------------------------------------------------------------------------------ study yardsticks
@dataclass(frozen=True, kw_only=True, eq=False)
class RobustCandidate(Record):
    """One of the distinct rim grasps the best-known search measured for R*, with its study's shares."""

    quaternion: Quaternion
    objective: float
    epsilon: float
    trials: int
    success_rate: float
    local_success_rate: float


#: The fields of a best-known entry that only a search with R* (`--robust`) writes.
R_STAR_FIELDS = ("robust_local_success", "robust_grasp", "robust_candidates", "robust_wall_time_s")


@dataclass(frozen=True, kw_only=True, eq=False)
class BestKnownPoint(Record):
    """One rim point of a best-known file (`quatgrasp best-known`): the best grasp a much larger search
    found there and, with `--robust`, R*.

    A file made without R* has no `robust_*` keys: `robust_candidates` None stands for that, and `to_dict`
    leaves the four out (with R* but no rim grasp they are null, null, [] and the time spent)."""

    object: str = field(metadata=doc("the config's name"))
    rim_index: int
    rim_point: Vector3
    best_objective: float
    best_epsilon: float = field(metadata=doc("epsilon of the best-objective grasp"))
    status: str = field(metadata=doc("status of the best-objective grasp"))
    best_quaternion: Quaternion
    best_success_epsilon: float | None = field(metadata=doc("the best epsilon of any success; null: none"))
    grid_best_objective: float = field(metadata=doc("the best objective of the grid, before the refinement"))
    success_share_on_grid: float
    rim_grasps_on_grid: int
    evaluations: int = field(metadata=doc("grid and refinement"))
    robust_local_success: float | None = field(default=None, metadata=doc(
        "R*: the local success of robust_grasp; null without a rim grasp"))
    robust_grasp: RobustCandidate | None = field(default=None, metadata=doc(
        "the candidate the runs would recommend among robust_candidates"))
    robust_candidates: tuple[RobustCandidate, ...] | None = field(default=None, metadata=doc(
        "the top distinct rim grasps measured for R*; absent: R* was not measured"))
    robust_wall_time_s: float | None = None
    wall_time_s: float

    def to_dict(self) -> dict[str, Any]:
        """The entry as the file holds it: without the R* fields when R* was not measured."""
        out = super().to_dict()
        if self.robust_candidates is None:
            for name in R_STAR_FIELDS:
                del out[name]
        return out

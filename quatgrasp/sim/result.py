"""What one simulated grasp returns: its status, score, contacts and poses (GraspResult), as the log stores it."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields
from typing import Any, Mapping

import numpy as np

from quatgrasp.quality import volume as gws_volume

STATUSES = ("success", "collision_initially", "object_missed", "object_slipped", "object_dropped",
            "simulation_failure")


@dataclass(frozen=True)
class Precheck:
    """Whether the open hand is free at a pose, its deepest penetration (m), and the `collision_initially`
    result of a blocked pose (None when free)."""

    free: bool
    penetration: float
    result: GraspResult | None = None


@dataclass(frozen=True)
class Contact:
    """A hand-object contact in the object frame: point, unit normal into the object, friction mu and the
    torsional friction (m) the GWS scored it with (0 for a point contact)."""

    point: np.ndarray
    normal: np.ndarray
    mu: float
    torsion: float = 0.0


@dataclass
class GraspResult:
    """Outcome of one simulated grasp. Poses are in the object frame; `object_pos/quat` after closing."""

    status: str
    objective: float
    epsilon: float
    volume: float  # GWS hull volume, computed for successes only (NaN otherwise, or with score_volume off)
    contacts: list[Contact]
    center: np.ndarray
    torque_scale: float
    cone_edges: int
    flange_pos: np.ndarray
    flange_quat: np.ndarray
    tcp: np.ndarray
    finger_joints: dict[str, float]
    object_pos: np.ndarray
    object_quat: np.ndarray
    steps: int
    wall_time_s: float
    penetration: float = 0.0  # deepest initial hand-object/table penetration (m)
    miss_distance: float = 0.0  # closest hand-object distance after closing on air (m)
    slip: float = 0.0  # object motion relative to the hand during the lift (m)
    rim_distance: float = float("nan")  # farthest contact from the rim point (m)
    rim_local: bool = False
    close_steps: int = 0  # steps spent closing and settling
    replayed_steps: int = 0  # of those, free-closing steps replayed from the recording instead of simulated
    object_shift: float = 0.0  # centre-of-mass displacement of the object from its rest pose when closed (m)
    object_tilt: float = 0.0  # angle between the object's up axis at rest and when closed (rad)
    disturbed: bool = False  # object_shift or object_tilt beyond SimSettings' max_object_shift / max_object_tilt
    message: str = ""
    timings: dict[str, float] = field(default_factory=dict)  # precheck_s, step_s, hull_s

    def to_dict(self) -> dict:
        """JSON-ready: arrays to lists, contacts to dicts, non-finite floats to None."""
        out = {name: _plain(getattr(self, name)) for name in _RESULT_FIELDS}
        out["contacts"] = [{name: _plain(getattr(c, name)) for name in _CONTACT_FIELDS} for c in self.contacts]
        return out


def _plain(value):
    """A JSON-ready copy of `value`: arrays to lists, numpy scalars to Python ones, non-finite floats to None."""
    if isinstance(value, np.ndarray):
        if value.ndim == 1 and value.dtype.kind == "f":  # the common case (poses, points), without recursing
            return [v if math.isfinite(v) else None for v in value.tolist()]
        return [_plain(v) for v in value.tolist()]
    if isinstance(value, (float, np.floating)):
        return float(value) if math.isfinite(value) else None
    if isinstance(value, np.integer):
        return int(value)
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, list):
        return [_plain(v) for v in value]
    return value


_RESULT_FIELDS = tuple(f.name for f in fields(GraspResult) if f.name != "contacts")
_CONTACT_FIELDS = tuple(f.name for f in fields(Contact))


def rescore_volume(record: Mapping[str, Any]) -> float:
    """GWS volume of a logged evaluation (`GraspResult.to_dict()`, as the MCAP log stores it) from its logged
    contacts, centre, torque scale and cone edges: the value the simulator reports for a success with
    `score_volume` on, bit for bit, for a record logged with it off. A contact without `torsion` (a log from
    before soft contacts) is a point contact; a record without contacts has volume 0.0."""
    contacts = record.get("contacts")
    if not contacts:
        return 0.0
    points = np.array([c["point"] for c in contacts], dtype=float)
    normals = np.array([c["normal"] for c in contacts], dtype=float)
    mu = np.array([c["mu"] for c in contacts], dtype=float)
    torsion = np.array([c.get("torsion", 0.0) for c in contacts], dtype=float)
    return gws_volume(points, normals, mu, np.asarray(record["center"], dtype=float), float(record["torque_scale"]),
                      int(record["cone_edges"]), torsion)

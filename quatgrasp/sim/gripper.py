"""The gripper contract: an MJCF hand plus a small `gripper.yaml` sidecar naming its flange, TCP and presets.

Any one-DOF-per-grasp gripper plugs into the simulator the same way: a root body (the flange, no joint of
its own), position actuators addressed by name, per preset an open and a close target for every actuator,
a TCP site fixed in the flange frame, and the palm normal (approach axis) in that frame.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np
import yaml

from quatgrasp.errors import InputError
from quatgrasp.resources import model_path

BUNDLED_GRIPPERS = ("sdh", "parallel_jaw")


@dataclass(frozen=True)
class Gripper:
    """A validated gripper with one preset chosen: everything the scene needs to attach and drive it."""

    name: str
    preset: str
    mjcf_path: Path
    root_body: str
    tcp_site: str
    tcp_local: np.ndarray  # (3,) TCP in the flange (root body) frame
    palm_normal: np.ndarray  # (3,) unit approach axis in the flange frame
    open_ctrl: dict[str, float]
    close_ctrl: dict[str, float]
    presets: tuple[str, ...]

    def spec(self) -> mujoco.MjSpec:
        """A fresh MjSpec of the gripper's MJCF (each scene attaches its own copy)."""
        return mujoco.MjSpec.from_file(str(self.mjcf_path))


def _sidecar_path(name_or_path: str | Path) -> Path:
    """Resolve a bundled name, a gripper.yaml path, or an MJCF path (with gripper.yaml beside it)."""
    text = str(name_or_path)
    if text in BUNDLED_GRIPPERS:
        return model_path(f"{text}/gripper.yaml")
    path = Path(text).expanduser()
    if path.is_dir():
        path = path / "gripper.yaml"
    elif path.suffix.lower() == ".xml":
        path = path.with_name("gripper.yaml")
    if not path.is_file():
        raise InputError(
            f"gripper '{text}': no such gripper (bundled: {', '.join(BUNDLED_GRIPPERS)}) "
            f"and no file {path}"
        )
    return path


def _targets(values: object, where: str, actuators: dict[str, tuple[float, float] | None]) -> dict[str, float]:
    """Validate one open/close target map: every actuator named once, numbers inside ctrlrange."""
    if not isinstance(values, dict):
        raise InputError(f"{where}: expected a mapping actuator -> target")
    unknown = sorted(set(values) - set(actuators))
    if unknown:
        raise InputError(f"{where}: unknown actuator(s) {unknown}; the MJCF has {sorted(actuators)}")
    missing = sorted(set(actuators) - set(values))
    if missing:
        raise InputError(f"{where}: missing target(s) for actuator(s) {missing}")
    targets: dict[str, float] = {}
    for name, value in values.items():
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not np.isfinite(value):
            raise InputError(f"{where}.{name}: expected a finite number, got {value!r}")
        bounds = actuators[name]
        if bounds is not None and not bounds[0] - 1e-9 <= value <= bounds[1] + 1e-9:
            raise InputError(f"{where}.{name}: {value} is outside the actuator's ctrlrange [{bounds[0]:g}, {bounds[1]:g}]")
        targets[name] = float(value)
    return targets


def load_gripper(name_or_path: str | Path, preset: str = "par") -> Gripper:
    """Load a bundled gripper ("sdh", "parallel_jaw") or a user's gripper.yaml / MJCF and check its contract."""
    sidecar = _sidecar_path(name_or_path)
    try:
        meta = yaml.safe_load(sidecar.read_text())
    except yaml.YAMLError as err:
        raise InputError(f"{sidecar}: not valid YAML ({err.__class__.__name__})") from err
    if not isinstance(meta, dict):
        raise InputError(f"{sidecar}: expected a mapping with keys mjcf, root_body, palm_normal, presets")
    for key in ("mjcf", "root_body", "palm_normal", "presets"):
        if key not in meta:
            raise InputError(f"{sidecar}: missing key '{key}'")

    mjcf = (sidecar.parent / str(meta["mjcf"])).resolve()
    if not mjcf.is_file():
        raise InputError(f"{sidecar}: mjcf file {mjcf} not found")
    try:
        model = mujoco.MjModel.from_xml_path(str(mjcf))
    except ValueError as err:
        first_line = str(err).strip().splitlines()[0] if str(err).strip() else "compile error"
        raise InputError(f"{mjcf}: MuJoCo cannot load it: {first_line}") from err

    root = str(meta["root_body"])
    root_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, root)
    if root_id < 0:
        raise InputError(f"{sidecar}: root_body '{root}' is not a body of {mjcf.name}")
    if model.body_jntnum[root_id] != 0:
        raise InputError(f"{sidecar}: root_body '{root}' must have no joint (the simulator adds a free joint)")

    normal = np.asarray(meta["palm_normal"], dtype=float) if isinstance(meta["palm_normal"], list) else None
    if normal is None or normal.shape != (3,) or not np.all(np.isfinite(normal)) or np.linalg.norm(normal) < 1e-9:
        raise InputError(f"{sidecar}: palm_normal must be three numbers, not all zero")

    presets = meta["presets"]
    if not isinstance(presets, dict) or not presets:
        raise InputError(f"{sidecar}: presets must be a non-empty mapping name -> {{tcp_site, open, close}}")
    if preset not in presets:
        raise InputError(f"gripper '{meta.get('name', sidecar.parent.name)}': unknown preset '{preset}' "
                         f"(available: {', '.join(map(str, presets))})")
    chosen = presets[preset]
    where = f"{sidecar}: presets.{preset}"
    if not isinstance(chosen, dict) or not {"tcp_site", "open", "close"} <= set(chosen):
        raise InputError(f"{where}: needs tcp_site, open and close")

    if model.nu == 0:
        raise InputError(f"{mjcf}: the gripper has no actuators")
    actuators: dict[str, tuple[float, float] | None] = {}
    for i in range(model.nu):
        name = model.actuator(i).name
        if not name:
            raise InputError(f"{mjcf}: actuator {i} has no name (the contract addresses actuators by name)")
        actuators[name] = tuple(model.actuator_ctrlrange[i]) if model.actuator_ctrllimited[i] else None
    open_ctrl = _targets(chosen["open"], f"{where}.open", actuators)
    close_ctrl = _targets(chosen["close"], f"{where}.close", actuators)

    site = str(chosen["tcp_site"])
    site_id = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_SITE, site)
    if site_id < 0:
        raise InputError(f"{where}.tcp_site: '{site}' is not a site of {mjcf.name}")
    if model.site_bodyid[site_id] != root_id:
        raise InputError(f"{where}.tcp_site: '{site}' must be a child of root_body '{root}' (fixed in the flange)")

    return Gripper(
        name=str(meta.get("name", sidecar.parent.name)),
        preset=preset,
        mjcf_path=mjcf,
        root_body=root,
        tcp_site=site,
        tcp_local=model.site_pos[site_id].copy(),
        palm_normal=normal / np.linalg.norm(normal),
        open_ctrl=open_ctrl,
        close_ctrl=close_ctrl,
        presets=tuple(map(str, presets)),
    )

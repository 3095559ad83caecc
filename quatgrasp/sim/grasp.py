"""One grasp, simulated and scored: `GraspSimulator.evaluate(rim_point, q) -> GraspResult`.

The episode follows RobWork's GraspTaskSimulator (docs/design.md, "One grasp"): place the open hand with
its TCP at the rim point and flange orientation q (object frame, w-first), check the approach for
collisions, close the preset on one command, settle, collect the hand-object contacts, score their wrench
space, lift 0.10 m and classify. The hand is a free body, gravity-compensated and welded to a mocap target, so it
collides with the table and friction can carry the object.

Each result is scored by `quatgrasp.sim.objective` (bands ordered by status, finite for every orientation);
the episode's state passes between its phases as one typed `EpisodeState`.
"""

from __future__ import annotations

import copy
import math
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from quatgrasp.errors import InputError
from quatgrasp.quality import epsilon as gws_epsilon
from quatgrasp.quality import epsilon_and_volume as gws_epsilon_and_volume
from quatgrasp.quality import merge_contacts
from quatgrasp.quality import torque_scale_for
from quatgrasp.sim.gripper import Gripper, load_gripper
from quatgrasp.sim.objective import objective_for
from quatgrasp.sim.result import Contact, GraspResult, Precheck
from quatgrasp.sim.scene import build_scene
from quatgrasp.sim.settings import SimSettings

STAGES = ("initial", "closed", "lifted")

# MuJoCo warnings that mean the state is not physical; an index array into data.warning.number (cheap to check)
_FAILURE_WARNING_IDS = tuple(int(w) for w in (
    mujoco.mjtWarning.mjWARN_BADQPOS, mujoco.mjtWarning.mjWARN_BADQVEL, mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_CONTACTFULL, mujoco.mjtWarning.mjWARN_CNSTRFULL))


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
    """One quaternion's matrix with MuJoCo's own arithmetic (not geometry.s3's vectorised one): the poses
    the simulator sets then match MuJoCo's to the bit, and a single call skips numpy's broadcasting cost."""
    mat = np.empty(9)
    mujoco.mju_quat2Mat(mat, q)
    return mat.reshape(3, 3)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a * b for single quaternions, with MuJoCo's arithmetic for the same reason as `_quat_to_mat`."""
    out = np.empty(4)
    mujoco.mju_mulQuat(out, a, b)
    return out


@dataclass(frozen=True)
class _FreeClose:
    """The fingers' recorded free closing: per-step finger state, the contact margins that make skipping
    it safe (twice the farthest a hand geom point moves in `stride` steps, or in one, plus 1 mm), and how far
    a point of each hand collision geom has moved at most by each step (`travel`, m, cumulative)."""

    qpos: np.ndarray  # (steps + 1, finger joints): row s = after s steps
    qvel: np.ndarray
    stride: int
    coarse_margin: float
    fine_margin: float
    travel: np.ndarray  # (steps + 1, hand collision geoms): farthest a point of each has moved, travel[0] = 0


class _Unstable(Exception):
    """The simulation went unstable (NaN, MuJoCo warning, object flung away)."""


def _as_index(addresses: np.ndarray) -> slice | np.ndarray:
    """A slice for consecutive addresses (a view, cheaper to index with), else the addresses themselves."""
    addresses = np.asarray(addresses, dtype=int)
    if len(addresses) and np.array_equal(addresses, np.arange(addresses[0], addresses[0] + len(addresses))):
        return slice(int(addresses[0]), int(addresses[0]) + len(addresses))
    return addresses


def checked_pose(rim_point: ArrayLike, q: ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(rim point (3,), unit quaternion (4,) w-first) of a grasp, or InputError naming the bad argument."""
    rim = np.asarray(rim_point, dtype=float)
    quat = np.asarray(q, dtype=float)
    if rim.shape != (3,) or not np.all(np.isfinite(rim)):
        raise InputError(f"rim_point: expected 3 finite numbers, got {rim_point!r}")
    if quat.shape != (4,) or not np.all(np.isfinite(quat)) or np.linalg.norm(quat) < 1e-12:
        raise InputError(f"q: expected 4 finite numbers (w, x, y, z), not all zero, got {q!r}")
    return rim, quat / np.linalg.norm(quat)


def object_frame_contacts(data: mujoco.MjData, hits: np.ndarray, object_body: int, is_object_geom: np.ndarray,
                          contact_model: str) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The contacts `hits` (indices into data.contact) between hand and object, in the object frame: points,
    normals into the object, friction mu and torsion.

    Torsion is the contact's own torsional friction (``friction[2]``, metres) where its condim lets it resist
    torsion (4 or 6), 0 for condim 3 or with ``contact_model: point``. The simulator and the kinematic model
    read their contacts through this one function, so that both score the same contacts the same way.
    """
    if hits.size == 0:
        return np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0)
    contact = data.contact
    if contact_model == "soft":
        torsion = np.where(contact.dim[hits] >= 4, contact.friction[hits, 2], 0.0)
    else:
        torsion = np.zeros(hits.size)
    normals = contact.frame[hits, :3].copy()
    # frame[:3] points geom1 -> geom2: into the object when it is geom2, out of it when it is geom1
    normals[is_object_geom[contact.geom1[hits]]] *= -1.0
    obj_pos = data.xpos[object_body]
    obj_rot = data.xmat[object_body].reshape(3, 3)
    points = (contact.pos[hits] - obj_pos) @ obj_rot
    return points, normals @ obj_rot, contact.friction[hits, 0].copy(), torsion


@dataclass
class EpisodeState:
    """What an episode learns as it goes, passed between its phases and read into the GraspResult."""

    penetration: float = 0.0
    miss_distance: float = 0.0
    slip: float = 0.0
    epsilon: float = 0.0
    volume: float = float("nan")
    rim_distance: float = float("nan")
    rim_local: bool = False
    message: str = ""
    object_shift: float = 0.0
    object_tilt: float = 0.0
    disturbed: bool = False
    # merged contacts: points, inward normals, friction, torsion
    contacts: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] = field(
        default_factory=lambda: (np.zeros((0, 3)), np.zeros((0, 3)), np.zeros(0), np.zeros(0)))
    close_steps: int = 0
    replayed_steps: int = 0
    fingers: np.ndarray | None = None  # finger joints when closed (None: read them where the episode ended)
    object_pose: np.ndarray | None = None  # object pose when closed (None: its rest pose)


ModelEdit = Callable[[mujoco.MjModel], None]
"""An edit of the compiled model (solver options, condims, ...) applied before the simulator's set-up."""
StepObserver = Callable[[mujoco.MjModel, mujoco.MjData], None]
"""Called after every simulated step of an episode (not of the set-up); it must not change the state."""

#: Statuses whose contacts are scored (the objective's bands of a closed grasp carry their epsilon).
SCORED_STATUSES = ("success", "object_slipped", "object_dropped")


@dataclass
class Placement:
    """The first phase of an episode: the open hand placed at the pose and its approach checked.

    `penetration` is the deepest hand-object or hand-table penetration met (m); `blocked` when it exceeds
    the settings' tolerance (the episode is then `collision_initially`, with no physics)."""

    rim: np.ndarray
    quat: np.ndarray
    flange: np.ndarray
    penetration: float
    blocked: bool
    started: float  # perf_counter() when the episode began
    timing: dict[str, float]


@dataclass
class Episode:
    """One episode's outcome: its GraspResult and, when a stage was asked for, a copy of MjData there."""

    result: GraspResult
    captured: mujoco.MjData | None = None


class GraspSimulator:
    """A compiled (object, gripper) scene that evaluates many grasp orientations without recompiling.

    `model` is the compiled MjModel (hand visual geoms group 2, hand collision geoms group 3, object
    group 1, table group 0). Every evaluation starts from the same reset state, so a result depends only
    on (rim_point, q): bit for bit, whatever was evaluated before.

    Hooks for studies of the simulator itself: `model_edits` change the compiled model before the object
    settles and the free close is recorded (so the set-up sees them too); `step_observer` is called after
    every step of an episode, which then steps one at a time (the same physics: MuJoCo's n steps are n
    single steps).
    """

    def __init__(self, obj, gripper: Gripper, settings: SimSettings = SimSettings(),
                 model_edits: Sequence[ModelEdit] = (), step_observer: StepObserver | None = None) -> None:
        self.obj = obj
        self.gripper = gripper
        self.settings = settings
        self.model, self.index = build_scene(obj, gripper, settings.timestep, settings.impratio,
                                             settings.weld_timeconst)
        for edit in model_edits:
            edit(self.model)
        self.data = mujoco.MjData(self.model)
        self._observe = (lambda: step_observer(self.model, self.data)) if step_observer is not None else None
        idx = self.index
        # Views of MjData's buffers, fixed for its lifetime (mj_resetData keeps them): the per-chunk checks
        # read them without the bindings building a new array each time.
        self._qpos, self._qvel, self._mocap_pos = self.data.qpos, self.data.qvel, self.data.mocap_pos
        self._warnings = self.data.warning.number
        self._finger_qpos, self._finger_dofs = _as_index(idx.finger_qpos), _as_index(idx.finger_dofs)
        self._object_xyz = slice(idx.object_qpos, idx.object_qpos + 3)
        self._object_linear = slice(idx.object_dof, idx.object_dof + 3)
        self._open = np.array([gripper.open_ctrl[n] for n in idx.actuator_names])
        self._close = np.array([gripper.close_ctrl[n] for n in idx.actuator_names])
        self._actuated_qpos = self.model.jnt_qposadr[self.model.actuator_trnid[idx.actuator_ids, 0]]
        self._center = np.asarray(obj.center_of_mass, dtype=float)
        self._torque_scale = torque_scale_for(obj.mesh.vertices, self._center)
        # Lookup tables, is a contact between these two geoms hand-object / hand-obstacle? (ngeom, ngeom)
        # flattened (entry g1 * ngeom + g2), as Python lists: a few contacts are looked up faster in a list
        # than through numpy's per-call overhead, and the tests run after every chunk
        self._hand_object_pairs = self._pair_table(idx.is_object_geom)
        self._hand_obstacle_pairs = self._pair_table(idx.is_object_geom | idx.is_table_geom)
        self._object_rest = self._settle_object()
        self._free_close = self._record_free_close()
        self._kinematic: dict[bool, Any] = {}  # lift -> its kinematic model (False: none can be built)

    @classmethod
    def from_config(cls, config: Mapping[str, Any], grasp_object=None, **hooks: Any) -> GraspSimulator:
        """The simulator of a resolved config (a `Config.resolved()` dict, or the Config itself): its object
        (or `grasp_object`, already loaded), gripper preset, approach and sim settings; `hooks` as in
        `GraspSimulator`."""
        from quatgrasp.objects import object_from_config

        if hasattr(config, "resolved"):
            config = config.resolved()
        gripper = load_gripper(config["gripper"]["model"], config["gripper"]["preset"])
        obj = grasp_object if grasp_object is not None else object_from_config(config["object"])
        return cls(obj, gripper, SimSettings.from_config(config), **hooks)

    # ----------------------------------------------------------------- set-up
    def _park_hand(self, data: mujoco.MjData) -> None:
        """Put the hand (and its target) far above the scene, out of every contact."""
        idx = self.index
        park = np.array([0.0, 0.0, float(self.obj.table_z) + 50.0])
        data.qpos[idx.hand_qpos:idx.hand_qpos + 3] = park
        data.qpos[idx.hand_qpos + 3:idx.hand_qpos + 7] = (1.0, 0.0, 0.0, 0.0)
        data.mocap_pos[idx.target_mocap] = park
        data.mocap_quat[idx.target_mocap] = (1.0, 0.0, 0.0, 0.0)

    def _settle_object(self) -> np.ndarray:
        """Let the object come to rest on the table once (0.5 s) and keep that pose as every episode's start."""
        model, data, idx = self.model, self.data, self.index
        mujoco.mj_resetData(model, data)
        self._park_hand(data)
        data.ctrl[idx.actuator_ids] = self._open
        mujoco.mj_step(model, data, nstep=max(1, int(round(0.5 / model.opt.timestep))))
        rest = data.qpos[idx.object_qpos:idx.object_qpos + 7].copy()
        if not np.all(np.isfinite(rest)):
            raise InputError(f"object '{self.obj.name}': unstable on the table (check its mass and inertia)")
        return rest

    def _open_fingers(self, data: mujoco.MjData) -> None:
        """Actuated joints at the preset's open targets, coupled joints following their leaders."""
        model, idx = self.model, self.index
        data.qpos[self._actuated_qpos] = self._open
        for follower, leader, poly in idx.coupled_joints:
            lead = data.qpos[leader] - model.qpos0[leader]
            data.qpos[follower] = model.qpos0[follower] + np.polyval(poly[::-1], lead)
        data.ctrl[idx.actuator_ids] = self._open

    def _fingers_at_rest(self) -> bool:
        """Whether every finger joint moves slower than the settings' rest velocity."""
        return max(map(abs, self._qvel[self._finger_dofs].tolist()), default=0.0) < self.settings.rest_velocity

    def _closing(self, done: int, settled: Callable[[], bool], after_chunk: Callable[[], None] | None = None,
                 per_step: Callable[[], None] | None = None, timing: dict[str, float] | None = None) -> int:
        """The one closing loop: step the closing command in chunks of `check_every` steps from step `done`
        until `settled()` (asked once `min_close_time` has passed) or `close_time`; returns the steps done.

        `after_chunk` runs after every chunk (the episode's sanity checks), `per_step` after every step.
        """
        settings, timestep = self.settings, self.model.opt.timestep
        chunk = settings.check_every
        close_steps = int(np.ceil(settings.close_time / timestep))
        min_steps = int(np.ceil(settings.min_close_time / timestep))
        while done < close_steps:
            self._advance(chunk, per_step, timing)
            done += chunk
            if after_chunk is not None:
                after_chunk()
            if done >= min_steps and settled():
                break
        return done

    def _advance(self, steps: int, per_step: Callable[[], None] | None = None,
                 timing: dict[str, float] | None = None) -> None:
        """`steps` mj_steps (one call, or one at a time with `per_step` after each), timed into `timing`."""
        tic = time.perf_counter()
        model, data = self.model, self.data
        if per_step is None:
            mujoco.mj_step(model, data, nstep=steps)
        else:
            for _ in range(steps):
                mujoco.mj_step(model, data)
                per_step()
        if timing is not None:
            timing["step_s"] += time.perf_counter() - tic

    def _record_free_close(self) -> _FreeClose | None:
        """The fingers' closing in free space, step by step until they rest (checked every `check_every`).

        Per step: finger qpos, qvel and a bound on how far any point of a hand collision geom moved (its
        centre's move plus rotation angle times its bounding radius). None when the free closing itself is
        unstable: every episode then simulates (and reports) it.
        """
        model, data, idx = self.model, self.data, self.index
        mujoco.mj_resetData(model, data)
        self._park_hand(data)
        self._open_fingers(data)
        data.ctrl[idx.actuator_ids] = self._close
        geoms = idx.hand_collision_geoms
        qpos, qvel, positions, rotations = [], [], [], []

        def sample() -> None:
            mujoco.mj_kinematics(model, data)
            hand_rot = data.xmat[idx.hand_body].reshape(3, 3)
            positions.append((data.geom_xpos[geoms] - data.xpos[idx.hand_body]) @ hand_rot)
            rotations.append(np.einsum("ji,gjk->gik", hand_rot, data.geom_xmat[geoms].reshape(-1, 3, 3)))
            qpos.append(data.qpos[idx.finger_qpos].copy())
            qvel.append(data.qvel[idx.finger_dofs].copy())

        sample()
        self._closing(0, self._fingers_at_rest, per_step=sample)
        unstable = data.warning.number[list(_FAILURE_WARNING_IDS)].any()
        if unstable or not (np.all(np.isfinite(qpos)) and np.all(np.isfinite(qvel))):
            return None
        chunk = self.settings.check_every
        pos, rot = np.array(positions), np.array(rotations)
        cos_angle = (np.einsum("sgij,sgij->sg", rot[:-1], rot[1:]) - 1.0) / 2.0
        angle = np.arccos(np.clip(cos_angle, -1.0, 1.0))
        geom_move = np.linalg.norm(pos[1:] - pos[:-1], axis=2) + angle * model.geom_rbound[geoms]
        step_move = geom_move.max(axis=1)
        windows = np.add.reduceat(step_move, np.arange(0, len(step_move), chunk))
        return _FreeClose(qpos=np.array(qpos), qvel=np.array(qvel), stride=chunk,
                          coarse_margin=2.0 * float(windows.max()) + 0.001,
                          fine_margin=2.0 * float(step_move.max()) + 0.001,
                          travel=np.vstack([np.zeros(len(geoms)), np.cumsum(geom_move, axis=0)]))

    def _near(self, qpos: np.ndarray) -> bool:
        """Whether a hand geom, fingers at `qpos`, is within the (temporarily set) margin of object or table."""
        model, data = self.model, self.data
        self._qpos[self._finger_qpos] = qpos
        mujoco.mj_kinematics(model, data)
        mujoco.mj_collision(model, data)
        return self._touches(self._hand_obstacle_pairs)

    def _last_clear_step(self) -> int | None:
        """The last free-closing step up to which the placed hand provably touched nothing, None if it never
        comes near (the whole closing is free).

        Coarse: every `stride` steps with a margin above the farthest any geom point moves in `stride` steps;
        the first near sample k means steps up to (k - 1) * stride were clear. Fine: the steps after that,
        one by one with a margin above one step's move, up to the first near one.
        """
        model, free = self.model, self._free_close
        geoms = self.index.hand_collision_geoms
        saved = model.geom_margin[geoms].copy()
        try:
            model.geom_margin[geoms] = free.coarse_margin
            coarse = range(0, len(free.qpos), free.stride)
            near = next((k for k in coarse if self._near(free.qpos[k])), None)
            if near is None:
                return None
            if near == 0:
                return 0
            model.geom_margin[geoms] = free.fine_margin
            clear = near - free.stride
            for step in range(clear + 1, near + 1):
                if self._near(free.qpos[step]):
                    break
                clear = step
            return clear
        finally:
            model.geom_margin[geoms] = saved

    def _replay_free_close(self, timing: dict[str, float]) -> tuple[int, bool]:
        """Jump the placed, closing hand to the last free-closing step that is safely clear of everything.

        Returns the steps skipped and whether the whole closing stayed clear (then the fingers are left at
        rest where they stopped, kinematics updated: a miss without simulating).
        """
        model, data, idx, free = self.model, self.data, self.index, self._free_close
        tic = time.perf_counter()
        clear = self._last_clear_step()
        untouched = clear is None
        start = len(free.qpos) - 1 if untouched else clear
        data.qpos[idx.finger_qpos] = free.qpos[start]
        data.qvel[idx.finger_dofs] = free.qvel[start]
        data.time = start * model.opt.timestep
        if untouched:
            mujoco.mj_forward(model, data)
        timing["replay_s"] = time.perf_counter() - tic
        return start, untouched

    # ------------------------------------------------------------- public API
    def evaluate(self, rim_point, q) -> GraspResult:
        """Simulate the grasp with TCP at `rim_point` and flange orientation `q` (object frame, w-first)."""
        return self._episode(rim_point, q).result

    def precheck(self, rim_point, q) -> Precheck:
        """The check `evaluate` starts with, alone: is the open hand free at this pose and along its approach?

        Costs one collision pass per approach step (no simulation). For a blocked pose, `result` is the
        `collision_initially` GraspResult that `evaluate` would return, so screening loses nothing.
        """
        placement = self._place(rim_point, q)
        if not placement.blocked:
            return Precheck(free=True, penetration=float(placement.penetration))
        result = self._result(placement, "collision_initially", EpisodeState(penetration=placement.penetration))
        return Precheck(free=False, penetration=float(placement.penetration), result=result)

    def final_state(self, rim_point, q, stage: str = "closed") -> mujoco.MjData:
        """A copy of MjData at `stage` ("initial", "closed", "lifted") of the same deterministic episode.

        If the episode ends before that stage (collision, miss) the copy is of the state where it ended.
        """
        if stage not in STAGES:
            raise InputError(f"stage: expected one of {', '.join(STAGES)}, got {stage!r}")
        return self._episode(rim_point, q, capture=stage).captured

    def kinematic_model(self, lift: bool = False) -> Any:
        """This scene's kinematic grasp model (`quatgrasp.sim.kinematic.KinematicModel`, checking that a pinch
        can hold the object's weight with `lift`), built on first use; None where the free closing is
        unstable (there is then nothing to walk)."""
        lift = bool(lift)
        if lift not in self._kinematic:
            from quatgrasp.sim.kinematic import KinematicModel

            self._kinematic[lift] = KinematicModel(self, lift=lift) if self._free_close is not None else False
        return self._kinematic[lift] or None

    def contact_depth(self) -> float:
        """The deepest hand-object penetration (m) among the current contacts, 0 without any: what a step
        observer reads after a step (the contacts are those of that step)."""
        hits = self._hand_contacts(self._hand_object_pairs)
        if hits.size == 0:
            return 0.0
        return max(0.0, -float(self.data.contact.dist[hits].min()))

    # -------------------------------------------------------------- episode
    def _episode(self, rim_point, q, capture: str | None = None) -> Episode:
        """Place and check, close and lift, score: the whole episode, with a copy of MjData at `capture`."""
        data = self.data
        placement = self._place(rim_point, q)
        state = EpisodeState(penetration=placement.penetration)
        captured: list[mujoco.MjData] = []

        def snapshot(stage: str) -> None:
            if capture == stage:
                captured.append(copy.copy(data))

        snapshot("initial")
        if placement.blocked:
            status = "collision_initially"
        else:
            try:
                status = self._close_and_lift(placement, state, snapshot)
            except _Unstable as err:
                status, state.message = "simulation_failure", str(err)
            except mujoco.FatalError as err:
                status, state.message = "simulation_failure", f"MuJoCo error: {err}"
        if status in SCORED_STATUSES:
            self._score(status, state, placement.timing)
        if capture is not None and not captured:
            captured.append(copy.copy(data))
        return Episode(self._result(placement, status, state), captured[0] if captured else None)

    def _place(self, rim_point, q) -> Placement:
        """Phase 1: reset, the object at rest, the open hand at the pose; the approach checked for collisions
        from `approach` back along the palm normal (stopping at the first blocked step)."""
        started = time.perf_counter()
        settings, model, data, idx = self.settings, self.model, self.data, self.index
        rim, quat, flange = self._pose(rim_point, q)
        timing = {"precheck_s": 0.0, "step_s": 0.0, "hull_s": 0.0, "replay_s": 0.0}
        mujoco.mj_resetData(model, data)
        data.qpos[idx.object_qpos:idx.object_qpos + 7] = self._object_rest
        self._open_fingers(data)
        pos_w, quat_w = self._to_world(flange, quat)
        normal_w = _quat_to_mat(quat_w) @ self.gripper.palm_normal
        penetration = 0.0
        tolerance = settings.collision_tolerance
        tic = time.perf_counter()
        if settings.approach > 0:
            count = int(np.ceil(settings.approach / settings.approach_step))
            for back in np.linspace(settings.approach, 0.0, count, endpoint=False):
                self._place_hand(pos_w - back * normal_w, quat_w)
                penetration = max(penetration, self._penetration())
                if penetration > tolerance:
                    break
        self._place_hand(pos_w, quat_w)
        if penetration <= tolerance:
            penetration = max(penetration, self._penetration())
        timing["precheck_s"] = time.perf_counter() - tic
        return Placement(rim, quat, flange, penetration, penetration > tolerance, started, timing)

    def _result(self, placement: Placement, status: str, state: EpisodeState) -> GraspResult:
        """The GraspResult of an episode that ended with `status`, read from `state` and MjData."""
        model, data, idx = self.model, self.data, self.index
        points, normals, mu, torsion = state.contacts
        objective = objective_for(status, state.epsilon, state.rim_local, state.penetration,
                                  state.miss_distance, state.disturbed)
        fingers = state.fingers if state.fingers is not None else data.qpos[idx.finger_qpos]
        obj_pose = state.object_pose if state.object_pose is not None else self._object_rest
        return GraspResult(
            status=status,
            objective=float(objective),
            epsilon=float(state.epsilon),
            volume=float(state.volume),
            contacts=[Contact(point=p, normal=n, mu=float(m), torsion=float(t))
                      for p, n, m, t in zip(points, normals, mu, torsion)],
            center=self._center.copy(),
            torque_scale=self._torque_scale,
            cone_edges=self.settings.cone_edges,
            flange_pos=placement.flange,
            flange_quat=placement.quat,
            tcp=placement.rim,
            finger_joints={name: float(v) for name, v in zip(idx.finger_joint_names, fingers)},
            object_pos=np.asarray(obj_pose[:3], dtype=float).copy(),
            object_quat=np.asarray(obj_pose[3:], dtype=float).copy(),
            steps=int(round(data.time / model.opt.timestep)),
            wall_time_s=time.perf_counter() - placement.started,
            penetration=state.penetration,
            miss_distance=state.miss_distance,
            slip=state.slip,
            rim_distance=state.rim_distance,
            rim_local=state.rim_local,
            close_steps=state.close_steps,
            replayed_steps=state.replayed_steps,
            object_shift=state.object_shift,
            object_tilt=state.object_tilt,
            disturbed=state.disturbed,
            message=state.message,
            timings=placement.timing,
        )

    def _pose(self, rim_point, q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Validated rim point and unit q, and the flange position in the object frame."""
        rim, quat = checked_pose(rim_point, q)
        flange = rim - _quat_to_mat(quat) @ self.gripper.tcp_local
        return rim, quat, flange

    def _to_world(self, pos: np.ndarray, quat: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Object frame -> world, through the object's settled rest pose."""
        rest_pos, rest_quat = self._object_rest[:3], self._object_rest[3:]
        return rest_pos + _quat_to_mat(rest_quat) @ pos, _quat_mul(rest_quat, quat)

    def _place_hand(self, pos: np.ndarray, quat: np.ndarray) -> None:
        idx, data = self.index, self.data
        data.qpos[idx.hand_qpos:idx.hand_qpos + 3] = pos
        data.qpos[idx.hand_qpos + 3:idx.hand_qpos + 7] = quat
        data.mocap_pos[idx.target_mocap] = pos
        data.mocap_quat[idx.target_mocap] = quat

    def _pair_table(self, other: np.ndarray) -> list[bool]:
        """Flattened (ngeom * ngeom) flags: True where one geom is a hand collision geom and the other is
        flagged in `other`; entry `g1 * ngeom + g2` is the pair (g1, g2)."""
        hand = self.index.is_hand_geom
        return ((hand[:, None] & other[None, :]) | (other[:, None] & hand[None, :])).ravel().tolist()

    def _touches(self, pairs: list[bool]) -> bool:
        """Whether any active contact's geom pair is True in `pairs` (a `_pair_table`): the same answer as
        ``_hand_contacts(pairs).size > 0``, without building the index array (it runs after every chunk)."""
        data = self.data
        if data.ncon == 0:
            return False
        contact, ngeom = data.contact, self.model.ngeom
        return any(excluded == 0 and pairs[g1 * ngeom + g2]
                   for (g1, g2), excluded in zip(contact.geom.tolist(), contact.exclude.tolist()))

    def _hand_contacts(self, pairs: list[bool]) -> np.ndarray:
        """Indices (ascending) of active contacts whose geom pair is True in `pairs` (a `_pair_table`)."""
        if self.data.ncon == 0:
            return np.zeros(0, dtype=int)
        contact, ngeom = self.data.contact, self.model.ngeom
        pairs_and_flags = enumerate(zip(contact.geom.tolist(), contact.exclude.tolist()))
        return np.array([i for i, ((g1, g2), excluded) in pairs_and_flags if excluded == 0 and pairs[g1 * ngeom + g2]],
                        dtype=int)

    def _penetration(self) -> float:
        """Deepest penetration of the hand into the object or the table at the current pose (0 if none)."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)
        hits = self._hand_contacts(self._hand_obstacle_pairs)
        if hits.size == 0:
            return 0.0
        return float(max(0.0, -self.data.contact.dist[hits].min()))

    def _miss_distance(self) -> float:
        """Closest distance between any hand collision geom and the object (capped at 0.2 m)."""
        cap = 0.2
        best = cap
        model, data, idx = self.model, self.data, self.index
        hand, obj = idx.hand_collision_geoms, idx.object_geoms
        # Bounding spheres bound each pair's distance from below: nearest pairs first, and a pair whose
        # bound is no closer than the best distance so far cannot change the minimum.
        centres = np.linalg.norm(data.geom_xpos[hand][:, None, :] - data.geom_xpos[obj][None, :, :], axis=2)
        bound = centres - model.geom_rbound[hand][:, None] - model.geom_rbound[obj][None, :]
        for flat in np.argsort(bound, axis=None, kind="stable"):
            i, j = divmod(int(flat), len(obj))
            if bound[i, j] >= best:
                break
            best = min(best, mujoco.mj_geomDistance(model, data, int(hand[i]), int(obj[j]), cap, None))
        return max(0.0, float(best))

    def _object_contacts(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Hand-object contacts in the object frame (`object_frame_contacts`)."""
        idx = self.index
        return object_frame_contacts(self.data, self._hand_contacts(self._hand_object_pairs), idx.object_body,
                                     idx.is_object_geom, self.settings.contact_model)

    def _check(self, start: np.ndarray) -> None:
        """Raise _Unstable on NaN state, a MuJoCo failure warning or an object flung far away."""
        warnings = self._warnings.tolist()
        if any(warnings[i] for i in _FAILURE_WARNING_IDS):
            raise _Unstable("MuJoCo reported an unstable state (bad qpos/qvel/qacc or full buffers)")
        qpos = self._qpos
        # one sum: NaN or inf anywhere propagates (Python's sum of a short list beats numpy's call overhead)
        if not math.isfinite(sum(qpos.tolist()) + sum(self._qvel.tolist())):
            raise _Unstable("NaN in the state")
        offset = qpos[self._object_xyz] - start
        if offset @ offset > self.settings.far_distance ** 2:
            raise _Unstable("object flung away")

    def _close_and_lift(self, placement: Placement, state: EpisodeState, snapshot: Callable[[str], None]) -> str:
        """Phase 2: close on one command, settle, collect the contacts, lift and classify; fills `state`."""
        settings, model, data, idx = self.settings, self.model, self.data, self.index
        timing = placement.timing
        rest = self._object_rest[:3]
        data.ctrl[idx.actuator_ids] = self._close
        done = 0
        if settings.replay_free_close and self._free_close is not None:
            done, untouched = self._replay_free_close(timing)
            state.replayed_steps = done
            if untouched:  # the fingers closed to rest without coming near the object or the table
                state.close_steps = done
                snapshot("closed")
                state.fingers = data.qpos[idx.finger_qpos].copy()
                state.miss_distance = self._miss_distance()
                return "object_missed"

        def settled() -> bool:
            if not self._fingers_at_rest():
                return False
            velocity = self._qvel[self._object_linear]
            # an object knocked away (no hand contact) need not come to rest before the miss is clear
            return (math.sqrt(velocity @ velocity) < settings.object_rest_speed
                    or not self._touches(self._hand_object_pairs))

        state.close_steps = self._closing(done, settled, after_chunk=lambda: self._check(rest),
                                          per_step=self._observe, timing=timing)
        snapshot("closed")
        state.fingers = data.qpos[idx.finger_qpos].copy()
        state.object_pose = data.qpos[idx.object_qpos:idx.object_qpos + 7].copy()
        state.object_shift, state.object_tilt = self._disturbance(state.object_pose)
        state.disturbed = (state.object_shift > settings.max_object_shift
                           or state.object_tilt > settings.max_object_tilt)

        points, normals, mu, torsion = self._object_contacts()
        if len(points) == 0:
            state.miss_distance = self._miss_distance()
            return "object_missed"
        tic = time.perf_counter()
        state.contacts = merge_contacts(points, normals, mu, settings.contact_merge_tol, torsion=torsion)
        points = state.contacts[0]
        timing["hull_s"] = time.perf_counter() - tic
        # rim locality in the object's rest frame: where on the object the fingers closed
        state.rim_distance = float(np.linalg.norm(points - placement.rim, axis=1).max())
        state.rim_local = settings.rim_radius is None or state.rim_distance <= settings.rim_radius

        relative_before = self._object_in_hand()
        lift_start = data.mocap_pos[idx.target_mocap].copy()
        lift_steps = max(1, int(np.ceil(settings.lift_time / model.opt.timestep)))
        lift_chunk = max(1, min(settings.check_every, 5))
        done = 0
        while done < lift_steps:
            done = min(lift_steps, done + lift_chunk)
            s = done / lift_steps
            self._mocap_pos[idx.target_mocap] = lift_start + (0.0, 0.0, settings.lift_height * s * s * (3 - 2 * s))
            self._advance(lift_chunk, self._observe, timing)
            self._check(rest)
            if not self._touches(self._hand_object_pairs):
                snapshot("lifted")
                return "object_dropped"
        hold_steps = int(np.ceil(settings.hold_time / model.opt.timestep))
        if hold_steps:
            self._advance(hold_steps, self._observe, timing)
            self._check(rest)
        snapshot("lifted")
        mujoco.mj_forward(model, data)  # contacts of the final state
        if not self._touches(self._hand_object_pairs):
            return "object_dropped"
        state.slip = float(np.linalg.norm(self._object_in_hand() - relative_before))
        if state.slip > settings.slip_threshold:
            return "object_slipped"
        return "success"

    def _score(self, status: str, state: EpisodeState, timing: dict[str, float]) -> None:
        """GWS epsilon of the closed grasp's contacts, and its volume for a success (unless `score_volume`
        is off), once the status is known: the volume needs qhull's full hull, epsilon only the facets
        nearest the origin (or a least-squares distance when the origin is outside)."""
        tic = time.perf_counter()
        points, normals, mu, torsion = state.contacts
        args = (points, normals, mu, self._center, self._torque_scale, self.settings.cone_edges, torsion)
        if status == "success" and self.settings.score_volume:
            state.epsilon, state.volume = gws_epsilon_and_volume(*args)
        else:
            state.epsilon = gws_epsilon(*args)
        timing["hull_s"] += time.perf_counter() - tic

    def _disturbance(self, pose: np.ndarray) -> tuple[float, float]:
        """Centre-of-mass shift (m) and up-axis tilt (rad) of the object at `pose` (qpos) from its rest pose."""
        rest_rot, rot = _quat_to_mat(self._object_rest[3:]), _quat_to_mat(pose[3:])
        shift = (pose[:3] + rot @ self._center) - (self._object_rest[:3] + rest_rot @ self._center)
        cos_tilt = float(np.clip(rest_rot[:, 2] @ rot[:, 2], -1.0, 1.0))
        return float(np.linalg.norm(shift)), float(np.arccos(cos_tilt))

    def _object_in_hand(self) -> np.ndarray:
        """The object's centre of mass in the hand (flange) frame."""
        data, idx = self.data, self.index
        offset = data.xipos[idx.object_body] - data.xpos[idx.hand_body]
        return offset @ data.xmat[idx.hand_body].reshape(3, 3)

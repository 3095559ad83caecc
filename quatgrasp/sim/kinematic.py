"""A kinematic grasp model: where the fingers would stop, and how good a grasp they would make, without physics.

`KinematicModel(simulator).evaluate(rim_point, q)` places the open hand exactly as the simulator's episode
does and walks the fingers along the simulator's own recorded free closing, GraspIt!'s "auto-grasp"
(Miller and Allen 2004): a link that touches the object or the table stops its joint and the joints above
it, the other joints close on. The object does not move. The touching contacts are scored as the simulator
scores them (merged, soft-finger GWS epsilon) and the outcome is put in bands like the objective's:

    two or more fingers touch, every contact within the rim radius   3 + g(eps)               [3, 4)
      (with `lift`: and the pinch can hold the object's weight)
    with `lift`, a local pinch that cannot hold the weight          2.5 + (1 - r) / 2          [2.5, 3)   r: lift shortfall
    two or more fingers touch, not local                           2 + (1 - tanh(x / 5 cm)) / 2   x: distance beyond the rim radius
    one finger touches                                            1 + (1 - tanh(E / 5 cm)) / 2   E: energy of the nearest other finger
    no finger touches                                                -tanh(E / 5 cm)          (-1, 0]    E: mean energy of the fingers

with g the objective's epsilon band and E a finger pad's contact energy after GraspIt!'s contactEnergy: its
distance to the object plus 5 cm per unit of misalignment (1 - cos of the angle between the pad's closing
direction and the direction to the surface). So the score points somewhere even where nothing touches.

With `lift` (`optimizer.guide: kinematic-lift`) a pinch must also hold the object's weight where the weight
twists it: at a rim point where the weight's torque (mass x g x the horizontal distance from the rim point
to the centre of mass) reaches `LIFT_TORQUE_NM`, the lift shortfall r is the distance from the pure upward
force at the centre of mass to the cone of the pinch's contact wrenches (`quatgrasp.quality.cone_distance`;
0 when the contacts can produce it), and a pinch with r above `LIFT_SHORTFALL` is a "weak" pinch, graded by
r below the pinch band. On pans most kinematic pinches are weak ones that pivot or slip on the lift; on
light objects the check is not made, because it would turn away pinches that hold (docs/kinematic.md).

What it cannot see: the object moving. A first finger that shoves the object into the second, a wrap that
holds only because the object rotates into the hand, a slip or a drop on the lift; its top band is a
kinematic pinch, not a simulated success. Its cost is a few dozen collision passes on a copy of the model in
which only the closing fingers collide, and only with the object and the table (`docs/kinematic.md`).
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass, field, replace

import mujoco
import numpy as np

from quatgrasp.quality import cone_distance, grasp_wrenches, merge_contacts
from quatgrasp.quality import epsilon as gws_epsilon
from quatgrasp.sim.objective import band
from quatgrasp.sim.grasp import GraspSimulator, checked_pose, object_frame_contacts

#: Score bands: the lower edge of a kinematic pinch at the rim point (two fingers, local), a wide pinch, one
#: finger touching; below 0 nothing touches.
PINCH_SCORE = 3.0
WEAK_SCORE = 2.5
WIDE_SCORE = 2.0
TOUCH_SCORE = 1.0
#: With `lift`: the largest lift shortfall of a pinch (the sine of the upward force's angle to the contact
#: wrenches' cone, about 11.5 degrees); chosen on the development objects (docs/kinematic.md).
LIFT_SHORTFALL = 0.2
#: With `lift`: the weight's torque about the rim point (N m) from which a pinch is checked: about what a
#: two-pad pinch's friction couple across a pan's wall resists (docs/pans.md); the development objects put
#: it between 0.019 (the mug and goblet) and 0.095 (the pans).
LIFT_TORQUE_NM = 0.05
#: Length scales of the graded terms (m), and GraspIt!'s 50 mm of energy per unit of misalignment.
DISTANCE_SCALE_M = 0.05
ALIGNMENT_WEIGHT_M = 0.05
#: How far a pad looks for the object in the final pass (m): beyond it a pad counts as this far.
REACH_M = 0.05
#: Contacts this close (m) count as touching in the final pass (a stopped link rests within a step of it).
TOUCH_M = 0.002
#: The walk's contact margin follows twice the nearest distance, within these bounds (m).
MIN_MARGIN_M = 0.005
MAX_MARGIN_M = 0.05
_NO_MIDPHASE = int(mujoco.mjtDisableBit.mjDSBL_MIDPHASE)
#: A joint whose recorded free closing moves less than this (rad or m) is not closing.
MOVING_JOINT = 1e-3


@dataclass(frozen=True)
class KinematicGrasp:
    """The kinematic model's answer at one pose: its graded `score`, its `band` ("pinch", "weak", "wide",
    "touch", "reach"), how many fingers touch the object, whether every contact is local, the contacts'
    epsilon (NaN where not scored: below the pinch band), the lift shortfall (NaN unless the model checks
    the lift and the grasp is a local pinch), the merged contacts (object frame), the closed finger joints,
    the energy term of the fingers that do not touch (m), and its cost in collision passes and seconds."""

    score: float
    band: str
    fingers: int
    rim_local: bool
    epsilon: float
    rim_distance: float
    energy: float
    contacts: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] = field(repr=False)
    finger_joints: dict[str, float] = field(repr=False)
    passes: int = 0
    wall_time_s: float = 0.0
    lift_shortfall: float = math.nan


class KinematicModel:
    """The kinematic grasp model of one simulator's scene (same object, gripper, settings and poses).

    The walk is conservative advancement along the recorded free closing: from a configuration whose
    closing links are at least d from the object and the table, the fingers cannot touch them before any
    point of them has travelled d, and the recording bounds that travel per step, so the walk jumps to the
    last step that travel allows. Near a surface, where a jump would be shorter than `min_jump` steps, it
    checks `min_jump` steps ahead and bisects to the first touching step instead. The distances come from
    MuJoCo's contacts within a margin, and its midphase culls pairs whose bounding boxes (not grown by the
    margin) do not overlap: such a pair counts as at the margin, so a link grazing a surface can be stepped a
    few millimetres into it before it stops, as a compliant pad would be pressed in (measured: this ranks
    the simulated outcomes better, AUC 0.88 against 0.84 on the example, at two thirds of the passes).
    `lift` also asks of every local pinch whether it can hold the object's weight (the module docstring).
    """

    def __init__(self, simulator: GraspSimulator, walk_margin: float = 0.05, min_jump: int = 8,
                 lift: bool = False) -> None:
        free = simulator._free_close
        if free is None:
            raise ValueError("the gripper's free closing is unstable: there is nothing to walk")
        self.simulator = simulator
        self.walk_margin, self.min_jump, self.lift = float(walk_margin), int(min_jump), bool(lift)
        sim_model, idx = simulator.model, simulator.index
        self._free = free.qpos
        self._finger_qpos = np.asarray(idx.finger_qpos)
        joints = len(self._finger_qpos)
        self._moving = np.flatnonzero(np.ptp(free.qpos, axis=0) > MOVING_JOINT)  # indices of closing joints
        moving_qpos = set(self._finger_qpos[self._moving].tolist())
        qpos_index = {int(address): k for k, address in enumerate(self._finger_qpos)}
        root = idx.hand_body
        # per hand collision geom: the closing joints that move it (its body's and every one above it)
        joints_of: dict[int, list[int]] = {}
        finger_of: dict[int, int] = {}
        for geom in idx.hand_collision_geoms.tolist():
            chain, body = [], int(sim_model.geom_bodyid[geom])
            while body not in (root, 0):
                chain += [qpos_index[int(sim_model.jnt_qposadr[j])] for j in range(sim_model.njnt)
                          if sim_model.jnt_bodyid[j] == body and int(sim_model.jnt_qposadr[j]) in moving_qpos]
                finger_of[geom] = body  # ends as the flange's child: the finger
                body = int(sim_model.body_parentid[body])
            if chain:
                joints_of[geom] = sorted(chain)
        self._geoms = np.array(sorted(joints_of), dtype=int)  # the closing geoms
        column = {int(g): i for i, g in enumerate(idx.hand_collision_geoms.tolist())}
        # per closing geom, the farthest any of its points has travelled by each step (columns of the geoms)
        self._travel = np.ascontiguousarray(free.travel[:, [column[int(g)] for g in self._geoms]].T)
        # (closing geoms, finger joints) bool: which joints move each closing geom
        self._moves = np.zeros((len(self._geoms), joints), dtype=bool)
        for row, geom in enumerate(self._geoms):
            self._moves[row, joints_of[int(geom)]] = True
        self._row_of = np.full(sim_model.ngeom, -1)
        self._row_of[self._geoms] = np.arange(len(self._geoms))
        fingers = sorted({finger_of[int(g)] for g in self._geoms})
        self._finger_row = np.array([fingers.index(finger_of[int(g)]) for g in self._geoms])
        self._fingers = len(fingers)
        # each finger's pad: its closing geom moved by the most joints (the last on ties): the fingertip
        self._pad_rows = np.array([max(np.flatnonzero(self._finger_row == f), key=lambda r: (self._moves[r].sum(), r))
                                   for f in range(self._fingers)])
        # a private copy in which only the closing geoms collide, and only with the object and the table
        model = copy.deepcopy(sim_model)
        model.geom_contype[:] = 0
        model.geom_conaffinity[:] = 0
        model.geom_contype[self._geoms] = 1
        model.geom_conaffinity[idx.is_object_geom | idx.is_table_geom] = 1
        self.model, self.data = model, mujoco.MjData(model)
        self._margin = model.geom_margin  # a view: the walk sets the closing geoms' margins
        self._is_object = idx.is_object_geom
        settings = simulator.settings
        self._rim_radius, self._contact_model = settings.rim_radius, settings.contact_model
        self._cone_edges, self._merge_tol = settings.cone_edges, settings.contact_merge_tol
        self._center, self._torque_scale = simulator._center, simulator._torque_scale
        self._rest = simulator._object_rest
        # the pure upward force at the centre of mass, in the object's frame at its rest pose: the wrench
        # that holds the object's weight (None without gravity: every pinch holds)
        gravity = np.asarray(sim_model.opt.gravity, dtype=float)
        lifting = -(_matrix(np.asarray(self._rest[3:7], dtype=float)).T @ gravity)
        g = float(np.linalg.norm(gravity))
        self._lift_wrench = np.concatenate([lifting, np.zeros(3)]) if g > 0 else None
        self._up = lifting / g if g > 0 else None  # world up, in the object's frame
        self._weight_n = g * float(sim_model.body_mass[idx.object_body])
        self._names = idx.finger_joint_names
        self._columns = np.arange(joints)
        self._is_pad_row = np.zeros(len(self._geoms) + 1, dtype=bool)  # index -1 (not a closing geom): False
        self._is_pad_row[self._pad_rows] = True
        self._tcp_local = simulator.gripper.tcp_local
        self._closing = np.zeros(joints, dtype=bool)
        self._closing[self._moving] = True
        self._active_all = self._moves[:, self._moving].any(axis=1)
        self._path_all = self._travel[self._active_all].max(axis=0)

    # ------------------------------------------------------------------------------------------ the walk
    def evaluate(self, rim_point, q) -> KinematicGrasp:
        """The kinematic grasp at TCP `rim_point` and flange orientation `q` (object frame, w-first)."""
        started = time.perf_counter()
        rim, quat = checked_pose(rim_point, q)
        sim, data, idx = self.simulator, self.data, self.simulator.index
        flange = rim - _matrix(quat) @ sim.gripper.tcp_local
        pos_w, quat_w = sim._to_world(flange, quat)
        data.qpos[idx.object_qpos:idx.object_qpos + 7] = self._rest
        data.qpos[idx.hand_qpos:idx.hand_qpos + 3] = pos_w
        data.qpos[idx.hand_qpos + 3:idx.hand_qpos + 7] = quat_w
        last = len(self._free) - 1
        stop = np.full(len(self._finger_qpos), last)  # the step each joint stops at (last: not yet)
        closing = self._closing.copy()
        active = self._active_all.copy()  # closing geoms still moving; only they collide during the walk
        geoms, margin, contype = self._geoms, self.walk_margin, self.model.geom_contype
        path = self._path_all  # the farthest any moving geom's point has travelled, per step
        passes, step = 0, 0
        try:
            while True:
                # how far the moving geoms are from the object and the table, looked for within `margin`:
                # the margin follows the distance (wide when far, so one pass covers a long jump; tight near
                # a surface, where a pass is cheaper)
                self._margin[geoms] = margin
                self._configure(stop, step)
                passes += 1
                nearest = float(self.data.contact.dist.min()) if self.data.ncon else margin
                if nearest <= TOUCH_M:
                    contact = self.data.contact
                    touched = self._row_of[contact.geom[contact.dist <= TOUCH_M]].max(axis=1)
                    stopping = self._moves[touched].any(axis=0) & closing
                    stop[stopping], closing[stopping] = step, False
                    if not closing.any():
                        break
                    active = self._moves[:, closing].any(axis=1)
                    contype[geoms[~active]] = 0
                    path = self._travel[active].max(axis=0)
                    continue
                if step == last:
                    break
                margin = min(max(2.0 * nearest, MIN_MARGIN_M), MAX_MARGIN_M)
                reach = int(np.searchsorted(path, path[step] + nearest - TOUCH_M / 2, side="right")) - 1
                if reach - step >= self.min_jump:
                    step = min(reach, last)
                    continue
                ahead = min(step + self.min_jump, last)  # near a surface: look ahead, then bisect to the touch
                self._margin[geoms] = 0.0
                passes += 1
                if self._touching(stop, ahead):
                    low, high = step, ahead
                    while high - low > 1:
                        middle = (low + high) // 2
                        passes += 1
                        if self._touching(stop, middle):
                            high = middle
                        else:
                            low = middle
                    step = high
                else:
                    step = ahead
        finally:
            contype[geoms] = 1
        result = self._score(rim, stop, passes + 1)
        if self.lift:
            result = self.checked_for_lift(rim, result)
        return _replace_time(result, time.perf_counter() - started)

    def _configure(self, stop: np.ndarray, step: int) -> None:
        """Finger joints at `step` of the free closing (those stopped earlier where they stopped), kinematics
        and collisions of the private model."""
        self.data.qpos[self._finger_qpos] = self._free[np.minimum(stop, step), self._columns]
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_collision(self.model, self.data)

    def _touching(self, stop: np.ndarray, step: int) -> bool:
        """Whether a moving closing geom (the only ones colliding) touches the object or the table at `step`."""
        self._configure(stop, step)
        return bool(self.data.ncon) and float(self.data.contact.dist.min()) <= TOUCH_M

    # ------------------------------------------------------------------------------------------ scoring
    def _score(self, rim: np.ndarray, stop: np.ndarray, passes: int) -> KinematicGrasp:
        """The closed configuration's contacts, fingers, locality and pad energies, as a graded score; the
        contacts are merged and their epsilon computed for a pinch only (the other bands do not need it)."""
        data, idx = self.data, self.simulator.index
        geoms, pads = self._geoms, self._geoms[self._pad_rows]
        self._margin[geoms] = TOUCH_M
        self._margin[pads] = REACH_M
        # MuJoCo's midphase culls pairs by bounding boxes that do not grow with the margin: off for this pass,
        # so that every pad within reach of the object is seen
        options = self.model.opt
        options.disableflags |= _NO_MIDPHASE
        self._configure(stop, len(self._free) - 1)
        options.disableflags &= ~_NO_MIDPHASE
        self._margin[geoms] = 0.0
        joints = dict(zip(self._names, data.qpos[self._finger_qpos].tolist()))
        energy_of = np.full(self._fingers, REACH_M + ALIGNMENT_WEIGHT_M)
        touching = np.zeros(self._fingers, dtype=bool)
        hits = np.zeros(0, dtype=int)
        if data.ncon:
            contact = data.contact
            g1, g2 = contact.geom1, contact.geom2
            object_first = self._is_object[g1]
            rows = self._row_of[np.where(object_first, g2, g1)]
            with_object = self._is_object[np.where(object_first, g1, g2)]
            dist = contact.dist
            touch = with_object & (dist <= TOUCH_M)
            hits = np.flatnonzero(touch)
            touching[self._finger_row[rows[touch]]] = True
            at_pad = np.flatnonzero(with_object & self._is_pad_row[rows])
            if at_pad.size:  # GraspIt!'s contact energy of a pad: distance plus misalignment of its closing
                tcp = data.xpos[idx.hand_body] + data.xmat[idx.hand_body].reshape(3, 3) @ self._tcp_local
                towards = contact.frame[at_pad, :3] * np.where(object_first[at_pad], -1.0, 1.0)[:, None]
                closing = tcp - data.geom_xpos[geoms[rows[at_pad]]]
                closing /= np.maximum(np.sqrt(np.einsum("ij,ij->i", closing, closing)), 1e-12)[:, None]
                energy = (np.maximum(dist[at_pad], 0.0)
                          + ALIGNMENT_WEIGHT_M * (1.0 - np.einsum("ij,ij->i", towards, closing)))
                np.minimum.at(energy_of, self._finger_row[rows[at_pad]], energy)
        fingers = int(touching.sum())
        missing = energy_of[~touching]
        if missing.size == 0:  # every finger touches
            energy = 0.0
        else:  # one finger short: the nearest other; none touching: all of them
            energy = float(missing.min()) if fingers else float(missing.mean())
        points, normals, mu, torsion = self._object_contacts(hits)
        rim_distance, local, eps = math.nan, False, math.nan
        if len(points):
            offsets = points - rim
            rim_distance = math.sqrt(float(np.einsum("ij,ij->i", offsets, offsets).max()))
            local = self._rim_radius is None or rim_distance <= self._rim_radius
        if fingers >= 2 and local:  # scored as the simulator scores it: merged contacts, soft-finger epsilon
            points, normals, mu, torsion = merge_contacts(points, normals, mu, self._merge_tol, torsion=torsion)
            rim_distance = float(np.linalg.norm(points - rim, axis=1).max())
            eps = float(gws_epsilon(points, normals, mu, self._center, self._torque_scale, self._cone_edges, torsion))
            score, kind = PINCH_SCORE + float(band(eps)), "pinch"
        elif fingers >= 2:
            excess = rim_distance - (self._rim_radius or 0.0)
            score, kind = WIDE_SCORE + 0.5 * (1.0 - math.tanh(excess / DISTANCE_SCALE_M)), "wide"
        elif fingers == 1:
            score, kind = TOUCH_SCORE + 0.5 * (1.0 - math.tanh(energy / DISTANCE_SCALE_M)), "touch"
        else:
            score, kind = -math.tanh(energy / DISTANCE_SCALE_M), "reach"
        return KinematicGrasp(score=score, band=kind, fingers=fingers, rim_local=bool(local), epsilon=eps,
                              rim_distance=rim_distance, energy=energy, contacts=(points, normals, mu, torsion),
                              finger_joints=joints, passes=passes)

    def checked_for_lift(self, rim_point, grasp: KinematicGrasp) -> KinematicGrasp:
        """`grasp`, this scene's answer at `rim_point` without the lift check, with it: where the weight's
        torque there reaches LIFT_TORQUE_NM, a pinch gets its lift shortfall, and becomes a weak pinch above
        LIFT_SHORTFALL (the module docstring). What `evaluate` returns with `lift`, without walking again."""
        if grasp.band != "pinch" or self._lift_wrench is None or self.weight_torque(rim_point) < LIFT_TORQUE_NM:
            return grasp
        points, normals, mu, torsion = grasp.contacts
        wrenches = grasp_wrenches(points, normals, mu, self._center, self._torque_scale, self._cone_edges, torsion)
        shortfall = cone_distance(wrenches, self._lift_wrench)
        if shortfall <= LIFT_SHORTFALL:
            return replace(grasp, lift_shortfall=shortfall)
        return replace(grasp, score=WEAK_SCORE + 0.5 * (1.0 - shortfall), band="weak", lift_shortfall=shortfall)

    def weight_torque(self, rim_point) -> float:
        """The object's weight's torque about `rim_point` (object frame; N m): mass x g x the horizontal
        distance from it to the centre of mass at the rest pose, what a pinch there must resist on the lift."""
        if self._up is None:
            return 0.0
        lever = np.asarray(rim_point, dtype=float) - self._center
        return self._weight_n * float(np.linalg.norm(lever - (lever @ self._up) * self._up))

    def _object_contacts(self, hits: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """The hand-object contacts `hits` (indices) in the object frame, as the simulator reads them: points,
        normals into the object, friction and torsion."""
        return object_frame_contacts(self.data, hits, self.simulator.index.object_body, self._is_object,
                                     self._contact_model)


def _matrix(q: np.ndarray) -> np.ndarray:
    out = np.empty(9)
    mujoco.mju_quat2Mat(out, q)
    return out.reshape(3, 3)


def _replace_time(result: KinematicGrasp, seconds: float) -> KinematicGrasp:
    return replace(result, wall_time_s=seconds)

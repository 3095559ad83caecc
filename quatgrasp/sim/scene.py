"""Assemble one MuJoCo scene per (object, gripper): table, free object from convex parts, free hand on a weld.

Built with mujoco.MjSpec and compiled once; `SceneIndex` keeps the ids the simulator needs every step so
no name look-up happens inside an evaluation.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import mujoco
import numpy as np

from quatgrasp.errors import InputError
from quatgrasp.sim.gripper import Gripper

HAND_PREFIX = "hand/"
OBJECT_BODY = "object"
TARGET_BODY = "hand_target"
TABLE_GEOM = "table"

# geom groups a renderer can switch (MjvOption.geomgroup): show TABLE, OBJECT and HAND_VISUAL for pictures
TABLE_GROUP = 0
OBJECT_GROUP = 1
HAND_VISUAL_GROUP = 2  # the gripper MJCF's visual geoms
HAND_COLLISION_GROUP = 3  # the gripper MJCF's collision geoms

# Stiff, hard contacts so thin walls are not pushed through at 2 ms steps (MuJoCo's solref/solimp; measured
# on a pinch: solref 0.004 with solimp (0.95, 0.99, 0.5 mm) held 88 of 300 against 69 with the defaults).
CONTACT_SOLREF = (0.004, 1.0)
CONTACT_SOLIMP = (0.95, 0.99, 0.0005, 0.5, 2.0)


@dataclass(frozen=True)
class SceneIndex:
    """Ids and addresses into the compiled model, resolved once."""

    object_body: int
    object_qpos: int  # address of the object's free joint (7 values)
    object_dof: int
    hand_body: int
    hand_qpos: int  # address of the hand's free joint
    hand_dof: int
    target_mocap: int
    is_object_geom: np.ndarray  # (ngeom,) bool
    is_hand_geom: np.ndarray  # hand collision geoms
    is_table_geom: np.ndarray
    hand_collision_geoms: np.ndarray  # ids
    object_geoms: np.ndarray  # ids
    actuator_ids: np.ndarray  # in the gripper preset's order of `actuator_names`
    actuator_names: tuple[str, ...]
    finger_joint_names: tuple[str, ...]  # hand hinges/slides, unprefixed
    finger_qpos: np.ndarray  # their qpos addresses
    finger_dofs: np.ndarray  # their dof addresses
    coupled_joints: tuple[tuple[int, int, np.ndarray], ...]  # (qpos of follower, qpos of leader, polycoef)


def _object_spec(spec: mujoco.MjSpec, obj, friction: float) -> None:
    """Add the object as a free body of convex mesh geoms with its own mass, COM and inertia tensor."""
    body = spec.worldbody.add_body(name=OBJECT_BODY)
    body.add_freejoint(name="object_free")
    body.explicitinertial = True
    body.mass = float(obj.mass)
    body.ipos = np.asarray(obj.center_of_mass, dtype=float)
    inertia = np.asarray(obj.inertia, dtype=float)
    body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], inertia[0, 2], inertia[1, 2]]
    for i, part in enumerate(obj.parts):
        mesh = spec.add_mesh(name=f"object_part_{i}")
        mesh.uservert = np.asarray(part.vertices, dtype=np.float32).ravel()
        mesh.userface = np.asarray(part.faces, dtype=np.int32).ravel()
        mesh.inertia = mujoco.mjtMeshInertia.mjMESH_INERTIA_SHELL
        body.add_geom(
            name=f"object_part_{i}",
            type=mujoco.mjtGeom.mjGEOM_MESH,
            meshname=mesh.name,
            friction=[friction, 0.005, 0.0001],
            condim=3,
            solref=CONTACT_SOLREF,
            solimp=CONTACT_SOLIMP,
            rgba=[0.85, 0.75, 0.55, 1.0],
            group=OBJECT_GROUP,
        )


def _attach_gripper(spec: mujoco.MjSpec, gripper: Gripper, object_friction: float) -> mujoco.MjsBody:
    """Attach the gripper's root body, give it a free joint and gravity compensation, combine pad friction.

    Hand collision geoms carry priority over the object, so their friction decides hand-object contacts;
    it is set to the geometric mean of the pad's and the object's coefficients.
    """
    child = gripper.spec()
    # the scene's options rule; aligning the child's avoids MuJoCo's attach-conflict warnings
    for name in ("timestep", "integrator", "cone", "impratio", "noslip_iterations", "gravity"):
        setattr(child.option, name, getattr(spec.option, name))
    frame = spec.worldbody.add_frame()
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message="Attach conflict")
        hand = frame.attach_body(child.body(gripper.root_body), HAND_PREFIX, "")
    hand.add_freejoint(name=HAND_PREFIX + "free")
    for body in [hand, *hand.find_all(mujoco.mjtObj.mjOBJ_BODY)]:
        body.gravcomp = 1.0
    for geom in hand.find_all(mujoco.mjtObj.mjOBJ_GEOM):
        if geom.contype or geom.conaffinity:
            geom.friction[0] = float(np.sqrt(geom.friction[0] * object_friction))
            geom.priority = max(geom.priority, 1)
    return hand


def build_scene(obj, gripper: Gripper, timestep: float, impratio: float, weld_timeconst: float
                ) -> tuple[mujoco.MjModel, SceneIndex]:
    """Compile the grasp scene for `obj` (a GraspObject) and `gripper`; the object frame is the world frame."""
    spec = mujoco.MjSpec()
    spec.modelname = f"quatgrasp_{gripper.name}_{obj.name}"
    spec.option.timestep = timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    spec.option.impratio = impratio
    spec.worldbody.add_geom(
        name=TABLE_GEOM, type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0.0, 0.0, 0.05],
        pos=[0.0, 0.0, float(obj.table_z)], friction=[float(obj.friction), 0.005, 0.0001],
        solref=CONTACT_SOLREF, solimp=CONTACT_SOLIMP, rgba=[0.7, 0.7, 0.72, 1.0], group=TABLE_GROUP,
    )
    spec.worldbody.add_light(pos=[0.0, 0.0, 2.0], dir=[0.0, 0.0, -1.0], diffuse=[0.8, 0.8, 0.8])
    _object_spec(spec, obj, float(obj.friction))
    target = spec.worldbody.add_body(name=TARGET_BODY, mocap=True)
    hand = _attach_gripper(spec, gripper, float(obj.friction))
    weld = spec.add_equality(
        name="hand_weld", type=mujoco.mjtEq.mjEQ_WELD, objtype=mujoco.mjtObj.mjOBJ_BODY,
        name1=hand.name, name2=target.name,
    )
    # anchor 0, relative pose identity, torque scale 1: the flange sits exactly at the mocap target
    weld.data = np.array([0, 0, 0, 0, 0, 0, 1, 0, 0, 0, 1] + [0] * (len(weld.data) - 11), dtype=float)
    weld.solref = [weld_timeconst, 1.0]
    try:
        model = spec.compile()
    except ValueError as err:
        first_line = (str(err).strip().splitlines() or ["compile error"])[0]
        raise InputError(f"object '{obj.name}' with gripper '{gripper.name}': MuJoCo cannot compile the scene: "
                         f"{first_line}") from err
    return model, _index(model, gripper)


def _index(model: mujoco.MjModel, gripper: Gripper) -> SceneIndex:
    """Resolve the ids the simulator uses in its inner loop."""
    object_body = model.body(OBJECT_BODY).id
    hand_body = model.body(HAND_PREFIX + gripper.root_body).id
    in_hand = model.body_rootid[model.geom_bodyid] == hand_body
    collides = (model.geom_contype != 0) | (model.geom_conaffinity != 0)
    is_object = model.geom_bodyid == object_body
    is_hand = in_hand & collides
    is_table = np.zeros(model.ngeom, dtype=bool)
    is_table[model.geom(TABLE_GEOM).id] = True

    names = tuple(gripper.open_ctrl)
    actuator_ids = np.array([model.actuator(HAND_PREFIX + n).id for n in names], dtype=int)
    finger_joints = [j for j in range(model.njnt)
                     if model.body_rootid[model.jnt_bodyid[j]] == hand_body
                     and int(model.jnt_type[j]) in (int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE))]
    coupled = []
    for e in range(model.neq):
        if int(model.eq_type[e]) == int(mujoco.mjtEq.mjEQ_JOINT) and model.eq_obj2id[e] >= 0:
            coupled.append((int(model.jnt_qposadr[model.eq_obj1id[e]]), int(model.jnt_qposadr[model.eq_obj2id[e]]),
                            model.eq_data[e, :5].copy()))
    free_hand = model.body_jntadr[hand_body]
    free_object = model.body_jntadr[object_body]
    return SceneIndex(
        object_body=object_body,
        object_qpos=int(model.jnt_qposadr[free_object]),
        object_dof=int(model.jnt_dofadr[free_object]),
        hand_body=hand_body,
        hand_qpos=int(model.jnt_qposadr[free_hand]),
        hand_dof=int(model.jnt_dofadr[free_hand]),
        target_mocap=int(model.body_mocapid[model.body(TARGET_BODY).id]),
        is_object_geom=is_object,
        is_hand_geom=is_hand,
        is_table_geom=is_table,
        hand_collision_geoms=np.flatnonzero(is_hand),
        object_geoms=np.flatnonzero(is_object),
        actuator_ids=actuator_ids,
        actuator_names=names,
        finger_joint_names=tuple(model.joint(j).name.removeprefix(HAND_PREFIX) for j in finger_joints),
        finger_qpos=np.array([model.jnt_qposadr[j] for j in finger_joints], dtype=int),
        finger_dofs=np.array([model.jnt_dofadr[j] for j in finger_joints], dtype=int),
        coupled_joints=tuple(coupled),
    )

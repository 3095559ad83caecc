"""Grasp simulation: the gripper contract, the MuJoCo scene and one grasp evaluated as a GraspResult."""

from quatgrasp.sim.grasp import (CONTACT_MODELS, STATUSES, Contact, GraspResult, GraspSimulator, Precheck,
                                 SimSettings, objective_for, rescore_volume)
from quatgrasp.sim.gripper import BUNDLED_GRIPPERS, Gripper, load_gripper
from quatgrasp.sim.scene import HAND_COLLISION_GROUP, HAND_VISUAL_GROUP, OBJECT_GROUP, TABLE_GROUP

__all__ = ["BUNDLED_GRIPPERS", "CONTACT_MODELS", "HAND_COLLISION_GROUP", "HAND_VISUAL_GROUP", "OBJECT_GROUP",
           "STATUSES", "TABLE_GROUP", "Contact", "GraspResult", "GraspSimulator", "Gripper", "Precheck",
           "SimSettings", "load_gripper", "objective_for", "rescore_volume"]

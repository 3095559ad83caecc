"""Grasp simulation: the gripper contract, the MuJoCo scene and one grasp evaluated as a GraspResult.

Modules by job: settings (SimSettings), result (GraspResult and its log form), objective (the score's
formula and bands), grasp (GraspSimulator: the episode), gripper and scene (the model)."""

from quatgrasp.sim.grasp import GraspSimulator
from quatgrasp.sim.objective import objective_for
from quatgrasp.sim.result import STATUSES, Contact, GraspResult, Precheck, rescore_volume
from quatgrasp.sim.settings import CONTACT_MODELS, SimSettings
from quatgrasp.sim.gripper import BUNDLED_GRIPPERS, Gripper, load_gripper
from quatgrasp.sim.scene import HAND_COLLISION_GROUP, HAND_VISUAL_GROUP, OBJECT_GROUP, TABLE_GROUP

__all__ = ["BUNDLED_GRIPPERS", "CONTACT_MODELS", "HAND_COLLISION_GROUP", "HAND_VISUAL_GROUP", "OBJECT_GROUP",
           "STATUSES", "TABLE_GROUP", "Contact", "GraspResult", "GraspSimulator", "Gripper", "Precheck",
           "SimSettings", "load_gripper", "objective_for", "rescore_volume"]

"""Grasp simulation: the gripper contract, the MuJoCo scene and one grasp evaluated as a GraspResult."""

from quatgrasp.sim.grasp import STATUSES, Contact, GraspResult, GraspSimulator, SimSettings, objective_for
from quatgrasp.sim.gripper import BUNDLED_GRIPPERS, Gripper, load_gripper

__all__ = ["BUNDLED_GRIPPERS", "STATUSES", "Contact", "GraspResult", "GraspSimulator", "Gripper", "SimSettings",
           "load_gripper", "objective_for"]

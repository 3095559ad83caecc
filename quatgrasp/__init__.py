"""quatgrasp: grasp orientation search on the unit-quaternion sphere.

BaMSOO over a hierarchical partition of S^3, every candidate simulated in MuJoCo with a Schunk SDH
and scored by its Grasp Wrench Space quality, every evaluation logged to MCAP.
"""

__version__ = "0.1.0"

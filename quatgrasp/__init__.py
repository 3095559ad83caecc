"""quatgrasp: grasp orientation search on the unit-quaternion sphere.

BaMSOO over a hierarchical partition of S^3, every candidate simulated in MuJoCo with a Schunk SDH
and scored by its Grasp Wrench Space quality, every evaluation logged to MCAP.
"""

import os as _os

# Headless machines (CI, clusters) have no display for GLFW: render offscreen through EGL unless the
# user chose a backend. Must happen before anything imports mujoco; reports still fall back to
# matplotlib where no GL context can be made at all.
if "MUJOCO_GL" not in _os.environ and not _os.environ.get("DISPLAY"):
    _os.environ["MUJOCO_GL"] = "egl"

__version__ = "0.1.0"

"""quatgrasp: grasp orientation search on the unit-quaternion sphere.

BaMSOO over a hierarchical partition of S^3, every candidate simulated in MuJoCo with a Schunk SDH
and scored by its Grasp Wrench Space quality, every evaluation logged to MCAP.

For scripts: `grasp_problem(config, rim)` poses one rim point as a maximisation (`problem.f`,
`problem.screen`, `problem.guide()`), and `maximize` / `create_optimizer` search it.
"""

import importlib as _importlib
import os as _os
import sys as _sys
from collections.abc import Mapping as _Mapping


def default_gl_backend(environ: _Mapping[str, str], platform: str) -> str | None:
    """The MUJOCO_GL to set for the user, or None to leave MuJoCo's (or the user's) choice.

    Headless Linux machines (CI, clusters) have no display for GLFW: render offscreen through EGL unless the
    user chose a backend. MuJoCo takes `egl` only on Linux; elsewhere it would fail rather than fall back.
    """
    if "MUJOCO_GL" in environ or environ.get("DISPLAY") or not platform.startswith("linux"):
        return None
    return "egl"


# Must happen before anything imports mujoco; reports still fall back to matplotlib where no GL context
# can be made at all.
if (_backend := default_gl_backend(_os.environ, _sys.platform)) is not None:
    _os.environ["MUJOCO_GL"] = _backend

__version__ = "0.1.0"

# The version of the results quatgrasp produces, recorded in summary.json, the MCAP log and best-known files
# (a file without it is version 1). Bump it with any change that alters an evaluation record (status,
# objective, epsilon, volume, contacts, poses) or an optimiser's sequence of asked orientations for the same
# config and seed: physics, GWS, objective formula, optimisers. Pure speed changes that keep every record
# identical do not bump it. Sweeps, `run --resume` and `study` refuse to mix results of different versions.
#   2: screening on by default (collision_initially orientations cost no budget), soft-finger GWS contacts
#      (sim.contact_model: soft), the expanding-polytope epsilon, candidates re-ranked under perturbation
#      (the robustness study is of the recommended grasp), a shorter episode (no hold after the lift), and
#      the GWS volume scored only where it is reported (evaluation records log it as null), and BaMSOO's
#      GP learning the root's value too.
#   3: the kinematic guide on by default (`optimizer.guide: kinematic`: every method's orientations are put
#      to the kinematic grasp model first and simulated where it says so), and the answer stage racing its
#      candidates on common perturbations. The grasp episode itself (physics, contacts, objective) is that
#      of version 2.
#   4: BaMSOO's Gaussian process leaves the screen's values out (the tree and f+ keep them), a guided
#      search's screen limit grows by 20 per model value told, and the answer stage races 4 candidates in 30
#      trials and tops its winner up to 25 trials before the turn. The grasp episode is that of version 2.
RESULTS_VERSION: int = 4

#: The results version whose grasp episode (physics, contacts, scoring) each results version simulates. A
#: yardstick made by simulating grasps alone, with no search or answer stage (a best-known file), holds for
#: every results version of the same episode.
EPISODE_OF_VERSION: dict[int, int] = {1: 1, 2: 2, 3: 2, 4: 2}

#: What the package offers scripts from the layers above it, imported on first use so that `import quatgrasp`
#: stays light (and sets MUJOCO_GL before anything loads MuJoCo).
_FACADE = {"grasp_problem": "quatgrasp.experiment.problem", "GraspProblem": "quatgrasp.experiment.problem",
           "maximize": "quatgrasp.optim", "create_optimizer": "quatgrasp.optim"}
__all__ = ["EPISODE_OF_VERSION", "RESULTS_VERSION", "__version__", "default_gl_backend", *_FACADE]


def __getattr__(name: str):
    if name not in _FACADE:
        raise AttributeError(f"module 'quatgrasp' has no attribute {name!r}")
    return getattr(_importlib.import_module(_FACADE[name]), name)


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_FACADE))

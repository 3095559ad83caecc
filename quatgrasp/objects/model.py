"""The object a grasp is simulated on: its mesh, its convex collision parts and its rigid-body data."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh


@dataclass
class GraspObject:
    """A graspable object in its own frame (z up, metres).

    `mesh` is the repaired surface (rendering, rim points, distances); `parts` are the convex pieces
    MuJoCo collides with (MuJoCo collides a mesh geom as its hull, so concave objects need several).
    `inertia` is the 3x3 inertia tensor about `center_of_mass`, in object-frame axes.
    `table_z` is the lowest z of the mesh, where the supporting table plane lies.
    """

    name: str
    path: Path
    mesh: trimesh.Trimesh
    parts: list[trimesh.Trimesh]
    mass: float
    friction: float
    center_of_mass: np.ndarray
    inertia: np.ndarray
    table_z: float

    @property
    def extents(self) -> np.ndarray:
        """Axis-aligned size of the mesh (3,) in metres."""
        return np.asarray(self.mesh.extents, dtype=float)

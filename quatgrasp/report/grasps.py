"""Pictures of the best grasp at each rim point and one overview of them all (the paper's Figure 2).

The best orientation of each rim point is simulated again (up to the closed fingers) with a simulator
built from the run's own config, exactly as the runner built it, then drawn by MuJoCo offscreen or,
where no GL context can be made, by matplotlib.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from quatgrasp.errors import InputError
from quatgrasp.report.data import CONFIG_FILE, RunData
from quatgrasp.report.html import Picture
from quatgrasp.report.render import (
    GraspScene,
    MujocoRenderer,
    View,
    coarse_mesh,
    composite_by_depth,
    grasp_view,
    overview_view,
    png_bytes,
    render_matplotlib,
)

RENDERERS = ("auto", "mujoco", "matplotlib")
IMAGE_SIZE = (720, 540)  # width, height of every grasp picture and of the overview


@dataclass
class GraspPictures:
    """Rendered best grasps by rim index, the overview, the renderer used and anything the reader should know."""

    grasps: dict[int, Picture] = field(default_factory=dict)
    overview: Picture | None = None
    renderer: str = ""
    note: str = ""


def best_record(run: RunData, rim_index: int) -> dict[str, Any] | None:
    """The logged evaluation the summary names as best for a rim point (highest objective, earliest on ties)."""
    records = run.rim_records(rim_index)
    if not records:
        return None
    wanted = run.rim_summary(rim_index).get("best_iteration")
    for record in records:
        if wanted is not None and int(record["iteration"]) == int(wanted):
            return record
    return max(records, key=lambda r: float(r["objective"]))


def object_triangles(mesh_vertices: np.ndarray, faces: np.ndarray, data: Any, object_body: int) -> np.ndarray:
    """World-frame triangles (m, 3, 3) of the object mesh at its body's pose in a simulated state."""
    rotation = data.xmat[object_body].reshape(3, 3)
    return (mesh_vertices @ rotation.T + data.xpos[object_body])[faces]


def _caption(rim_index: int, row: dict[str, Any], record: dict[str, Any]) -> str:
    """What a grasp picture shows."""
    return (f"Rim point {rim_index}: best of {row.get('evaluations')} evaluations (iteration {record['iteration']}), "
            f"{record['status']}, epsilon {float(record['epsilon']):.4g}, {len(record.get('contacts') or [])} "
            f"contacts (red: points and inward normals).")


@dataclass
class BestGrasps:
    """The best grasp of each rim point simulated again, with the views to draw them from."""

    grasp_object: Any
    model: Any
    object_body: int
    chosen: list[tuple[int, dict[str, Any]]]
    scenes: dict[int, GraspScene]
    views: dict[int, View]
    overall: View


def check_renderer(renderer: str) -> None:
    """Raise InputError naming the option when `renderer` is not one of RENDERERS."""
    if renderer not in RENDERERS:
        raise InputError(f"--renderer: unknown renderer '{renderer}'; choose one of {', '.join(RENDERERS)}")


def _world_contacts(contacts: Sequence[dict[str, Any]], position: np.ndarray, rotation: np.ndarray) -> list[dict]:
    """Logged contacts (object body frame) moved into the world frame of a simulated scene."""
    return [{"point": (rotation @ np.asarray(c["point"], dtype=float) + position).tolist(),
             "normal": (rotation @ np.asarray(c["normal"], dtype=float)).tolist(), "mu": c["mu"]}
            for c in contacts]


def simulate_best_grasps(run: RunData) -> BestGrasps | None:
    """Re-simulate each rim point's best orientation up to the closed fingers; None when nothing is logged.

    The simulator is built from the run's config.yaml exactly as the runner builds it. Raises InputError
    when that config no longer loads (for example its mesh was moved).
    """
    from quatgrasp.experiment.config import load_config
    from quatgrasp.experiment.tasks import build_simulator

    chosen = [(i, best_record(run, i)) for i in run.rim_indices]
    chosen = [(i, record) for i, record in chosen if record is not None]
    if not chosen:
        return None
    simulator = build_simulator(load_config(run.run_dir / CONFIG_FILE).resolved())
    object_body, hand_body = simulator.index.object_body, simulator.index.hand_body
    scenes: dict[int, GraspScene] = {}
    views: dict[int, View] = {}
    frame_points = []
    for rim_index, record in chosen:
        point = np.asarray(record.get("rim_point") or run.rim_summary(rim_index)["point"], dtype=float)
        data = simulator.final_state(point, np.asarray(record["quaternion"], dtype=float), stage="closed")
        position, rotation = data.xpos[object_body].copy(), data.xmat[object_body].reshape(3, 3).copy()
        scenes[rim_index] = GraspScene(simulator.model, data, _world_contacts(record.get("contacts") or [],
                                                                              position, rotation))
        hand = data.xpos[hand_body].copy()
        center = rotation @ np.asarray(simulator.obj.center_of_mass, dtype=float) + position
        side_axis = data.xmat[hand_body].reshape(3, 3)[:, 0]
        views[rim_index] = grasp_view(rotation @ point + position, hand, side_axis, center)
        frame_points += [hand, rotation @ point + position]
    first = scenes[chosen[0][0]].data
    position, rotation = first.xpos[object_body], first.xmat[object_body].reshape(3, 3)
    bounds = np.asarray(simulator.obj.mesh.bounds) @ rotation.T + position
    overall = overview_view(np.vstack([bounds, *frame_points]))
    return BestGrasps(simulator.obj, simulator.model, object_body, chosen, scenes, views, overall)


def render_grasp_pictures(run: RunData, best: BestGrasps, renderer: str = "auto") -> GraspPictures:
    """Draw each best grasp and one overview of the object with all of them.

    `renderer`: "mujoco" (offscreen GL, an InputError where none exists), "matplotlib", or "auto" (MuJoCo,
    falling back to matplotlib when no GL context can be made).
    """
    check_renderer(renderer)
    pictures = GraspPictures()
    if renderer in ("auto", "mujoco"):
        try:
            gl = MujocoRenderer(best.model, *IMAGE_SIZE)
        except Exception as error:  # no GL context: EGL, OSMesa and GLFW each raise their own kinds
            if renderer == "mujoco":
                raise InputError(f"--renderer mujoco: no OpenGL context ({error}); try MUJOCO_GL=egl "
                                 f"or --renderer matplotlib") from error
            pictures.note = f"MuJoCo could not open an OpenGL context ({error}); drawn with matplotlib instead."
        else:
            with gl:
                _draw_mujoco(gl, best, run, pictures)
            pictures.renderer = "mujoco"
            return pictures
    _draw_matplotlib(best, run, pictures)
    pictures.renderer = "matplotlib"
    return pictures


def _draw_mujoco(gl: MujocoRenderer, best: BestGrasps, run: RunData, pictures: GraspPictures) -> None:
    """Fill `pictures` with MuJoCo renderings; the overview is a depth composite of every best grasp."""
    overview_images, overview_depths = [], []
    for rim_index, record in best.chosen:
        rgb, _ = gl.render(best.scenes[rim_index], best.views[rim_index])
        pictures.grasps[rim_index] = Picture(png_bytes(rgb),
                                             _caption(rim_index, run.rim_summary(rim_index), record))
        rgb, depth = gl.render(best.scenes[rim_index], best.overall)
        overview_images.append(rgb)
        overview_depths.append(depth)
    pictures.overview = Picture(png_bytes(composite_by_depth(overview_images, overview_depths)),
                                f"The object with the best grasp of all {len(best.chosen)} rim points (MuJoCo).")


def _draw_matplotlib(best: BestGrasps, run: RunData, pictures: GraspPictures) -> None:
    """Fill `pictures` with matplotlib renderings of the object mesh, hand geoms and contacts."""
    mesh = coarse_mesh(best.grasp_object.mesh)
    vertices, faces = np.asarray(mesh.vertices), np.asarray(mesh.faces)
    for rim_index, record in best.chosen:
        triangles = object_triangles(vertices, faces, best.scenes[rim_index].data, best.object_body)
        image = render_matplotlib([best.scenes[rim_index]], triangles, best.views[rim_index], *IMAGE_SIZE)
        pictures.grasps[rim_index] = Picture(png_bytes(image), _caption(rim_index, run.rim_summary(rim_index), record))
    first = best.scenes[best.chosen[0][0]].data
    image = render_matplotlib(list(best.scenes.values()), object_triangles(vertices, faces, first, best.object_body),
                              best.overall, *IMAGE_SIZE)
    pictures.overview = Picture(png_bytes(image), f"The object with the best grasp of all {len(best.chosen)} rim points "
                                                  f"(matplotlib: hand geoms, contacts in red).")

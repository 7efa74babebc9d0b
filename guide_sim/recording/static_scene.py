"""The hall of a recording, logged once as static entities: coordinates, floor, walls,
obstacles, boards and avoid areas (``world/hall/...``, ``world/boards/<name>``,
``world/avoid/<i>``). The MuJoCo bodies of walls, obstacles and boards are not drawn a second
time (:func:`scene_body_names`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import rerun as rr
from rerun.chunk import Chunk

from guide_sim.common import palette
from guide_sim.recording.shapes import at_height, yaw_quat
from guide_sim.recording.static_chunks import StaticLog, cached_chunks
from guide_sim.scene import Scene
from guide_sim.sim import names as mj_names
from planner.geometry import triangulate_polygon

AVOID_Z = 0.005
"""Height [m] of the avoid areas' floor polygons."""


def scene_body_names(scene: Scene) -> frozenset[str]:
    """MuJoCo bodies the static scene drawing already shows (walls, obstacles, boards)."""
    return frozenset([*mj_names.WALLS, *(mj_names.obstacle(i) for i in range(len(
        scene.obstacles))), *(mj_names.board(b.name) for b in scene.boards)])


def static_scene_chunks(scene: Scene) -> tuple[Chunk, ...]:
    """The hall of ``scene`` as static chunks, built once per scene in a process
    (guide_sim.recording.static_chunks)."""
    return cached_chunks(("hall", scene), lambda log: log_static_scene(log, scene))


def log_static_scene(rec: StaticLog, scene: Scene) -> None:
    """Log the hall of ``scene`` to ``rec``, static, in the world frame (z up)."""
    log = rec.log
    log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)  # the 3D view sits at "/"
    log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    w, h = scene.hall_size
    corners = np.array([[0, 0], [w, 0], [w, h], [0, h], [0, 0]], dtype=float)
    log("world/hall/floor", rr.LineStrips3D([at_height(corners, 0.0)], colors=[(90, 90, 90)],
                                            radii=[0.02]), static=True)
    hall = scene.hall
    t, wh = hall.wall_thickness, hall.wall_height
    log("world/hall/walls", rr.Boxes3D(
        centers=[[w / 2, -t / 2, wh / 2], [w / 2, h + t / 2, wh / 2],
                 [-t / 2, h / 2, wh / 2], [w + t / 2, h / 2, wh / 2]],
        half_sizes=[[w / 2 + t, t / 2, wh / 2], [w / 2 + t, t / 2, wh / 2],
                    [t / 2, h / 2, wh / 2], [t / 2, h / 2, wh / 2]],
        colors=[palette.rgba8(palette.WALL, palette.WALL_SEE_THROUGH_ALPHA)],
        fill_mode=rr.components.FillMode.Solid), static=True)
    for i, o in enumerate(scene.obstacles):
        center = [o.center[0], o.center[1], o.height / 2]
        if o.shape == "box":
            assert o.size is not None
            shape: Any = rr.Boxes3D(centers=[center],
                                    half_sizes=[[o.size[0] / 2, o.size[1] / 2, o.height / 2]],
                                    quaternions=[yaw_quat(o.yaw)],
                                    colors=[palette.rgba8(palette.OBSTACLE)],
                                    fill_mode=rr.components.FillMode.Solid)
        else:
            assert o.radius is not None
            shape = rr.Cylinders3D(centers=[center], lengths=[o.height], radii=[o.radius],
                                   colors=[palette.rgba8(palette.OBSTACLE)],
                                   fill_mode=rr.components.FillMode.Solid)
        log(f"world/hall/obstacles/{i}", shape, static=True)
    for b in scene.boards:
        ent = f"world/boards/{rr.escape_entity_path_part(b.name)}"
        color = palette.rgba8(palette.board_color(b.name, scene.task.destination))
        size = (hall.board_thickness, hall.board_width, hall.board_height)
        log(ent, rr.Boxes3D(centers=[b.panel_center(hall)],
                            half_sizes=[[s / 2 for s in size]],
                            quaternions=[yaw_quat(b.facing_yaw)], colors=[color],
                            labels=[b.name], fill_mode=rr.components.FillMode.Solid),
            static=True)
        log(f"{ent}/view_point", rr.Points3D(at_height(np.array([b.view_point]), 0.01),
                                             colors=[color], radii=[0.08]), static=True)
    for i, a in enumerate(scene.avoid):
        poly = np.array(a.polygon, dtype=float)
        ent = f"world/avoid/{i}"
        log(ent, rr.Mesh3D(vertex_positions=at_height(poly, AVOID_Z),
                           triangle_indices=triangulate_polygon(poly),
                           vertex_colors=[palette.rgba8(palette.AVOID)] * len(poly)),
            rr.LineStrips3D([at_height(np.vstack([poly, poly[:1]]), AVOID_Z)],
                            colors=[palette.rgb8(palette.AVOID)], radii=[0.02],
                            labels=[a.label]),
            static=True)

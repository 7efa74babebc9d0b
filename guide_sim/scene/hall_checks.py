"""What a generated hall must pass to be a guiding task: routes on the planner's grid.

Three checks beside the loader's own (docs/scene-format.md#generated-halls): the visitor and
the robot can reach the destination without entering an avoid area (the areas never close
the only passage), the robot's base fits every passage of that route, and the route a visitor
takes walking straight to the destination (the shortest collision-free path, blind to the
avoid areas, as the `show` figure draws it) crosses an avoid area, so that guiding matters.

Only the grid's cell centres and additions, multiplications and square roots enter the
numbers that shape a hall, so the same seed gives the same hall on every machine.
"""

from __future__ import annotations

import numpy as np
from scipy import ndimage

from guide_sim.scene.model import Scene
from guide_sim.scene.placement import ROBOT_NEAR_DESTINATION
from planner.layout import Layout
from planner.paths import distance_field, grid_graph

ROUTE_INSIDE_MIN = 0.8
"""The straight walker's route must run at least this far [m] inside avoid areas: about a
second of walking at the nominal speed (the context-ambiguity metric's unit)."""
_EIGHT = np.ones((3, 3))


def route_cells(layout: Layout, passable: np.ndarray, start_xy: np.ndarray,
                goal_xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Cell-centre waypoints (n, 2) [m] of the shortest 8-connected path over ``passable``
    from ``start_xy`` to ``goal_xy`` and its length [m] (inf and no points when there is
    none)."""
    graph = grid_graph(layout, passable, np.ones(layout.shape))
    field = distance_field(layout, graph, goal_xy)
    length = float(field.dist[int(layout.to_cell(np.asarray(start_xy, float)))])
    if not np.isfinite(length):
        return np.zeros((0, 2)), float("inf")
    cells = field.cells_from(np.asarray(start_xy, float))
    nx = layout.shape[1]
    pts = np.stack([(cells % nx + 0.5) * layout.cell, (cells // nx + 0.5) * layout.cell], 1)
    return pts, length


def straight_route(scene: Scene) -> tuple[np.ndarray, float]:
    """The route [m] of a visitor walking straight to the destination, blind to the avoid
    areas (the shortest path over the visitor's free cells), and its length [m]."""
    layout = scene.layout
    return route_cells(layout, layout.free_human.reshape(layout.shape),
                       np.asarray(scene.task.human_start, float), layout.destination_xy)


def inside_length(scene: Scene, points: np.ndarray, samples: int = 8) -> float:
    """Length [m] of the polyline ``points`` that lies inside avoid areas (each segment
    counted by the share of its ``samples`` evenly spaced points that lie inside; the route's
    segments are one grid cell, 0.2-0.28 m, so about 3 cm apart)."""
    if len(points) < 2:
        return 0.0
    a, d = points[:-1], np.diff(points, axis=0)
    seg = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1])
    t = (np.arange(samples) + 0.5) / samples
    inside = scene.in_avoid((a[:, None] + t[None, :, None] * d[:, None]).reshape(-1, 2))
    return float((seg * inside.reshape(-1, samples).mean(axis=1)).sum())


def _reaches(free: np.ndarray, layout: Layout, start_xy: np.ndarray, goal_xy: np.ndarray,
             near: float) -> bool:
    """Whether the 8-connected region of ``free`` holding ``start_xy`` comes within ``near``
    [m] of ``goal_xy``."""
    labels, _ = ndimage.label(free, structure=_EIGHT)
    flat = labels.reshape(-1)
    start = flat[int(layout.to_cell(start_xy))]
    if start == 0:
        return False
    dist = np.linalg.norm(layout.flat_centers() - goal_xy, axis=1)
    return bool(((flat == start) & (dist <= near)).any())


def hall_refusal(scene: Scene) -> str | None:
    """Why ``scene`` is not a guiding task (one phrase), or None when it passes every check.
    The loader has already checked that the destination is reachable at all."""
    layout = scene.layout
    shape = layout.shape
    clear = ~layout.avoid.reshape(shape)
    goal = layout.destination_xy
    human = np.asarray(scene.task.human_start, float)
    robot = np.asarray(scene.task.robot_start, float)
    if not _reaches(layout.free_human.reshape(shape) & clear, layout, human, goal,
                    scene.task.arrival_radius):
        return "the avoid areas close the visitor's only way to the destination"
    if not _reaches(layout.free_robot.reshape(shape) & clear, layout, robot, goal,
                    ROBOT_NEAR_DESTINATION):
        return ("the robot's base does not fit a passage of the way round the avoid areas "
                "to the destination")
    route, _ = straight_route(scene)
    inside = inside_length(scene, np.vstack([human[None], route[1:], goal[None]]))
    if inside < ROUTE_INSIDE_MIN:
        return (f"a straight walker's route crosses {inside:.2f} m of avoid area (needs "
                f"{ROUTE_INSIDE_MIN:g} m: no ambiguity possible)")
    return None

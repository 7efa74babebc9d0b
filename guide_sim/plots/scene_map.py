"""The `show` figure: a top-down map of a scene for its author, without running a trial.

What the planner and the visitor model will see: walls, obstacles, boards with their names
(the destination highlighted), avoid areas with their labels, the visitor's and the robot's
start poses (heading arrows), and two paths from the visitor's start to the destination's view
point:

- the visitor's shortest path: the way a visitor takes without a guide, the shortest
  collision-free path on the planner grid (8-connected Dijkstra over ``layout.free_human``,
  string-pulled) that ignores the avoid areas, which a visitor does not notice;
- the guide's target path: the path the guide wants the visitor to walk
  (planner.cost.GuidingMap.target_path, which keeps out of and away from the avoid areas),
  resampled every t_per_step at the nominal walking speed, the points the plan cost compares
  predicted positions with.

Optionally the planner's clearance grid (distance from each cell to the nearest obstacle or
wall) is shaded underneath.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from guide_sim.common import palette
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.plots.hall import draw_hall, new_figure, save_figure
from guide_sim.scene import Scene
from planner.cost import GuidingMap
from planner.layout import Layout
from planner.paths import distance_field, grid_graph

HEADING_ARROW = 0.8
"""Length [m] of the start-heading arrows."""


def visitor_shortest_path(layout: Layout, start_xy: np.ndarray) -> np.ndarray:
    """Waypoints (n, 2) [m] of the shortest collision-free path from ``start_xy`` to the
    destination's view point, ignoring avoid areas (the visitor on its own)."""
    graph = grid_graph(layout, layout.free_human, np.ones(layout.shape))
    field = distance_field(layout, graph, layout.destination_xy)
    if not np.isfinite(field.dist[int(layout.to_cell(np.asarray(start_xy, float)))]):
        return np.asarray(start_xy, float)[None]
    return field.path_from(start_xy, layout.destination_xy, layout.free_human)


def path_length(points: np.ndarray) -> float:
    """Length [m] of a polyline (n, 2)."""
    return float(np.linalg.norm(np.diff(points, axis=0), axis=1).sum())


def _arrow(ax: Axes, xy: tuple[float, float], heading: float, color: object) -> None:
    ax.annotate("", xy=(xy[0] + HEADING_ARROW * math.cos(heading),
                        xy[1] + HEADING_ARROW * math.sin(heading)), xytext=xy,
                arrowprops={"arrowstyle": "-|>", "color": color, "lw": 2}, zorder=6)


def draw_clearance(ax: Axes, fig: Figure, layout: Layout) -> None:
    """The clearance grid [m] shaded under the map, with a colour bar."""
    w, h = layout.size
    im = ax.imshow(np.clip(layout.clearance, 0.0, None), origin="lower", extent=(0, w, 0, h),
                   cmap="Blues", alpha=0.55, zorder=0, interpolation="nearest")
    fig.colorbar(im, ax=ax, shrink=0.8, label="planner clearance: distance to obstacle [m]")


def scene_map_figure(scene: Scene, *, clearance: bool = False,
                     config: TrialConfig = DEFAULT_CONFIG) -> Figure:
    """The map of ``scene`` (see the module docstring) as a matplotlib figure."""
    fig, ax = new_figure((10, 8))
    layout = scene.layout
    if clearance:
        draw_clearance(ax, fig, layout)
    draw_hall(ax, scene)
    task = scene.task
    dest = scene.destination
    ax.plot(*dest.view_point, marker="*", ms=18, color=palette.DESTINATION, mec="k", zorder=5,
            ls="none", label=f"destination: board {dest.name} (view point)")

    start = np.asarray(task.human_start, float)
    alone = visitor_shortest_path(layout, start)
    ax.plot(alone[:, 0], alone[:, 1], "--", color=palette.VISITOR, lw=2, zorder=4,
            label=f"visitor's shortest path, no guide ({path_length(alone):.1f} m)")
    motion = config.prediction.motion
    target = GuidingMap(layout, config.cost).target_path(start, motion.nominal_speed
                                                         * motion.t_per_step)
    pts = target.points
    ax.plot(pts[:, 0], pts[:, 1], "-", color=palette.TARGET_PATH, lw=2, marker=".", ms=6,
            zorder=4, label=f"guide's target path ({path_length(pts):.1f} m, "
                            f"{target.n_g} steps of {motion.t_per_step:g} s)")

    ax.plot(*task.human_start, "o", color=palette.VISITOR, ms=11, mec="k", zorder=6,
            ls="none", label="visitor start")
    _arrow(ax, task.human_start, task.human_heading, palette.VISITOR)
    ax.plot(*task.robot_start, "s", color=palette.ROBOT, ms=10, zorder=6, ls="none",
            label="robot start")
    _arrow(ax, task.robot_start, task.robot_heading, palette.ROBOT)
    _draw_bystanders(ax, scene, config)

    w, h = scene.hall_size
    ax.set_title(f"{scene.name}: {scene.description}\n{w:g} m x {h:g} m, time limit "
                 f"{task.time_limit:g} s, arrival radius {task.arrival_radius:g} m",
                 fontsize=10)
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.08), ncol=2, fontsize=8,
              frameon=False)
    fig.tight_layout()
    return fig


def _draw_bystanders(ax: Axes, scene: Scene, config: TrialConfig) -> None:
    """The bystanders of trial seed 0 where they start, each with a line to the spot of the
    first board it walks to (nothing for a hall without them)."""
    from guide_sim.trial.crowd import make_crowd

    crowd = make_crowd(scene, config, 0)
    if crowd is None:
        return
    for i in range(crowd.count):
        ax.plot(*zip(crowd.xy[i], crowd.spot[i], strict=True), ":", color=palette.BYSTANDER,
                lw=1.2, zorder=4)
    ax.plot(crowd.xy[:, 0], crowd.xy[:, 1], "o", color=palette.BYSTANDER, ms=9, mec="k",
            zorder=6, ls="none", label=f"{crowd.count} bystanders' starts (trial seed 0), "
                                       "dotted to their first board")


def plot_scene_map(path: str | Path, scene: Scene, *, clearance: bool = False,
                   config: TrialConfig = DEFAULT_CONFIG) -> None:
    """Write the map of ``scene`` as a PNG (whole or not at all)."""
    save_figure(scene_map_figure(scene, clearance=clearance, config=config), path)

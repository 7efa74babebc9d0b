"""The target human path and the paper's distance / time / affordance cost (eq. 1-10).

As docs/paper-reading.md reads it. With predicted visitor positions q_1 .. q_L (one per
t_per_step after now, ending at arrival or the search depth) and the target path
p_0 .. p_{n_g} (p_0 the visitor now, p_{n_g} the destination's view point)::

    C_dist = sum_i || q_i - p_{min(i, n_g)} ||
    C_time = t_per_step * #{ i : i > n_g }
    C_aff  = C_0 * #{ i : q_i in an avoid area }
    C_final = w_d * C_dist / k_d + w_t * C_time + w_aff * C_aff
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from planner.layout import Layout
from planner.params import Checked, param
from planner.paths import DistanceField, distance_field, grid_graph, resample
from planner.per_layout import per_layout


@dataclass(frozen=True)
class CostParams(Checked):
    """Weights of eq. 10 (paper values) and how the target path treats avoid areas.

    Attributes:
        w_d, k_d, w_t, w_aff: Weights and normaliser of C_final.
        C_0: Affordance cost per predicted position in an avoid area.
        avoid_weight: Path-length multiplier inside avoid areas for the target path (large:
            the path leaves them by the shortest way if it starts inside).
        avoid_margin: Within this of an avoid area [m] the path length counts
            ``near_avoid_weight`` times, so the target path keeps to the middle of a corridor
            instead of grazing the area.
        near_avoid_weight: That multiplier.
        axis_lookahead: The sample arcs are symmetric about the visitor -> the point this far
            [m] further along the target path (the guiding direction; ours).
        w_disc: Weight of a group member's discomfort (ours; the paper's C_final has no such
            term): a group's simulations (planner/group_rollouts.py) charge ``w_disc *
            t_per_step`` for every step that ends with the robot within ``personal_zone`` of a
            member, every member counted alike, so the robot keeps out of every member's
            personal zone as t_dp measures it. 1: a step in a member's personal zone costs
            what a step of delay costs (``w_t``). A visitor guided alone is costed by the
            paper's C_final only (its trials as before, bit for bit).
        personal_zone: That zone's radius between the centres [m]: 1.2 m, the far limit of
            Hall's personal distance (Hall 1966, 4 ft), the t_dp metric's d_p.
    """

    w_d: float = param(1.0, 0.0, 1e3)
    k_d: float = param(100.0, 0.0, 1e6, low_open=True, unit="m")
    w_t: float = param(1.0, 0.0, 1e3)
    w_aff: float = param(1.0, 0.0, 1e3)
    C_0: float = param(10.0, 0.0, 1e4)
    avoid_weight: float = param(50.0, 1.0, 1e4)
    avoid_margin: float = param(1.0, 0.0, 10.0, unit="m")
    near_avoid_weight: float = param(3.0, 1.0, 1e4)
    axis_lookahead: float = param(2.4, 0.0, 20.0, unit="m")
    w_disc: float = param(1.0, 0.0, 1e3)
    personal_zone: float = param(1.2, 0.0, 10.0, unit="m")


@dataclass(frozen=True)
class TargetPath:
    """Target human path resampled every t_per_step at the nominal speed.

    Attributes:
        points: (n_g + 1, 2) [m]; points[0] is the visitor now, points[-1] the view point.
        corners: (m, 2) [m] the smoothed path the points are resampled from (its turns).
    """

    points: np.ndarray
    corners: np.ndarray | None = None

    @property
    def n_g(self) -> int:
        """Steps the visitor needs along the target path."""
        return len(self.points) - 1

    def at(self, i: np.ndarray) -> np.ndarray:
        """Target point for step index i (time-aligned, the last one past the end)."""
        return self.points[np.minimum(np.asarray(i), self.n_g)]


def distance_cost(real_xy: np.ndarray, target: TargetPath) -> np.ndarray:
    """C_dist for predicted positions (..., L, 2), step i = 1..L."""
    L = real_xy.shape[-2]
    return np.linalg.norm(real_xy - target.at(np.arange(1, L + 1)), axis=-1).sum(axis=-1)


def time_cost(n_steps: np.ndarray, n_g: int, t_per_step: float) -> np.ndarray:
    """C_time: t_per_step for each of n_steps predicted steps beyond n_g."""
    return t_per_step * np.maximum(np.asarray(n_steps) - n_g, 0)


def affordance_cost(in_avoid: np.ndarray, C_0: float) -> np.ndarray:
    """C_aff for per-step avoid flags (..., L)."""
    return C_0 * np.asarray(in_avoid).sum(axis=-1)


def final_cost(c_dist: np.ndarray, c_time: np.ndarray, c_aff: np.ndarray, p: CostParams
               ) -> np.ndarray:
    """C_final of eq. 10."""
    return p.w_d * np.asarray(c_dist) / p.k_d + p.w_t * np.asarray(c_time) + p.w_aff * np.asarray(
        c_aff)


def step_cost(
    i: np.ndarray, real_xy: np.ndarray, in_avoid: np.ndarray, target: TargetPath,
    t_per_step: float, p: CostParams,
) -> np.ndarray:
    """The share of C_final contributed by step i alone; summing it over i gives C_final."""
    d = np.linalg.norm(real_xy - target.at(i), axis=-1)
    late = (np.asarray(i) > target.n_g) * t_per_step
    return p.w_d * d / p.k_d + p.w_t * late + p.w_aff * p.C_0 * in_avoid


ROBOT_PATH_REACH = 0.6
"""How far [m] a base that stands outside the passable cells looks for the nearest one to set
out from (three cells of 0.2 m: out of an obstacle's margin, or round a person's disc)."""


class GuidingMap:
    """Per-layout fields the guides share: shortest paths avoiding obstacles and avoid areas.

    Build it with :meth:`of` to share one per (layout, parameters).
    """

    @classmethod
    def of(cls, layout: Layout, params: CostParams | None = None) -> GuidingMap:
        """The shared map of a layout (built on first use; its fields are computed lazily)."""
        p = params or CostParams()
        return per_layout(layout, ("guiding", p), lambda: cls(layout, p))

    def __init__(self, layout: Layout, params: CostParams | None = None) -> None:
        self.layout = layout
        self.params = params or CostParams()
        near = (layout.avoid_distance > 0) & (layout.avoid_distance < self.params.avoid_margin)
        p = self.params
        weight = np.where(layout.avoid, p.avoid_weight, np.where(near, p.near_avoid_weight, 1.0))
        self._weight = weight
        self._human_graph = grid_graph(layout, layout.free_human, weight)
        self._robot_graph = grid_graph(layout, layout.free_robot, weight)
        self._clear_human = layout.free_human & ~layout.avoid

    @cached_property
    def human_field(self) -> DistanceField:
        """Visitor's avoid-aware shortest paths to the destination's view point."""
        return distance_field(self.layout, self._human_graph, self.layout.destination_xy)

    @cached_property
    def robot_field(self) -> DistanceField:
        """Robot's avoid-aware shortest paths to the destination's view point."""
        return distance_field(self.layout, self._robot_graph, self.layout.destination_xy)

    def target_path(self, visitor_xy: np.ndarray, spacing: float) -> TargetPath:
        """Target human path from the visitor, resampled every ``spacing`` m."""
        pts = self.human_field.path_from(visitor_xy, self.layout.destination_xy,
                                         self._clear_human)
        return TargetPath(resample(pts, spacing), pts)

    def robot_path(self, robot_xy: np.ndarray, goal_xy: np.ndarray | None = None) -> np.ndarray:
        """Smoothed robot waypoints (n, 2) to ``goal_xy`` (default: the destination)."""
        if goal_xy is None:
            return self.robot_field.path_from(robot_xy, self.layout.destination_xy,
                                              self.layout.free_robot & ~self.layout.avoid)
        field = distance_field(self.layout, self._robot_graph, goal_xy)
        return field.path_from(robot_xy, goal_xy, self.layout.free_robot)

    def robot_path_within(self, robot_xy: np.ndarray, goal_xy: np.ndarray, passable: np.ndarray,
                          *, reach: float = ROBOT_PATH_REACH) -> np.ndarray | None:
        """Smoothed robot waypoints (n, 2) [m] from ``robot_xy`` to ``goal_xy`` over the
        ``passable`` cells (layout-shaped), None where the goal is not reachable over them. A
        start outside them (the base pushed into an obstacle's margin, or next to a person)
        sets out from the passable cell within ``reach`` [m] with the shortest way on."""
        layout = self.layout
        field = distance_field(layout, grid_graph(layout, passable, self._weight), goal_xy)
        start = np.asarray(robot_xy, float)
        cell = int(layout.to_cell(start))
        if np.isfinite(field.dist[cell]):
            return field.path_from(start, goal_xy, passable)
        centers = layout.flat_centers()
        away = np.linalg.norm(centers - start, axis=1)
        way = np.where(away <= reach, away + field.dist, np.inf)
        best = int(np.argmin(way))
        if not np.isfinite(way[best]):
            return None
        return np.vstack([start[None], field.path_from(centers[best], goal_xy, passable)])

    @cached_property
    def lookahead_cells(self) -> np.ndarray:
        """(n_cells,) the cell about ``axis_lookahead`` further along the visitor's target path
        (an 8-connected hop covers 1.2 cells on average)."""
        return self.human_field.lookahead(round(self.params.axis_lookahead / self.layout.cell
                                                / 1.2))

    @cached_property
    def steps_to_go(self) -> np.ndarray:
        """(n_cells,) target-path length to the destination [m] (avoid cells count as walked)."""
        weight = np.ones(self.layout.shape)
        g = grid_graph(self.layout, self.layout.free_human, weight)
        return distance_field(self.layout, g, self.layout.destination_xy).dist

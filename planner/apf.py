"""Artificial-potential-field guide (baseline, after Zhang et al.): leading behavior only.

The robot's velocity is the sum of an attraction towards the next waypoint of its own
avoid-aware shortest path to the destination, repulsions from obstacles and avoid areas
(gradients of the clearance and avoid-distance fields, Khatib's 1/d - 1/d0 form), scaled by a
human-adaptive factor: full speed while the visitor is within ``follow_distance``, slowing
linearly to a stop at ``stop_distance`` (the robot waits for a lagging visitor).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from planner.behaviors import LEADING, Behavior
from planner.cost import GuidingMap
from planner.group import focus
from planner.guide import Command, Observation
from planner.layout import Layout
from planner.params import Checked, param, require


@dataclass(frozen=True)
class APFParams(Checked):
    """Gains and ranges of the potential field.

    Attributes:
        k_att: Attraction gain [m/s].
        waypoint_ahead: How far along its path the robot's attracting waypoint lies [m].
        k_obstacle, obstacle_range: Obstacle repulsion gain and influence distance [m].
        k_avoid, avoid_range: Avoid-area repulsion gain and influence distance [m].
        follow_distance, stop_distance: Human-adaptive slow-down band [m]: full speed while
            the visitor is within follow_distance, stopping at stop_distance; the robot also
            waits while it is more than stop_distance ahead of the visitor along the target
            path (keeps it from running away).
    """

    k_att: float = param(1.2, 0.0, 10.0, unit="m/s")
    waypoint_ahead: float = param(1.6, 0.0, 20.0, unit="m")
    k_obstacle: float = param(0.03, 0.0, 10.0)
    obstacle_range: float = param(0.9, 0.0, 10.0, low_open=True, unit="m")
    k_avoid: float = param(0.04, 0.0, 10.0)
    avoid_range: float = param(1.0, 0.0, 10.0, low_open=True, unit="m")
    follow_distance: float = param(2.0, 0.0, 50.0, unit="m")
    stop_distance: float = param(3.5, 0.0, 50.0, unit="m")

    def _check(self) -> None:
        require(self.stop_distance > self.follow_distance, "stop_distance", self.stop_distance,
                f"above follow_distance ({self.follow_distance:g} m): the slow-down band "
                "needs a width")


class APFGuide:
    """The APF baseline behind the Guide protocol: leading only, a velocity every step.

    Args:
        behavior: The behavior it executes (the leading guide's speed limit).
        t_per_step: The decision period [s]: the commanded target is where the velocity
            takes the base in one period.
        keep_free: The attraction ends this far [m] from the destination's view point, which
            the robot leaves free for the visitor (planner.mcts_guide.destination_keep_free).
    """

    name = "apf"

    def __init__(self, layout: Layout, params: APFParams | None = None, *,
                 behavior: Behavior = LEADING, guiding: GuidingMap | None = None,
                 t_per_step: float = 1.0, keep_free: float = 0.0) -> None:
        self.layout = layout
        self.params = params or APFParams()
        self.behavior = behavior
        self.keep_free = keep_free
        self.guiding = guiding or GuidingMap.of(layout)
        self.t_per_step = t_per_step
        gy, gx = np.gradient(layout.clearance, layout.cell)
        self._clear_grad = np.stack([gx, gy], axis=-1).reshape(-1, 2)
        ay, ax = np.gradient(layout.avoid_distance, layout.cell)
        self._avoid_grad = np.stack([ax, ay], axis=-1).reshape(-1, 2)
        hops = max(1, round(self.params.waypoint_ahead / layout.cell))
        self._waypoint = self.guiding.robot_field.lookahead(hops)
        self._centers = layout.flat_centers()

    def velocity(self, robot_xy: np.ndarray, visitor_xy: np.ndarray) -> np.ndarray:
        """Commanded planar velocity (2,) [m/s]."""
        p, L = self.params, self.layout
        cell = int(L.to_cell(robot_xy))
        wp = self._centers[self._waypoint[cell]]
        if np.linalg.norm(wp - robot_xy) < 1e-6:
            wp = L.destination_xy
        d = wp - robot_xy
        v = p.k_att * d / max(float(np.linalg.norm(d)), 1e-6)
        if float(np.linalg.norm(robot_xy - L.destination_xy)) < self.keep_free:
            v = np.zeros(2)  # there: leave the view point to the visitor
        v = v + self._repulsion(L.clearance.reshape(-1)[cell] - L.robot_radius,
                                self._clear_grad[cell], p.k_obstacle, p.obstacle_range)
        v = v + self._repulsion(L.avoid_distance.reshape(-1)[cell], self._avoid_grad[cell],
                                p.k_avoid, p.avoid_range)
        gap = float(np.linalg.norm(visitor_xy - robot_xy))
        ahead = (self.guiding.steps_to_go[int(L.to_cell(visitor_xy))]
                 - self.guiding.steps_to_go[cell])
        scale = np.clip((p.stop_distance - gap) / (p.stop_distance - p.follow_distance), 0.0, 1.0)
        if ahead > p.stop_distance:
            scale = 0.0
        v = v * scale
        speed = float(np.linalg.norm(v))
        if speed > self.behavior.speed:
            v = v * self.behavior.speed / speed
        return v

    @staticmethod
    def _repulsion(d: float, grad: np.ndarray, k: float, d0: float) -> np.ndarray:
        if d >= d0 or not np.isfinite(d):
            return np.zeros(2)
        d = max(d, 0.05)
        n = grad / max(float(np.linalg.norm(grad)), 1e-9)
        return k * (1.0 / d - 1.0 / d0) / (d * d) * n

    def command(self, obs: Observation) -> Command:
        obs = focus(self.layout, self.guiding.steps_to_go, obs)  # a group: its last member
        v = self.velocity(np.asarray(obs.robot_xy, float), np.asarray(obs.visitor_xy, float))
        return Command(self.behavior, np.asarray(obs.robot_xy, float) + v * self.t_per_step)

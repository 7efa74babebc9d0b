"""What the closed loop drives: a kinematic plant (planner-level trials) and shared control.

A plant holds the robot base and the visitor body, takes base waypoints and visitor targets,
and advances one control period. The MuJoCo plant lives in guide_sim/physics.py.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

SAFE_GAP = 0.75
"""The base never drives closer than this to the visitor's centre [m] (0.35 + 0.25 + margin)."""


@dataclass(frozen=True)
class GestureCommand:
    """Point at ``target_xyz`` and look at the visitor; None in a Plant call means rest pose."""

    target_xyz: np.ndarray
    look_at_xyz: np.ndarray


class Plant(Protocol):
    control_dt: float
    sim_time: float

    def robot_xy(self) -> np.ndarray: ...
    def visitor_xy(self) -> np.ndarray: ...
    def command_robot(self, waypoints: np.ndarray, speed: float,
                      gesture: GestureCommand | None) -> None: ...
    def command_visitor(self, target_xy: np.ndarray, speed: float) -> None: ...
    def advance(self) -> None: ...
    def collisions(self) -> dict[str, int] | None: ...


class PathFollower:
    """Planar velocity along waypoints at a speed limit, yielding to the visitor."""

    def __init__(self) -> None:
        self.waypoints = np.zeros((0, 2))
        self.speed = 0.0

    def set(self, waypoints: np.ndarray, speed: float) -> None:
        self.waypoints = np.asarray(waypoints, float).reshape(-1, 2)
        self.speed = float(speed)

    def velocity(self, robot_xy: np.ndarray, visitor_xy: np.ndarray, dt: float,
                 tolerance: float = 0.03) -> np.ndarray:
        """Velocity (2,) [m/s] for the next ``dt``; zero at the end or when it would crowd."""
        while len(self.waypoints) and np.linalg.norm(self.waypoints[0] - robot_xy) < tolerance:
            self.waypoints = self.waypoints[1:]
        if not len(self.waypoints) or self.speed <= 0.0:
            return np.zeros(2)
        d = self.waypoints[0] - robot_xy
        dist = float(np.linalg.norm(d))
        # Slow into the final waypoint so the base stops on it instead of overshooting.
        speed = self.speed if len(self.waypoints) > 1 else min(self.speed, 1.5 * dist + 0.05)
        v = d / dist * min(speed, dist / dt)
        nxt = robot_xy + v * dt
        gap_now = float(np.linalg.norm(visitor_xy - robot_xy))
        gap_next = float(np.linalg.norm(visitor_xy - nxt))
        if gap_next < SAFE_GAP and gap_next < gap_now:
            # Slide along the visitor's safety circle instead of into it.
            n = (robot_xy - visitor_xy) / max(gap_now, 1e-9)
            v = v - min(0.0, float(v @ n)) * n
        return v


class KinematicPlant:
    """Robot and visitor as points moving at their commanded velocities."""

    def __init__(self, robot_xy: np.ndarray, visitor_xy: np.ndarray,
                 control_dt: float = 0.02) -> None:
        self.control_dt = control_dt
        self.sim_time = 0.0
        self._robot = np.asarray(robot_xy, float).copy()
        self._visitor = np.asarray(visitor_xy, float).copy()
        self._follower = PathFollower()
        self._visitor_target = self._visitor.copy()
        self._visitor_speed = 0.0

    def robot_xy(self) -> np.ndarray:
        return self._robot.copy()

    def visitor_xy(self) -> np.ndarray:
        return self._visitor.copy()

    def command_robot(self, waypoints: np.ndarray, speed: float,
                      gesture: GestureCommand | None) -> None:
        self._follower.set(waypoints, speed)

    def command_visitor(self, target_xy: np.ndarray, speed: float) -> None:
        self._visitor_target = np.asarray(target_xy, float).copy()
        self._visitor_speed = float(speed)

    def advance(self) -> None:
        dt = self.control_dt
        self._robot = self._robot + self._follower.velocity(self._robot, self._visitor, dt) * dt
        d = self._visitor_target - self._visitor
        dist = float(np.linalg.norm(d))
        if dist > 1e-9:
            self._visitor = self._visitor + d / dist * min(dist, self._visitor_speed * dt)
        self.sim_time += dt

    def collisions(self) -> dict[str, int] | None:
        return None

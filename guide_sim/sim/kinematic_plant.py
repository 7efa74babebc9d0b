"""The kinematic plant: planner-level trials with robot and visitor as moving points; its
posed bodies are an ideal robot's (guide_sim.perception.bodies.ideal_bodies), whose gestures
are exactly what the executor commands, at once."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from guide_sim.perception.bodies import PosedBodies, ideal_bodies
from guide_sim.sim.params import CONTROL_DT, DEFAULT_BASE, BaseParams
from guide_sim.sim.plant import PathFollower

if TYPE_CHECKING:  # a Literal, for annotations only: names.py loads MuJoCo
    from guide_sim.sim.names import Side


class KinematicPlant:
    """Robot and visitor as points moving at their commanded velocities; no arms, no head."""

    def __init__(self, robot_xy: np.ndarray, visitor_xy: np.ndarray,
                 control_dt: float = CONTROL_DT, base: BaseParams = DEFAULT_BASE) -> None:
        self.control_dt = control_dt
        self.sim_time = 0.0
        self.unusable: str | None = None  # points have no servos
        self._robot = np.asarray(robot_xy, float).copy()
        self._visitor = np.asarray(visitor_xy, float).copy()
        self._follower = PathFollower(base)
        self._visitor_target = self._visitor.copy()
        self._visitor_speed = 0.0
        self._pointing_arm: Side | None = None
        self._aim: np.ndarray | None = None
        self._look_at: np.ndarray | None = None

    def robot_pose(self) -> tuple[float, float, float]:
        return float(self._robot[0]), float(self._robot[1]), 0.0

    def robot_xy(self) -> np.ndarray:
        return self._robot.copy()

    def visitor_xy(self) -> np.ndarray:
        return self._visitor.copy()

    def drive(self, waypoints: np.ndarray, speed: float) -> None:
        self._follower.set(waypoints, speed)

    def face(self, yaw: float | None) -> None:
        """A point has no heading."""

    def point(self, side: Side, target_xyz: np.ndarray, base_yaw: float | None = None) -> None:
        self._pointing_arm = side
        self._aim = np.asarray(target_xyz, float).copy()

    def rest_arms(self) -> None:
        self._pointing_arm = None
        self._aim = None

    @property
    def pointing_arm(self) -> Side | None:
        return self._pointing_arm

    def look_at(self, target_xyz: np.ndarray | None) -> None:
        """The ideal robot's head looks there at once (None: ahead)."""
        self._look_at = None if target_xyz is None else np.asarray(target_xyz, float).copy()

    def posed_bodies(self) -> PosedBodies:
        """The ideal robot: the pointing arm exactly on its aim, the head on its point."""
        pointing = None if self._pointing_arm is None or self._aim is None else (
            self._pointing_arm, self._aim)
        return ideal_bodies(self.sim_time, self._robot, self._visitor, pointing=pointing,
                            look_at_xyz=self._look_at)

    def command_visitor(self, target_xy: np.ndarray, duration: float) -> None:
        self._visitor_target = np.asarray(target_xy, float).copy()
        dist = float(np.linalg.norm(self._visitor_target - self._visitor))
        self._visitor_speed = dist / duration if duration > 0 else np.inf

    def advance(self) -> None:
        dt = self.control_dt
        self._robot = self._robot + self._follower.velocity(self._robot, self._visitor, dt) * dt
        d = self._visitor_target - self._visitor
        dist = float(np.linalg.norm(d))
        if dist > 1e-9:
            self._visitor = self._visitor + d / dist * min(dist, self._visitor_speed * dt)
        self.sim_time += dt

    def visitor_tracking_errors(self) -> np.ndarray | None:
        return None

    def collisions(self) -> dict[str, int] | None:
        return None

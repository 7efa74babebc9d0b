"""The kinematic plant: planner-level trials with robot and visitor as moving points; its
posed bodies are an ideal robot's (guide_sim.perception.bodies.ideal_bodies), whose gestures
are exactly what the executor commands, at once."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from guide_sim.perception.bodies import PosedBodies, ideal_bodies
from guide_sim.sim.crowd_guard import CrowdGuard
from guide_sim.sim.params import CONTROL_DT, DEFAULT_BASE, BaseParams
from guide_sim.sim.plant import PathFollower

if TYPE_CHECKING:  # a Literal, for annotations only: names.py loads MuJoCo
    from guide_sim.sim.names import Side


class KinematicPlant:
    """Robot and visitor as points moving at their commanded velocities; no arms, no head;
    bystanders where they are placed (:meth:`place_bystanders`), the robot yielding to them."""

    def __init__(self, robot_xy: np.ndarray, visitor_xy: np.ndarray,
                 control_dt: float = CONTROL_DT, base: BaseParams = DEFAULT_BASE) -> None:
        self.control_dt = control_dt
        self.sim_time = 0.0
        self.unusable: str | None = None  # points have no servos
        self._robot = np.asarray(robot_xy, float).copy()
        self._visitor = np.asarray(visitor_xy, float).copy()
        self._follower = PathFollower(base)
        self._crowd_guard = CrowdGuard(base)
        self._bystander_xy = np.zeros((0, 2))
        self._bystander_v = np.zeros((0, 2))
        self._visitor_target = self._visitor.copy()
        self._visitor_speed = 0.0
        self._pointing_arm: Side | None = None
        self._beckoning_arm: Side | None = None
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
        self._beckoning_arm = None
        self._aim = np.asarray(target_xyz, float).copy()

    def beckon(self, side: Side, toward_xyz: np.ndarray, base_yaw: float | None = None) -> None:
        """The ideal robot's arm raised at once towards ``toward_xyz`` (no wave is drawn)."""
        self._pointing_arm = None
        self._beckoning_arm = side
        self._aim = np.asarray(toward_xyz, float).copy()

    @property
    def beckoning_arm(self) -> Side | None:
        return self._beckoning_arm

    def rest_arms(self) -> None:
        self._pointing_arm = None
        self._beckoning_arm = None
        self._aim = None

    @property
    def pointing_arm(self) -> Side | None:
        return self._pointing_arm

    def look_at(self, target_xyz: np.ndarray | None) -> None:
        """The ideal robot's head looks there at once (None: ahead)."""
        self._look_at = None if target_xyz is None else np.asarray(target_xyz, float).copy()

    def posed_bodies(self) -> PosedBodies:
        """The ideal robot: the pointing (or beckoning) arm exactly on its aim, the head on its
        point."""
        arm = self._pointing_arm or self._beckoning_arm
        pointing = None if arm is None or self._aim is None else (arm, self._aim)
        return ideal_bodies(self.sim_time, self._robot, self._visitor, pointing=pointing,
                            look_at_xyz=self._look_at, bystanders_xy=self._bystander_xy)

    def place_bystanders(self, xy: np.ndarray, velocity: np.ndarray) -> None:
        """The bystanders' positions (n, 2) [m] (they are there at once) and velocities
        (n, 2) [m/s]."""
        self._bystander_xy = np.asarray(xy, float).reshape(-1, 2).copy()
        self._bystander_v = np.asarray(velocity, float).reshape(-1, 2).copy()

    def bystanders_xy(self) -> np.ndarray:
        return self._bystander_xy.copy()

    def bystander_contacts(self) -> np.ndarray | None:
        """None: contacts are overlaps of the body discs, found on the trajectory."""
        return None

    def command_visitor(self, target_xy: np.ndarray, duration: float) -> None:
        self._visitor_target = np.asarray(target_xy, float).copy()
        dist = float(np.linalg.norm(self._visitor_target - self._visitor))
        self._visitor_speed = dist / duration if duration > 0 else np.inf

    def advance(self) -> None:
        dt = self.control_dt
        v = self._follower.velocity(self._robot, self._visitor, dt)
        if len(self._bystander_xy):
            v = np.array(self._crowd_guard.filter_xy(
                float(self._robot[0]), float(self._robot[1]), float(v[0]), float(v[1]),
                float(v[0]), float(v[1]), self._bystander_xy.tolist(),
                self._bystander_v.tolist()))
        self._robot = self._robot + v * dt
        d = self._visitor_target - self._visitor
        dist = float(np.linalg.norm(d))
        if dist > 1e-9:
            self._visitor = self._visitor + d / dist * min(dist, self._visitor_speed * dt)
        self.sim_time += dt

    def visitor_tracking_errors(self) -> np.ndarray | None:
        return None

    def collisions(self) -> dict[str, int] | None:
        return None

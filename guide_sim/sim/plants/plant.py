"""What the closed loop drives: the Plant protocol and the base's path follower.

A plant holds the robot and the visitor bodies. It offers actuator-level commands (drive along
waypoints, face a heading, move an arm (``gesture``: one verb for every arm motion,
guide_sim.sim.arm.arm_motion), look at a point, walk the visitor to a target) and advances one
control period. How a guiding behavior uses them is decided one
layer up, in guide_sim.trial.execution; the plants only execute.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import numpy as np

from guide_sim.common.planar import norm
from guide_sim.perception.bodies import PosedBodies
from guide_sim.sim.params import BaseParams

if TYPE_CHECKING:  # a Literal, for annotations only: names.py loads MuJoCo
    from guide_sim.sim.arm.arm_motion import ArmMotion
    from guide_sim.sim.names import Side
    from guide_sim.sim.plants.separation import SeparationMonitor


class Plant(Protocol):
    """Robot and visitor bodies advanced one control period at a time."""

    control_dt: float
    sim_time: float
    separation: SeparationMonitor
    """The speed and separation monitor between every command and the servos (its ``gap0``,
    the protective distance the executors' base paths keep from people)."""
    unusable: str | None
    """Why no trial can be run on this plant (a robot servo unstable at the physics step), or
    None: a trial on an unusable plant is invalid with this reason and runs no step."""

    def robot_pose(self) -> tuple[float, float, float]:
        """Base (x [m], y [m], yaw [rad])."""

    def robot_xy(self) -> np.ndarray: ...
    def visitor_xy(self) -> np.ndarray: ...

    def posed_bodies(self) -> PosedBodies:
        """The robot's and the visitor's bodies now, for perception."""

    def drive(self, waypoints: np.ndarray, speed: float) -> None:
        """Follow waypoints (n, 2) [m] at ``speed`` [m/s], never into a person
        (guide_sim.sim.plants.separation)."""

    def face(self, yaw: float | None) -> None:
        """Turn the base to ``yaw`` [rad]; None faces the direction of travel."""

    def gesture(self, side: Side, motion: ArmMotion, base_yaw: float | None = None) -> None:
        """Execute ``motion`` with ``side``'s arm, for the base facing ``base_yaw`` [rad]
        (default: as it stands now); the motion decides what the other arm does."""

    @property
    def gesturing_arm(self) -> Side | None:
        """The arm executing a motion (None while the arms rest)."""

    @property
    def gesture_motion(self) -> ArmMotion | None:
        """The motion the gesturing arm executes (None while the arms rest)."""

    def rest_arms(self) -> None:
        """Both arms to their rest pose."""

    def look_at(self, target_xyz: np.ndarray | None) -> None:
        """Turn the head to look at a point [m]; None looks straight ahead."""

    def command_visitor(self, target_xy: np.ndarray, duration: float) -> None:
        """Walk the visitor's body to ``target_xy`` [m], arriving ``duration`` [s] from now."""

    def advance(self) -> None: ...

    def visitor_tracking_errors(self) -> np.ndarray | None:
        """Distance [m] between each commanded visitor target and the body when it was due
        (None where the body moves exactly as commanded)."""

    def collisions(self) -> dict[str, int] | None:
        """Contact onsets by kind (None where the plant has no contacts)."""


class PathFollower:
    """Planar velocity along waypoints at a speed limit (people are the separation monitor's,
    guide_sim.sim.plants.separation). Runs every control period on plain floats
    (guide_sim.common.planar: numpy's results, bit for bit)."""

    def __init__(self, params: BaseParams) -> None:
        self.params = params
        self._waypoints: list[tuple[float, float]] = []
        self._next = 0
        self.speed = 0.0

    @property
    def waypoints(self) -> np.ndarray:
        """The waypoints (n, 2) [m] not reached yet."""
        return np.array(self._waypoints[self._next:], float).reshape(-1, 2)

    def set(self, waypoints: np.ndarray, speed: float) -> None:
        self._waypoints = [(x, y) for x, y in
                           np.asarray(waypoints, float).reshape(-1, 2).tolist()]
        self._next = 0
        self.speed = float(speed)

    def velocity_xy(self, rx: float, ry: float, dt: float) -> tuple[float, float]:
        """Velocity (vx, vy) [m/s] of the robot at (rx, ry) [m] for the next ``dt``; zero at
        the end (its numpy reference: tests/test_tick_paths.py)."""
        p = self.params
        wps, i = self._waypoints, self._next
        while i < len(wps) and norm(wps[i][0] - rx, wps[i][1] - ry) < p.waypoint_tolerance:
            i += 1
        self._next = i
        if i == len(wps) or self.speed <= 0.0:
            return 0.0, 0.0
        dx, dy = wps[i][0] - rx, wps[i][1] - ry
        dist = norm(dx, dy)
        # Slow into the final waypoint so the base stops on it instead of overshooting.
        speed = self.speed if len(wps) - i > 1 else min(
            self.speed, p.approach_gain * dist + p.approach_speed)
        step = min(speed, dist / dt)
        return dx / dist * step, dy / dist * step


def stop_point(robot_xy: np.ndarray, velocity: np.ndarray, braking: float) -> np.ndarray:
    """Where a base at ``robot_xy`` moving at ``velocity`` (2,) [m/s] stops braking at
    ``braking`` [m/s^2] from now."""
    (vx, vy), (x, y) = np.asarray(velocity, float).tolist(), np.asarray(robot_xy, float).tolist()
    speed, b2 = norm(vx, vy), 2.0 * braking
    return np.array([x + vx * speed / b2, y + vy * speed / b2])

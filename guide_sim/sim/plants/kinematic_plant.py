"""The kinematic plant: planner-level trials with robot and visitor as moving points; its
posed bodies are an ideal robot's (guide_sim.perception.bodies.ideal_bodies), whose gestures
are exactly what the executor commands, at once.

The robot's point keeps the base's own limits as physics does (guide_sim.sim.plants.base_limits,
read from the MJCF): its command is clipped to the servos' top speed per axis, and it follows
the command as the velocity servos do, ``kv (v_cmd - v)`` clipped to their force limit on the
robot's mass, integrated at the world's physics step; the same separation monitor
(guide_sim.sim.plants.separation) and, in a trial's hall, the same wall guard
(guide_sim.sim.plants.base_guard, for the planner's body disc: the kinematic contacts are overlaps
of it) stand between the command and that servo, so it neither drives into a person nor
through a wall or a thin partition."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from guide_sim.perception.bodies import PosedBodies, ideal_bodies
from guide_sim.sim.arm.arm_motion import GesturingArm
from guide_sim.sim.params import (
    CONTROL_DT,
    DEFAULT_BASE,
    DEFAULT_PARAMS,
    DEFAULT_SEPARATION,
    BaseParams,
    SeparationParams,
    WorldParams,
)
from guide_sim.sim.plants.base_guard import NO_WALLS, BaseGuard
from guide_sim.sim.plants.base_limits import BaseLimits, base_limits
from guide_sim.sim.plants.plant import PathFollower
from guide_sim.sim.plants.separation import NO_ARMS, SeparationMonitor, raised_arms
from planner.layout import Layout

if TYPE_CHECKING:  # a Literal, for annotations only: names.py loads MuJoCo
    from guide_sim.scene import Scene
    from guide_sim.sim.arm.arm_motion import ArmMotion
    from guide_sim.sim.names import Side


class KinematicPlant(GesturingArm):
    """The robot as a point with the base's servo limits, the visitor as a point moving at
    its commanded velocity; no arms, no head; bystanders where they are placed
    (:meth:`place_bystanders`).

    Args:
        scene: The trial's hall (its walls and obstacles guard the base; None: no walls).
        world: The robot file (``world.robot_xml``) whose limits the base keeps, and the
            physics step its servo is integrated at.
        separation: The separation monitor's keys.
    """

    def __init__(self, robot_xy: np.ndarray, visitor_xy: np.ndarray,
                 control_dt: float = CONTROL_DT, base: BaseParams = DEFAULT_BASE, *,
                 scene: Scene | None = None, world: WorldParams = DEFAULT_PARAMS,
                 separation: SeparationParams = DEFAULT_SEPARATION) -> None:
        self.control_dt = control_dt
        self.sim_time = 0.0
        self.unusable: str | None = None  # points have no servos
        self._robot = np.asarray(robot_xy, float).copy()
        self._visitor = np.asarray(visitor_xy, float).copy()
        self._follower = PathFollower(base)
        self.limits: BaseLimits = base_limits(world.robot_xml)
        """The base's top speed, force limit, gain and mass from the MJCF."""
        lim = self.limits
        self._substeps = max(1, round(control_dt / world.timestep))
        self._v = [0.0, 0.0]
        """The base's velocity [m/s], as its servos reached it."""
        radius, human = (Layout.robot_radius, Layout.human_radius) if scene is None else \
            (scene.layout.robot_radius, scene.layout.human_radius)
        self._guard = None if scene is None else BaseGuard(scene, radius, lim.lag, base)
        self._radius = radius
        self.separation = SeparationMonitor(
            separation, braking=min(base.braking, lim.max_accel),
            reaction=control_dt + lim.lag, radii=radius + human, person_radius=human,
            top_speed=lim.max_speed)
        """The speed and separation monitor between the commands and the base's servos."""
        self._visitor_v = (0.0, 0.0)
        self._bystander_xy = np.zeros((0, 2))
        self._bystander_v = np.zeros((0, 2))
        self._visitor_target = self._visitor.copy()
        self._visitor_speed = 0.0
        self._gesture: ArmMotion | None = None
        self._gesture_side: Side | None = None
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

    def gesture(self, side: Side, motion: ArmMotion, base_yaw: float | None = None) -> None:
        """The ideal robot's arm on the motion's aim at once (whatever the motion)."""
        self._gesture, self._gesture_side = motion, side
        self._aim = np.asarray(motion.aim_xyz, float).copy()

    def rest_arms(self) -> None:
        self._gesture = None
        self._gesture_side = None
        self._aim = None

    def look_at(self, target_xyz: np.ndarray | None) -> None:
        """The ideal robot's head looks there at once (None: ahead)."""
        self._look_at = None if target_xyz is None else np.asarray(target_xyz, float).copy()

    def posed_bodies(self) -> PosedBodies:
        """The ideal robot: the gesturing arm exactly on its motion's aim, the head on its
        point."""
        arm = self._gesture_side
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
        x, y = float(self._robot[0]), float(self._robot[1])
        vx_now, vy_now = self._v
        vx, vy = self._follower.velocity_xy(x, y, dt)
        lim = self.limits
        top = lim.max_speed
        vx, vy = min(max(vx, -top), top), min(max(vy, -top), top)
        people = np.empty((1 + len(self._bystander_xy), 4))
        people[0] = (*self._visitor, *self._visitor_v)
        people[1:, :2], people[1:, 2:] = self._bystander_xy, self._bystander_v
        monitor = self.separation
        arms = NO_ARMS if self._aim is None else raised_arms(self.posed_bodies(), self._radius)
        vx, vy = monitor.limit(self.sim_time, x, y, vx, vy, vx_now, vy_now, people, arms)
        if self._guard is not None:
            vx, vy = self._guard.filter_xy(x, y, vx, vy, vx_now, vy_now)
        vx, vy = monitor.enforce(x, y, vx, vy, vx_now, vy_now, people, arms,
                                 NO_WALLS if self._guard is None else self._guard.limits)
        # the velocity servos: kv (v_cmd - v) within the force limit, on the robot's mass
        h = dt / self._substeps
        gain, force, mass = lim.kv, lim.max_force, lim.mass
        v = [vx_now, vy_now]
        for _ in range(self._substeps):
            for i, cmd in enumerate((vx, vy)):
                f = min(max(gain * (cmd - v[i]), -force), force)
                v[i] += f / mass * h
                if i == 0:
                    x += v[i] * h
                else:
                    y += v[i] * h
        self._v = v
        self._robot = np.array([x, y])
        d = self._visitor_target - self._visitor
        dist = float(np.linalg.norm(d))
        before = self._visitor
        if dist > 1e-9:
            self._visitor = self._visitor + d / dist * min(dist, self._visitor_speed * dt)
        self._visitor_v = tuple(((self._visitor - before) / dt).tolist())
        self.sim_time += dt

    def visitor_tracking_errors(self) -> np.ndarray | None:
        return None

    def collisions(self) -> dict[str, int] | None:
        return None

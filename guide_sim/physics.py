"""The MuJoCo plant: the closed loop's robot and visitor as simulated bodies.

Physics runs at the model's timestep; ``advance`` is one control period (~50 Hz). The base
follows its waypoints with the velocity servos (yielding to the visitor), faces its direction
of travel while leading and, while pointing, between the visitor and the gesture's target;
a gesture is solved by mink IK and
re-solved whenever the base has moved since, then executed by the arm's position servos
(targets ramped at a human pace); the other arm, and both while leading, go to rest. The
visitor's body is driven to its target cell by its own velocity servos.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from guide_sim.gestures import GestureSolver
from guide_sim.plants import GestureCommand, PathFollower
from guide_sim.robot import RobotHandle, VisitorHandle, wrap_angle
from guide_sim.scene import Scene
from guide_sim.world import build_model, make_data

CONTROL_DT = 0.02
"""Control period [s] (rounded to whole physics steps)."""
RESOLVE_MOVE = 0.03
"""Re-solve the pointing IK once the base moved this far [m] ..."""
RESOLVE_TURN = math.radians(1.0)
"""... or turned this much since the last solve [rad]."""
JOINT_SPEED = 2.0
"""Arm and head servo-target ramp [rad/s]."""
SIDE_HYSTERESIS = 0.4
"""The pointing arm changes sides only once the target is this far [m] across the midline."""
YAW_GAIN, YAW_RATE = 3.0, 1.5
"""Base heading P gain [1/s] and yaw-rate limit [rad/s]."""


class MujocoPlant:
    """Robot and visitor bodies in a MuJoCo model of the scene."""

    def __init__(self, scene: Scene, *, control_dt: float = CONTROL_DT) -> None:
        self.scene = scene
        self.model = build_model(scene)
        self.data = make_data(model := self.model)
        self.substeps = max(1, round(control_dt / model.opt.timestep))
        self.control_dt = self.substeps * model.opt.timestep
        self.robot = RobotHandle(model)
        self.visitor = VisitorHandle(model)
        self.solver = GestureSolver(model)
        self._follower = PathFollower()
        self._gesture: GestureCommand | None = None
        self._arm_goal = {s: self.solver.rest_pose(s) for s in ("left", "right")}
        self._pointing_arm: str | None = None
        self._solved_at: tuple[float, float, float] | None = None
        self._visitor_target = self.visitor.position(self.data)
        self._visitor_speed = 0.0
        self._yaw_goal = self.robot.base_pose(self.data)[2]
        self._classify_geoms()
        self._touching = {"robot_obstacle": False, "robot_human": False}
        self._contacts = {"robot_obstacle": 0, "robot_human": 0}

    @property
    def sim_time(self) -> float:
        return float(self.data.time)

    @property
    def pointing_arm(self) -> str | None:
        """The arm executing the current gesture (None while leading)."""
        return self._pointing_arm

    @property
    def gesture_target(self) -> np.ndarray | None:
        return None if self._gesture is None else self._gesture.target_xyz

    def _classify_geoms(self) -> None:
        m = self.model
        body_names = [m.body(i).name for i in range(m.nbody)]
        geom_body = m.geom_bodyid
        self._robot_geom = np.array([body_names[b].startswith("robot/") for b in geom_body])
        self._visitor_geom = np.array([body_names[b].startswith("visitor/") for b in geom_body])
        floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, "floor")
        self._obstacle_geom = ~self._robot_geom & ~self._visitor_geom
        if floor >= 0:
            self._obstacle_geom[floor] = False

    def robot_xy(self) -> np.ndarray:
        x, y, _ = self.robot.base_pose(self.data)
        return np.array([x, y])

    def visitor_xy(self) -> np.ndarray:
        return self.visitor.position(self.data)

    def command_robot(self, waypoints: np.ndarray, speed: float,
                      gesture: GestureCommand | None) -> None:
        self._follower.set(waypoints, speed)
        self._gesture = gesture
        self._solved_at = None  # re-solve for the new target
        if gesture is None:
            self._pointing_arm = None
            self._arm_goal = {s: self.solver.rest_pose(s) for s in ("left", "right")}

    def command_visitor(self, target_xy: np.ndarray, speed: float) -> None:
        self._visitor_target = np.asarray(target_xy, float).copy()
        self._visitor_speed = float(speed)

    def _arm_for(self, target: np.ndarray) -> str:
        """The arm on the target's side; the current arm keeps pointing near the midline."""
        x, y, yaw = self.robot.base_pose(self.data)
        lateral = -math.sin(yaw) * (target[0] - x) + math.cos(yaw) * (target[1] - y)
        if self._pointing_arm is not None and abs(lateral) < SIDE_HYSTERESIS:
            return self._pointing_arm
        return "left" if lateral >= 0.0 else "right"

    def _update_gesture(self) -> None:
        if self._gesture is None:
            return
        x, y, yaw = self.robot.base_pose(self.data)
        if self._solved_at is not None:
            x0, y0, yaw0 = self._solved_at
            if math.hypot(x - x0, y - y0) < RESOLVE_MOVE and abs(wrap_angle(yaw - yaw0)) < \
                    RESOLVE_TURN:
                return
        target = self._gesture.target_xyz
        side = self._arm_for(target)
        q = self.data.qpos.copy()
        if side == self._pointing_arm:  # warm start from the pose being executed
            q[self.robot.arm_qpos_adr(side)] = self._arm_goal[side]
        g = self.solver.solve_pointing(q, target, side=side)
        other = "right" if side == "left" else "left"
        self._pointing_arm = side
        self._arm_goal = {side: g.q_arm, other: self.solver.rest_pose(other)}
        self._solved_at = (x, y, yaw)

    def _pointing_yaw(self, robot_xy: np.ndarray, visitor_xy: np.ndarray) -> float:
        """Face between the visitor and the gesture's target: the head can look at one while an
        arm points at the other (facing the visitor would put the target behind the robot)."""
        assert self._gesture is not None
        to_v = visitor_xy - robot_xy
        to_t = self._gesture.target_xyz[:2] - robot_xy
        u = to_v / max(float(np.linalg.norm(to_v)), 1e-9)
        w = to_t / max(float(np.linalg.norm(to_t)), 1e-9)
        mid = u + w
        if float(np.linalg.norm(mid)) < 1e-3:
            mid = np.array([-w[1], w[0]])
        return math.atan2(mid[1], mid[0])

    def advance(self) -> None:
        d, r = self.data, self.robot
        robot_xy, visitor_xy = self.robot_xy(), self.visitor_xy()
        v = self._follower.velocity(robot_xy, visitor_xy, self.control_dt)
        yaw = r.base_pose(d)[2]
        if self._gesture is not None:
            self._yaw_goal = self._pointing_yaw(robot_xy, visitor_xy)
        elif float(np.hypot(*v)) > 0.2:
            self._yaw_goal = math.atan2(v[1], v[0])
        wz = float(np.clip(YAW_GAIN * wrap_angle(self._yaw_goal - yaw), -YAW_RATE, YAW_RATE))
        r.set_base_velocity(d, float(v[0]), float(v[1]), wz)
        self._update_gesture()
        for side, goal in self._arm_goal.items():
            r.step_arm_toward(d, side, goal, JOINT_SPEED, self.control_dt)
        if self._gesture is not None:
            pan, tilt = self.solver.solve_gaze(d.qpos, self._gesture.look_at_xyz)
        else:
            pan, tilt = 0.0, 0.0
        r.step_head_toward(d, pan, tilt, JOINT_SPEED, self.control_dt)
        self.visitor.drive_to(d, self._visitor_target, max(self._visitor_speed, 0.3))
        for _ in range(self.substeps):
            mujoco.mj_step(self.model, d)
            self._count_contacts()

    def _count_contacts(self) -> None:
        """Count contact onsets (a new touch after none) per pair type."""
        d = self.data
        n = d.ncon
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        rob = self._robot_geom[g1] | self._robot_geom[g2]
        obs = (self._robot_geom[g1] & self._obstacle_geom[g2]) | (
            self._robot_geom[g2] & self._obstacle_geom[g1])
        hum = (self._robot_geom[g1] & self._visitor_geom[g2]) | (
            self._robot_geom[g2] & self._visitor_geom[g1])
        now = {"robot_obstacle": bool((rob & obs).any()), "robot_human": bool((rob & hum).any())}
        for k, touching in now.items():
            if touching and not self._touching[k]:
                self._contacts[k] += 1
            self._touching[k] = touching

    def collisions(self) -> dict[str, int] | None:
        return dict(self._contacts)

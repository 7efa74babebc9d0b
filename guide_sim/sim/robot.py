"""Handles over a scene MjModel / MjData for the control loop: the robot and the visitor.

Names are resolved once (``mujoco.mj_name2id``) at construction and the qpos / qvel / ctrl
addresses and the servos' ctrlranges cached, so the per-tick calls are plain indexing on
floats (no numpy call on a 3-vector: guide_sim.common.planar). The handles hold no state
besides the model's addresses: the same handle serves any MjData of that model.
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from guide_sim.common.planar import clip
from guide_sim.common.rotations import wrap_angle
from guide_sim.sim import names
from guide_sim.sim.motion import MinimumJerk
from guide_sim.sim.names import Side
from guide_sim.sim.params import (
    DEFAULT_BASE,
    DEFAULT_VISITOR_BODY,
    BaseParams,
    VisitorBodyParams,
)


def _id(model: mujoco.MjModel, obj: mujoco.mjtObj, name: str) -> int:
    i = mujoco.mj_name2id(model, obj, name)
    if i < 0:
        raise KeyError(f"{obj.name} {name!r} not in the model")
    return int(i)


def _jnt_qadr(model: mujoco.MjModel, name: str) -> tuple[int, int]:
    """(qpos address, dof address) of a 1-dof joint."""
    j = _id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
    return int(model.jnt_qposadr[j]), int(model.jnt_dofadr[j])


def _span(addresses: np.ndarray) -> slice | list[int]:
    """A slice over consecutive addresses (a view: cheaper to read than a gather), else the
    list."""
    a = [int(i) for i in addresses]
    if a == list(range(a[0], a[0] + len(a))):
        return slice(a[0], a[0] + len(a))
    return a


def _ranges(model: mujoco.MjModel, actuators: np.ndarray) -> list[tuple[float, float]]:
    """(lo, hi) of each actuator's ctrlrange, as floats."""
    return [(float(lo), float(hi)) for lo, hi in model.actuator_ctrlrange[actuators]]


class RobotHandle:
    """Base, head and arms of the guide robot in a scene model; ``base`` holds the base's
    controllers (its braking rate and heading controller, ``drive_to``'s)."""

    def __init__(self, model: mujoco.MjModel, base: BaseParams = DEFAULT_BASE) -> None:
        self.model = model
        self.base = base
        self._base_q = np.array([_jnt_qadr(model, n)[0] for n in names.BASE_JOINTS])
        self._base_v = np.array([_jnt_qadr(model, n)[1] for n in names.BASE_JOINTS])
        self._base_u = np.array([_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
                                 for n in names.BASE_ACTUATORS])
        self._head_q = np.array([_jnt_qadr(model, n)[0] for n in names.HEAD_JOINTS])
        self._head_u = np.array([_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
                                 for n in names.HEAD_ACTUATORS])
        self._arm_q = {s: np.array([_jnt_qadr(model, n)[0] for n in names.ARM_JOINTS[s]])
                       for s in names.SIDES}
        self._arm_v = {s: np.array([_jnt_qadr(model, n)[1] for n in names.ARM_JOINTS[s]])
                       for s in names.SIDES}
        self._arm_u = {s: np.array([_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
                                    for n in names.ARM_ACTUATORS[s]]) for s in names.SIDES}
        self._hand = {s: _id(model, mujoco.mjtObj.mjOBJ_SITE, names.HAND_SITE[s])
                      for s in names.SIDES}
        # the shoulder (first arm joint) and the elbow (fourth) of each arm, for perception
        self._shoulder_elbow = {s: np.array([_id(model, mujoco.mjtObj.mjOBJ_JOINT,
                                                 names.ARM_JOINTS[s][i]) for i in (0, 3)])
                                for s in names.SIDES}
        self.gaze_site = _id(model, mujoco.mjtObj.mjOBJ_SITE, names.GAZE_SITE)
        self.speaker_site = _id(model, mujoco.mjtObj.mjOBJ_SITE, names.SPEAKER_SITE)
        self.base_body = _id(model, mujoco.mjtObj.mjOBJ_BODY, names.BASE_BODY)
        self.max_speed = float(model.actuator_ctrlrange[self._base_u[0], 1])
        """Largest base speed command per axis [m/s] (the actuators' ctrlrange)."""
        self._base_q_span, self._base_v_span = _span(self._base_q), _span(self._base_v)
        self._base_xy_span = _span(self._base_q[:2])
        self._base_u_list = [int(u) for u in self._base_u]
        self._base_range = _ranges(model, self._base_u)
        self._base_q_ints = [int(i) for i in self._base_q]
        self._base_v_ints = [int(i) for i in self._base_v]

    # --- addresses, for callers that vectorise -------------------------------------------
    def arm_qpos_adr(self, side: Side) -> np.ndarray:
        """qpos addresses (6,) of an arm's joints, proximal to distal."""
        return self._arm_q[side]

    def arm_dof_adr(self, side: Side) -> np.ndarray:
        """dof addresses (6,) of an arm's joints."""
        return self._arm_v[side]

    def arm_actuator_ids(self, side: Side) -> np.ndarray:
        return self._arm_u[side]

    def hand_site_id(self, side: Side) -> int:
        return self._hand[side]

    @property
    def head_actuator_ids(self) -> np.ndarray:
        """Actuator ids (2,) of the head: pan, tilt."""
        return self._head_u

    @property
    def head_qpos_adr(self) -> np.ndarray:
        return self._head_q

    @property
    def base_qpos_adr(self) -> np.ndarray:
        return self._base_q

    # --- base ----------------------------------------------------------------------------
    def base_pose(self, data: mujoco.MjData) -> tuple[float, float, float]:
        """World (x [m], y [m], yaw [rad], wrapped) of the base."""
        x, y, yaw = data.qpos[self._base_q_span].tolist()
        return x, y, wrap_angle(yaw)

    def base_state(self, qpos: list[float], qvel: list[float]
                   ) -> tuple[float, float, float, float, float]:
        """(x, y, yaw wrapped, vx, vy) of the base from the state read as lists (one read of
        qpos and qvel per control period serves the robot and the visitor)."""
        (x, y, yaw), (vx, vy) = self._base_q_ints, self._base_v_ints[:2]
        return qpos[x], qpos[y], wrap_angle(qpos[yaw]), qvel[vx], qvel[vy]

    def base_xy(self, data: mujoco.MjData) -> np.ndarray:
        """World (x, y) [m] of the base."""
        return data.qpos[self._base_xy_span].copy()

    def base_velocity(self, data: mujoco.MjData) -> tuple[float, float, float]:
        """World (vx [m/s], vy [m/s], yaw rate [rad/s]) of the base."""
        vx, vy, wz = data.qvel[self._base_v_span].tolist()
        return vx, vy, wz

    def set_base_velocity(self, data: mujoco.MjData, vx_world: float, vy_world: float,
                          wz: float) -> None:
        """Command the base velocity servos (world frame); clipped to the ctrlrange."""
        ctrl, (ux, uy, uz), ((lx, hx), (ly, hy), (lz, hz)) = (data.ctrl, self._base_u_list,
                                                                self._base_range)
        ctrl[ux], ctrl[uy], ctrl[uz] = clip(vx_world, lx, hx), clip(vy_world, ly, hy), \
            clip(wz, lz, hz)

    def drive_to(self, data: mujoco.MjData, target_xy: tuple[float, float] | np.ndarray,
                 target_yaw: float | None = None, max_speed: float | None = None
                 ) -> tuple[float, float, float]:
        """One P-controller step towards a pose; sets and returns (vx, vy, wz) [world].

        Commanded speed = min(max_speed, approach_gain * distance, sqrt(2 * braking *
        distance)): proportional near the goal, and never faster than the base can stop in
        time; the heading follows the base's heading controller (``BaseParams``). ``target_yaw``
        None keeps the current heading. Call it every control step.
        """
        p = self.base
        vmax = self.max_speed if max_speed is None else min(max_speed, self.max_speed)
        x, y, yaw = self.base_pose(data)
        err = np.array([target_xy[0] - x, target_xy[1] - y])
        dist = float(np.hypot(*err))
        speed = min(vmax, p.approach_gain * dist, math.sqrt(2.0 * p.braking * dist))
        v = err / dist * speed if dist > 1e-9 else np.zeros(2)
        wz = 0.0
        if target_yaw is not None:
            wz = heading_rate(p, target_yaw - yaw)
        self.set_base_velocity(data, float(v[0]), float(v[1]), wz)
        return float(v[0]), float(v[1]), wz

    # --- head ----------------------------------------------------------------------------
    def set_head(self, data: mujoco.MjData, pan: float, tilt: float) -> None:
        """Head position targets [rad] (clipped to the joint ranges)."""
        lo = self.model.actuator_ctrlrange[self._head_u, 0]
        hi = self.model.actuator_ctrlrange[self._head_u, 1]
        data.ctrl[self._head_u] = np.clip([pan, tilt], lo, hi)

    # --- arms ----------------------------------------------------------------------------
    def set_arm(self, data: mujoco.MjData, side: Side, q6: np.ndarray) -> None:
        """Arm joint position targets (6,) [rad], proximal to distal (clipped to ranges)."""
        u = self._arm_u[side]
        lo = self.model.actuator_ctrlrange[u, 0]
        hi = self.model.actuator_ctrlrange[u, 1]
        data.ctrl[u] = np.clip(np.asarray(q6, dtype=float), lo, hi)

    def arm_motion(self, data: mujoco.MjData, side: Side) -> MinimumJerk:
        """Minimum-jerk servo targets of an arm, at rest at its current targets; gestures are
        human-paced profiles rather than servo steps (a servo handed a far target at once
        would swing the arm at >10 rad/s and push the base)."""
        u = self._arm_u[side]
        return MinimumJerk(data.ctrl[u], float(data.time), *self.model.actuator_ctrlrange[u].T)

    def head_motion(self, data: mujoco.MjData) -> MinimumJerk:
        """Minimum-jerk servo targets (pan, tilt) of the head, at rest at its current targets."""
        u = self._head_u
        return MinimumJerk(data.ctrl[u], float(data.time), *self.model.actuator_ctrlrange[u].T)

    def arm_qpos(self, data: mujoco.MjData, side: Side) -> np.ndarray:
        """Arm joint angles (6,) [rad]."""
        return data.qpos[self._arm_q[side]].copy()

    def arm_qvel(self, data: mujoco.MjData, side: Side) -> np.ndarray:
        return data.qvel[self._arm_v[side]].copy()

    def hand_axis(self, data: mujoco.MjData, side: Side) -> tuple[np.ndarray, np.ndarray]:
        """(fingertip position (3,), unit pointing axis (3,)) in the world.

        The axis is the hand site's +x; needs kinematics up to date (after mj_step or
        mj_kinematics).
        """
        i = self._hand[side]
        return data.site_xpos[i].copy(), data.site_xmat[i].reshape(3, 3)[:, 0].copy()

    def speaker_position(self, data: mujoco.MjData) -> np.ndarray:
        return data.site_xpos[self.speaker_site].copy()

    def shoulder_elbow(self, data: mujoco.MjData, side: Side) -> np.ndarray:
        """World positions (2, 3) [m] of the arm's shoulder and elbow joints (their anchors;
        kinematics as after mj_step)."""
        return data.xanchor[self._shoulder_elbow[side]].copy()

    def shoulder_elbow_joints(self, side: Side) -> np.ndarray:
        """Joint ids (2,) of the arm's shoulder and elbow (:meth:`shoulder_elbow` reads their
        anchors)."""
        return self._shoulder_elbow[side]

    def gaze(self, data: mujoco.MjData) -> tuple[np.ndarray, np.ndarray]:
        """(eyes (3,) [m], unit gaze direction (3,)): the gaze site and its +x axis."""
        i = self.gaze_site
        return data.site_xpos[i].copy(), data.site_xmat[i].reshape(3, 3)[:, 0].copy()


def heading_rate(base: BaseParams, error: float) -> float:
    """The base's heading controller: yaw rate [rad/s] for a heading error [rad] (wrapped),
    ``yaw_gain`` times the error within +-``yaw_rate``."""
    return float(clip(base.yaw_gain * wrap_angle(error), -base.yaw_rate, base.yaw_rate))


class VisitorHandle:
    """The visitor's body: planar position and velocity servos.

    ``set_velocity`` also turns the body to face its direction of walking, as people do
    (``body``: its turning gain, rate and speed).
    """

    def __init__(self, model: mujoco.MjModel,
                 body: VisitorBodyParams = DEFAULT_VISITOR_BODY) -> None:
        self.model = model
        self.body_params = body
        self._q = np.array([_jnt_qadr(model, n)[0] for n in names.VISITOR_JOINTS])
        self._v = np.array([_jnt_qadr(model, n)[1] for n in names.VISITOR_JOINTS])
        self._u = np.array([_id(model, mujoco.mjtObj.mjOBJ_ACTUATOR, n)
                            for n in names.VISITOR_ACTUATORS])
        self.body = _id(model, mujoco.mjtObj.mjOBJ_BODY, names.VISITOR_BODY)
        self.max_speed = float(model.actuator_ctrlrange[self._u[0], 1])
        """Largest speed command per axis [m/s]."""
        self._xy_span = _span(self._q[:2])
        self._yaw_adr = int(self._q[2])
        self._u_list = [int(u) for u in self._u]
        self._range = _ranges(model, self._u)
        self._q_ints = [int(i) for i in self._q]
        self._v_ints = [int(i) for i in self._v]

    def position(self, data: mujoco.MjData) -> np.ndarray:
        """World (x, y) [m]."""
        return data.qpos[self._xy_span].copy()

    def position_xy(self, data: mujoco.MjData) -> tuple[float, float]:
        """World (x, y) [m] as floats."""
        x, y = data.qpos[self._xy_span].tolist()
        return x, y

    def heading(self, data: mujoco.MjData) -> float:
        return wrap_angle(float(data.qpos[self._yaw_adr]))

    def velocity_xy(self, data: mujoco.MjData) -> tuple[float, float]:
        """World (vx, vy) [m/s] as floats."""
        vx, vy = data.qvel[self._v[:2]].tolist()
        return vx, vy

    def body_radius(self, model: mujoco.MjModel, data: mujoco.MjData) -> float:
        """Planar extent [m] of the body's collision geoms about its vertical axis at ``data``'s
        pose (spheres and capsules: centre offset plus radius; 0.24 m for models/human.xml)."""
        x, y = self.position_xy(data)
        extent = 0.0
        for g in range(model.ngeom):
            if model.geom_bodyid[g] != self.body or not (model.geom_contype[g]
                                                         or model.geom_conaffinity[g]):
                continue
            gx, gy = data.geom_xpos[g, :2].tolist()
            extent = max(extent, math.hypot(gx - x, gy - y) + float(model.geom_size[g, 0]))
        return extent

    def servo_lag(self, model: mujoco.MjModel) -> float:
        """Time constant [s] of the body's planar velocity servos: its mass over their kv."""
        kv = float(model.actuator_gainprm[self._u_list[0], 0])
        return float(model.body_subtreemass[self.body]) / kv

    def state(self, qpos: list[float], qvel: list[float]
              ) -> tuple[float, float, float, float, float]:
        """(x, y, yaw as simulated, vx, vy) of the body from the state read as lists."""
        (x, y), yaw, (vx, vy) = self._q_ints[:2], self._yaw_adr, self._v_ints[:2]
        return qpos[x], qpos[y], qpos[yaw], qvel[vx], qvel[vy]

    def set_velocity(self, data: mujoco.MjData, vx: float, vy: float,
                     yaw: float | None = None) -> None:
        """Walk with world velocity (vx, vy) [m/s]; turn towards the walking direction (from
        the body's heading ``yaw`` [rad] as simulated, read from ``data`` when None)."""
        b = self.body_params
        wz = 0.0
        if math.hypot(vx, vy) > b.turn_speed:
            heading = float(data.qpos[self._yaw_adr]) if yaw is None else yaw
            err = wrap_angle(math.atan2(vy, vx) - wrap_angle(heading))
            wz = clip(b.turn_gain * err, -b.turn_rate, b.turn_rate)
        ctrl, (ux, uy, uz), ((lx, hx), (ly, hy), (lz, hz)) = data.ctrl, self._u_list, self._range
        ctrl[ux], ctrl[uy], ctrl[uz] = clip(vx, lx, hx), clip(vy, ly, hy), clip(wz, lz, hz)

"""The MuJoCo plant: the closed loop's robot and visitor as simulated bodies.

Physics runs at the model's timestep; ``advance`` is one control period (~50 Hz). The base
follows its waypoints with the velocity servos (yielding to the visitor) and turns to the
commanded heading (or its direction of travel); an arm motion (guide_sim.sim.arm.arm_motion:
pointing is solved by mink IK when commanded) is executed by the arm's position servos, the
head's gaze in closed form, both with servo targets on minimum-jerk profiles
(guide_sim.sim.motion), commanded every physics step: a new gesture (an arm starting a
motion, lowered to rest, or the head turning between straight ahead and a look-at point)
takes GestureParams.gesture_duration; a re-solve of the arm or the gaze (the base moves)
corrects the motion under way at GestureParams.reaim_speed; the visitor's body is
driven to its target by its own velocity servos. Contacts are counted as onsets per kind, the
robot's self-contacts as the pairs of bodies that touched (guide_sim.sim.plants.contacts). Every
control period the simulation's validity is checked (guide_sim.sim.plants.stability): a MuJoCo
warning, a reset or a non-finite state raises PhysicsDivergedError.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import mujoco
import numpy as np

from guide_sim.common.planar import hypot
from guide_sim.perception.bodies import PosedArm, PosedBodies
from guide_sim.scene import Scene
from guide_sim.sim import names
from guide_sim.sim.arm.arm_motion import ArmMotion, GesturingArm
from guide_sim.sim.arm.gestures import GestureSolver
from guide_sim.sim.motion import MinimumJerk
from guide_sim.sim.names import SIDES, Side
from guide_sim.sim.params import (
    CONTROL_DT,
    DEFAULT_BASE,
    DEFAULT_GESTURE,
    DEFAULT_PARAMS,
    DEFAULT_SEPARATION,
    DEFAULT_VISITOR_BODY,
    BaseParams,
    GestureParams,
    SeparationParams,
    VisitorBodyParams,
    WorldParams,
)
from guide_sim.sim.plants.arm_hold import ArmHold
from guide_sim.sim.plants.base_guard import BaseGuard
from guide_sim.sim.plants.contacts import ContactCounter
from guide_sim.sim.plants.plant import PathFollower
from guide_sim.sim.plants.separation import NO_ARMS, SeparationMonitor, raised_arms
from guide_sim.sim.plants.stability import StabilityMonitor
from guide_sim.sim.plants.visitor_tracking import VisitorTracker
from guide_sim.sim.robot import RobotHandle, VisitorHandle, heading_rate
from guide_sim.sim.robot_checks import unstable_servos
from guide_sim.sim.world import build_model, make_data, reset_home

__all__ = ["CONTROL_DT", "MujocoPlant", "StepHook"]

def _read_only(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


StepHook = Callable[[], bool]
"""Called after a physics step of :meth:`MujocoPlant.advance`; True ends the period there."""


class MujocoPlant(GesturingArm):
    """Robot and visitor bodies in a MuJoCo model of the scene (built with ``world.hall``: a
    trial passes its scene with that geometry applied, ``Scene.with_hall``), and
    ``bystanders`` mocap bodies placed every control period (:meth:`place_bystanders`)."""

    def __init__(self, scene: Scene, *, control_dt: float = CONTROL_DT,
                 world: WorldParams = DEFAULT_PARAMS,
                 gesture: GestureParams = DEFAULT_GESTURE,
                 base: BaseParams = DEFAULT_BASE,
                 visitor_body: VisitorBodyParams = DEFAULT_VISITOR_BODY,
                 separation: SeparationParams = DEFAULT_SEPARATION,
                 bystanders: int = 0) -> None:
        self.scene = scene = scene.with_hall(world.hall)
        self.model = build_model(scene, world, bystanders=bystanders)
        self.data = make_data(model := self.model)
        self._qpos, self._qvel = self.data.qpos, self.data.qvel
        """Views of the state (MjData never moves its buffers: cheaper than the attributes)."""
        self._timestep = float(model.opt.timestep)
        self.substeps = max(1, round(control_dt / model.opt.timestep))
        self.control_dt = self.substeps * model.opt.timestep
        self.base, self.visitor_body = base, visitor_body
        self.robot = RobotHandle(model, base)
        self.visitor = VisitorHandle(model, visitor_body)
        self.solver = GestureSolver(model, gesture)
        robot = self.robot
        self._posed_sites = np.array([robot.gaze_site, robot.speaker_site,
                                      *(robot.hand_site_id(side) for side in SIDES)])
        """Sites posed_bodies reads: the gaze, the speaker, each arm's hand (SIDES order)."""
        self._posed_anchors = np.concatenate([robot.shoulder_elbow_joints(side)
                                              for side in SIDES])
        """Joints posed_bodies reads: each arm's shoulder and elbow (SIDES order)."""
        self.n_bystanders = bystanders
        ids = [int(model.body_mocapid[model.body(names.bystander(i)).id])
               for i in range(bystanders)]
        # bystanders' mocap bodies come last, in order: a view of mocap_pos, cheap to move
        lo = ids[0] if ids else 0
        assert ids == list(range(lo, lo + bystanders)), ids
        self._mocap = slice(lo, lo + bystanders)
        self.reset(home=False)
        unstable = unstable_servos(model, self.data)
        more = len(unstable) - 1
        self.unusable: str | None = (f"{unstable[0]}" + (f" (and {more} more servos)" if more
                                                          else "")) if unstable else None
        """Why no trial can run on this robot: a servo unstable at the physics step chatters
        or diverges (guide_sim.sim.robot_checks.unstable_servos), None for a usable robot."""
        base_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, names.BASE_COLLISION)
        vx_id = model.actuator(names.BASE_VX).id
        kv = float(model.actuator_gainprm[vx_id, 0])
        mass = float(model.body_subtreemass[self.robot.base_body])
        self._guard = BaseGuard(scene, float(model.geom_size[base_geom, 0]), lag=mass / kv,
                                params=base)
        force = float(np.min(np.abs(model.actuator_forcerange[vx_id]))) if \
            model.actuator_forcelimited[vx_id] else math.inf
        layout = scene.layout
        self._robot_radius = layout.robot_radius
        self.separation = SeparationMonitor(
            separation, braking=min(base.braking, force / mass),
            reaction=self.control_dt + self._guard.lag,
            radii=layout.robot_radius + layout.human_radius, person_radius=layout.human_radius,
            top_speed=self.robot.max_speed)
        """The speed and separation monitor between the commands and the base's servos
        (braking at most the servos' force limit over the robot's mass)."""
        self._max_speed = self.robot.max_speed
        self._people = np.zeros((1 + bystanders, 4))
        """Rows x, y, vx, vy of the visitor and each bystander, for the monitor."""
        self._yield_reach = (float(model.geom_size[base_geom, 0]) + self.visitor.body_radius(
            model, self.data) + visitor_body.yield_margin)
        """Base centre to visitor centre [m] the visitor's body keeps (guide_sim.sim.
        visitor_tracking.yield_to)."""
        self._visitor_lag = self.visitor.servo_lag(model)
        self._arm_hold = ArmHold(model, self.robot, need=self.separation.gap_arm,
                                 lookahead=self.separation.reaction, reach=self._arm_reach(),
                                 tolerance=separation.robot_uncertainty)
        """The arms' protective stop (guide_sim.sim.plants.arm_hold)."""

    def reset(self, *, home: bool = True) -> None:
        """Back to the start: the data at the ``home`` keyframe (``home`` False: as it is,
        freshly made), arms and head at rest, no commands, no contacts counted."""
        if home:
            reset_home(self.model, self.data)
        self._follower = PathFollower(self.base)
        self._arm_motion = {s: self.robot.arm_motion(self.data, s) for s in SIDES}
        self._head_motion = self.robot.head_motion(self.data)
        self._gesture: ArmMotion | None = None
        self._gesture_side: Side | None = None
        self._heading: float | None = None
        self._look_at: np.ndarray | None = None
        self.tracker = VisitorTracker(self.visitor.position(self.data),
                                      self.visitor_body.tracking_gain, self.control_dt)
        self._yaw_goal = self.robot.base_pose(self.data)[2]
        self._contacts = ContactCounter(self.model, self.n_bystanders)
        monitor = getattr(self, "separation", None)  # built after the first reset
        if monitor is not None:
            monitor.reset()
        n = self.n_bystanders
        self._bystander_xy = [(0.0, 0.0)] * n
        self._bystander_v = [(0.0, 0.0)] * n
        self._stability = StabilityMonitor(self.data)
        self._posed: PosedBodies | None = None
        self._robot_xy: np.ndarray | None = None
        self._visitor_xy: np.ndarray | None = None

    @property
    def sim_time(self) -> float:
        return float(self.data.time)

    def arm_servo(self, side: Side) -> MinimumJerk:
        """The minimum-jerk profile ``side``'s arm servos follow
        (guide_sim.sim.arm.arm_motion.Arm)."""
        return self._arm_motion[side]

    def arm_qpos_adr(self, side: Side) -> np.ndarray:
        return self.robot.arm_qpos_adr(side)

    def arm_goal(self, side: Side) -> np.ndarray:
        """The joint targets (6,) [rad] the arm's motion is heading to."""
        return self._arm_motion[side].goal

    def arm_arrived(self, side: Side) -> bool:
        """True once the arm's servo targets have reached its goal (the profile's end)."""
        return self._arm_motion[side].arrived(self.sim_time)

    # --- state -------------------------------------------------------------------------------
    def robot_pose(self) -> tuple[float, float, float]:
        return self.robot.base_pose(self.data)

    def robot_xy(self) -> np.ndarray:
        """World (x, y) [m] of the base: read once per state, the same read-only array until
        the state changes (several callers ask every control period)."""
        if self._robot_xy is None:
            self._robot_xy = _read_only(self.robot.base_xy(self.data))
        return self._robot_xy

    def visitor_xy(self) -> np.ndarray:
        """World (x, y) [m] of the visitor's body, as :meth:`robot_xy`."""
        if self._visitor_xy is None:
            self._visitor_xy = _read_only(self.visitor.position(self.data))
        return self._visitor_xy

    def _state_changed(self) -> None:
        """Forget what was read of the state (the physics steps or a reset changed it)."""
        self._posed = self._robot_xy = self._visitor_xy = None

    def posed_bodies(self) -> PosedBodies:
        """The bodies as simulated now, for perception (kinematics as after mj_step): read
        once per state (the plant's state changes only in ``advance``, ``reset`` and a
        bystander's first placement), the same object until then."""
        if self._posed is None:
            self._posed = self._read_bodies()
        return self._posed

    def _read_bodies(self) -> PosedBodies:
        d, r = self.data, self.robot
        x, y, yaw = r.base_pose(d)
        sites = d.site_xpos[self._posed_sites]
        axes = np.ascontiguousarray(d.site_xmat[self._posed_sites][:, 0::3])  # +x axes
        anchors = d.xanchor[self._posed_anchors]
        arms = tuple(PosedArm(side, anchors[2 * i], anchors[2 * i + 1], sites[2 + i], axes[2 + i])
                     for i, side in enumerate(SIDES))
        return PosedBodies(self.sim_time, np.array([x, y]), yaw, sites[0], axes[0], sites[1],
                           arms, self.visitor_xy(), bystanders_xy=self.bystanders_xy())

    # --- bystanders ----------------------------------------------------------------------------
    def place_bystanders(self, xy: np.ndarray, velocity: np.ndarray) -> None:
        """Where the bystanders are at the end of the next control period (n, 2) [m] and how
        fast they walk (n, 2) [m/s]: their bodies slide there over the period's physics
        steps."""
        self._bystander_xy = np.asarray(xy, float).reshape(-1, 2).tolist()
        self._bystander_v = np.asarray(velocity, float).reshape(-1, 2).tolist()
        pos = self.data.mocap_pos[self._mocap]
        for i in range(self.n_bystanders):
            if pos[i, 2] < -1.0:  # parked below the floor: its first placement, at once
                pos[i] = (*self._bystander_xy[i], 0.0)
                self._state_changed()

    def bystanders_xy(self) -> np.ndarray:
        """(n, 2) the bystanders' body centres [m]."""
        if not self.n_bystanders:
            return np.zeros((0, 2))
        return self.data.mocap_pos[self._mocap, :2].copy()

    def bystander_contacts(self) -> np.ndarray:
        """(n,) robot contact onsets with each bystander so far."""
        return self._contacts.bystander_onsets()

    # --- commands ------------------------------------------------------------------------------
    def drive(self, waypoints: np.ndarray, speed: float) -> None:
        self._follower.set(waypoints, speed)

    def face(self, yaw: float | None) -> None:
        self._heading = yaw

    def gesture(self, side: Side, motion: ArmMotion, base_yaw: float | None = None) -> None:
        """Start ``motion`` on ``side``'s arm from the configuration now (the base turned to
        ``base_yaw`` if given, where it is heading); the motion the same arm executes is
        handed to it, to continue or replace."""
        q = self.data.qpos.copy()
        if base_yaw is not None:
            q[self.robot.base_qpos_adr[2]] = base_yaw
        previous = self._gesture if side == self._gesture_side else None
        self._gesture = motion.start(self, side, q, previous)
        self._gesture_side = side

    def rest_arms(self) -> None:
        self._gesture = None
        self._gesture_side = None
        for s in SIDES:
            self.rest_arm(s)

    def rest_arm(self, side: Side) -> None:
        """Lower an arm to rest as a gesture of its own (nothing if it is on its way)."""
        self._arm_motion[side].move(self.solver.rest_pose(side), self.sim_time,
                                    self.solver.params.gesture_duration)

    def look_at(self, target_xyz: np.ndarray | None) -> None:
        """Look at a point (None: straight ahead); a change between the two turns the head
        as a gesture, a new point re-aims it."""
        new = None if target_xyz is None else np.asarray(target_xyz, float)
        if (new is None) != (self._look_at is None):
            self._head_motion.move(self._gaze_goal(new), self.sim_time,
                                   self.solver.params.gesture_duration)
        self._look_at = new

    def _gaze_goal(self, target_xyz: np.ndarray | None) -> np.ndarray:
        if target_xyz is None:
            return np.zeros(2)
        return np.array(self.solver.gaze_angles(self.data, target_xyz))

    def command_visitor(self, target_xy: np.ndarray, duration: float) -> None:
        self.tracker.command(self.sim_time, self.visitor_xy(), target_xy, duration)

    def visitor_tracking_errors(self) -> np.ndarray:
        """Distance [m] between each commanded visitor target and the body when it was due."""
        return np.array(self.tracker.errors)

    # --- one control period --------------------------------------------------------------------
    def advance(self, after_step: StepHook | None = None) -> bool:
        """One control period; ``after_step``, if given, is called after every physics step and
        ends the period there when it returns True (a caller that measures step by step stops
        at the step it waited for). Returns whether it did.

        The period's commands are computed once, on plain floats (guide_sim.common.planar:
        numpy's results bit for bit); only the servo targets of moving arms or the head change
        from one physics step to the next."""
        d, r = self.data, self.robot
        qpos, qvel = self._qpos.tolist(), self._qvel.tolist()
        rx, ry, yaw, vx_now, vy_now = r.base_state(qpos, qvel)
        hx, hy, h_yaw, wx_now, wy_now = self.visitor.state(qpos, qvel)
        vx, vy = self._follower.velocity_xy(rx, ry, self.control_dt)
        top = self._max_speed  # the servos clip their command to it: clip it first
        vx, vy = min(max(vx, -top), top), min(max(vy, -top), top)
        people = self._people
        people[0] = hx, hy, wx_now, wy_now
        if self.n_bystanders:
            people[1:, :2] = d.mocap_pos[self._mocap, :2]
            people[1:, 2:] = self._bystander_v
        monitor = self.separation
        arms_out = self._arms_out()
        arms = raised_arms(self.posed_bodies(), self._robot_radius) if arms_out else NO_ARMS
        vx, vy = monitor.limit(float(d.time), rx, ry, vx, vy, vx_now, vy_now, people, arms)
        vx, vy = self._guard.filter_xy(rx, ry, vx, vy, vx_now, vy_now)
        vx, vy = monitor.enforce(rx, ry, vx, vy, vx_now, vy_now, people, arms,
                                 self._guard.limits)
        if self._heading is not None:
            self._yaw_goal = self._heading
        elif hypot(vx, vy) > self.base.travel_heading_speed:
            self._yaw_goal = math.atan2(vy, vx)
        yaw_rate = heading_rate(self.base, self._yaw_goal - yaw)
        self._aim_head()
        if self._gesture is not None:
            self._gesture.tick(self, self._gesture_side)
        held = None
        if arms_out and self._arm_hold.near(rx, ry, people):  # the arms' protective stop
            held, yaw_rate = self._arm_hold.decide(
                d, self._arm_motion, self._gesture_side, yaw_rate, self._yaw_goal - yaw,
                people, self.control_dt)
        r.set_base_velocity(d, vx, vy, yaw_rate)
        self.visitor.set_velocity(d, *self.tracker.yielding_velocity_xy(
            float(d.time), hx, hy, wx_now, wy_now, rx, ry, self._yield_reach,
            self._visitor_lag, self.visitor_body.yield_braking), yaw=h_yaw)
        servo = self._servo_commands(held)
        model, step, contacts = self.model, mujoco.mj_step, self._contacts
        stopped = False
        self._state_changed()
        glide = self._bystander_glide() if self.n_bystanders else None
        moving = d.mocap_pos[self._mocap, :2]
        for k in range(self.substeps):
            for u, commands in servo:
                d.ctrl[u] = commands[k]
            if glide is not None:
                moving[:] += glide
            step(model, d)
            if d.ncon or contacts.touching_any:
                contacts.count(d)
            if after_step is not None and after_step():
                stopped = True
                break
        self._stability.check(d)  # raises PhysicsDivergedError
        return stopped

    def _arm_reach(self) -> float:
        """Base centre to fingertip [m] of the farther arm stretched out (its segments as
        posed at rest)."""
        bodies = self.posed_bodies()
        return max(float(np.linalg.norm(a.shoulder_xyz[:2] - bodies.robot_xy)
                         + np.linalg.norm(a.elbow_xyz - a.shoulder_xyz)
                         + np.linalg.norm(a.fingertip_xyz - a.elbow_xyz)) for a in bodies.arms)

    def _arms_out(self) -> bool:
        """Whether an arm gestures or is still on its way (then the monitor keeps people off
        its segments too)."""
        t = float(self.data.time)
        return self._gesture is not None or not all(
            motion.arrived(t) for motion in self._arm_motion.values())

    def _bystander_glide(self) -> np.ndarray | None:
        """(n, 2) the bystanders' step per physics step of the period: from where they are to
        where they were placed, in equal steps (None: they all stand)."""
        now = self.data.mocap_pos[self._mocap, :2]
        step = (np.array(self._bystander_xy, float) - now) / self.substeps
        return step if step.any() else None

    def _aim_head(self) -> None:
        """Re-aim the head when the gaze goal moved by more than the deadband on an axis."""
        g = (0.0, 0.0) if self._look_at is None else \
            self.solver.gaze_angles(self.data, self._look_at)
        goal = self._head_motion.goal_values()
        e0, e1 = abs(g[0] - goal[0]), abs(g[1] - goal[1])
        band = self.solver.params.gaze_deadband
        if (e0 > band or e1 > band) and e0 == e0 and e1 == e1:  # as np.max: NaN is no move
            self._head_motion.reaim(np.array(g, dtype=float), self.data.time,
                                    self.solver.params.reaim_speed)

    def _servo_commands(self, held: dict[Side, np.ndarray] | None = None
                        ) -> list[tuple[np.ndarray, np.ndarray]]:
        """(actuator ids, targets (substeps, n)) of the arms and head in motion, for the end of
        each physics step of the next control period: set every step, as held over a 20 ms
        control period the steps of the targets would jerk the hand by orders of magnitude
        more than the profile itself. The profiles keep the targets inside the ctrlrange. An
        arm in ``held`` keeps its command the whole period."""
        dt = self._timestep
        t1 = self.data.time + dt
        moving = [(self.robot.arm_actuator_ids(side), motion)
                  for side, motion in self._arm_motion.items() if motion.moving(t1, dt)
                  and not (held and side in held)]
        if self._head_motion.moving(t1, dt):
            moving.append((self.robot.head_actuator_ids, self._head_motion))
        out = [] if held is None else [
            (self.robot.arm_actuator_ids(side), np.broadcast_to(q, (self.substeps, len(q))))
            for side, q in held.items()]
        if not moving:
            return out
        times = self.data.time + dt * np.arange(1, self.substeps + 1)
        return out + [(u, motion.commands(times)) for u, motion in moving]

    def collisions(self) -> dict[str, int] | None:
        """Contact onsets by kind; ``robot_bystander`` only in a hall with bystanders."""
        return self._contacts.collisions()

    def self_contacts(self) -> list[tuple[str, str]]:
        """Pairs of robot bodies (sorted names) that touched each other since the reset: the
        arm's swing must not hit the robot's own body (not counted as collisions)."""
        return self._contacts.self_contacts()

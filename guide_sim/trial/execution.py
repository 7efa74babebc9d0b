"""How a guide's Command becomes plant commands: one executor per execution kind.

A behavior names its kind; each kind's declaration (planner.behaviors.KINDS) names its
executor by entry point (beckoning's, ``drive-then-beckon``, in guide_sim.trial.beckoning), and
guide_sim.trial.kinds runs a trial's commands, each with the executor of its behavior's kind.
A new way of moving is a new executor class and its kind's declaration; nothing else branches
on kinds but the visitors' reactions (guide_sim.visitors.reactions, the set the kind names).

``drive`` (leading): drives to the commanded position at the behavior's speed, facing the
direction of travel, arms at rest, silent. ``drive-then-gesture`` (pointing): drives to its
spot, no further than the behavior's speed allows in one decision period, at
``gesture_drive_speed``, then stops; it keeps its heading unless the gesture's target lies
outside the arm's reach of it, and then turns the least that brings it there
(:func:`pointing_facing`: a base that swings round while the arm points spoils the gesture),
points with the arm on the target's side (hysteresis across the midline), the gesture
starting with the step and re-solved as the base moves, looks at the visitor (as far as the
head turns) and says the command's utterance (``execution.arm_gestures`` false: the same,
arms at rest). A gesture needs room for the arm (the behavior's clearance, 1 m for pointing,
against walls, obstacles and the board panels standing out of the walls at arm height): where
the step's drive or the point where the base would stop lacks it, the robot speaks and looks
but keeps its arms down; when the base drifts out of room mid-step (momentum from the previous
step, yielding to the visitor) the arm comes down until it is back in room. In a hall with
bystanders the arm's way is also clear of people: while the arm, stretched from its shoulder
towards the aim, would pass within ``separation.arm_margin`` of the visitor's or a
bystander's body (:meth:`ExecutionContext.arm_clear_of_people`), the gesture does not start,
or the arm comes down, so it never swings into one; the step is still the pointing step the
guide chose.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import TYPE_CHECKING, Protocol

import numpy as np

from guide_sim.common.rotations import wrap_angle
from guide_sim.config.trial_config import ExecutionParams, TrialConfig
from guide_sim.scene import Scene
from guide_sim.scene.room import Room
from guide_sim.sim.arm.arm_motion import executing
from guide_sim.sim.arm.point_at import PointAt
from guide_sim.sim.arm.side import target_side
from guide_sim.sim.params import SeparationParams
from guide_sim.sim.plants.plant import Plant, stop_point
from guide_sim.sim.plants.separation import arm_clear, segments_clear
from planner.cost import GuidingMap
from planner.guide import Command
from planner.paths import resample, truncate

if TYPE_CHECKING:  # a Literal, for annotations only: names.py loads MuJoCo
    from guide_sim.sim.names import Side

ROOM_SPACING = 0.1
"""The arm's room is checked every this many metres along a step's drive [m]."""
@dataclass(frozen=True)
class Gesture:
    """Point at ``target_xyz`` and look at ``look_at_xyz`` [m] (world)."""

    target_xyz: np.ndarray
    look_at_xyz: np.ndarray


def pointing_facing(yaw: float, spot_xy: np.ndarray, target_xy: np.ndarray,
                    reach: float) -> float:
    """The heading [rad] closest to ``yaw`` from which, at ``spot_xy``, the target lies within
    ``reach`` of it (the arm's reachable cone): ``yaw`` itself, no turn, whenever it does."""
    d = np.asarray(target_xy, float) - np.asarray(spot_xy, float)
    off = wrap_angle(math.atan2(d[1], d[0]) - yaw)
    if abs(off) <= reach:
        return wrap_angle(yaw)
    return wrap_angle(yaw + off - math.copysign(reach, off))


@dataclass(frozen=True)
class Execution:
    """What the robot does in a decision period (the executor's account; the visitors
    perceive the bodies, guide_sim.perception).

    Attributes:
        utterance: What it says (None: silence).
        aim_xyz: (3,) the point its gesture is meant for [m] (None: no gesture target); the
            arm may not execute it (no room for the arm).
        gesturing: Whether its kind gestures (a sentence repeated while a gesture continues
            is not said again).
        arm: Whether an arm is commanded to point this period.
    """

    utterance: str | None = None
    aim_xyz: np.ndarray | None = None
    gesturing: bool = False
    arm: bool = False


def passes_clear(start_xy: np.ndarray, path: np.ndarray, people: np.ndarray,
                 keep: float) -> bool:
    """Whether the base going from ``start_xy`` along ``path`` (n, 2) keeps at least ``keep``
    [m] from every person of ``people`` (n, 2), or no less than it is from them now."""
    pts = np.vstack([np.asarray(start_xy, float)[None], path])
    now = np.hypot(people[:, 0] - pts[0, 0], people[:, 1] - pts[0, 1])
    legs = np.ascontiguousarray(np.hstack([pts[:-1], pts[1:]]))
    return bool(segments_clear(np.ascontiguousarray(people, float), legs,
                               np.minimum(keep, now - 1e-6), 0.0))


def round_people(guiding: GuidingMap, start_xy: np.ndarray, target_xy: np.ndarray,
                 people: np.ndarray, keep: float) -> np.ndarray | None:
    """The robot's path (n, 2) from ``start_xy`` to ``target_xy`` over the free cells at
    least ``keep`` [m] from every person of ``people`` (n, 2) (the separation monitor's
    protective distance: a base that drives at a person stops there), None where there is
    none (the target itself too near a person, or the way closed)."""
    layout = guiding.layout
    centers = layout.flat_centers()
    near = np.zeros(len(centers), bool)
    for p in people:
        near |= np.linalg.norm(centers - p, axis=1) < keep
    passable = layout.free_robot & ~near.reshape(layout.free_robot.shape)
    if not layout.lookup(passable, np.asarray(target_xy, float)):
        return None
    return guiding.robot_path_within(start_xy, target_xy, passable)


class ExecutionContext:
    """What every executor of a trial shares: the layout, the target path's map, the
    destination board's panel, the arm's room, the base's measured velocity."""

    def __init__(self, scene: Scene, config: TrialConfig) -> None:
        self.scene = scene
        self.layout = scene.layout
        self.params: ExecutionParams = config.execution
        self.config = config
        self.separation: SeparationParams = config.separation
        self.arm_lead_time = config.gesture.gesture_duration + config.execution.control_dt
        """How long an arm takes to come down once it stops [s] (a person's approach over it
        is kept from the arm, as S_h is from the base)."""
        self._people: tuple[np.ndarray, np.ndarray] | None = None
        self.period = config.decision_period
        self.braking = config.base.braking
        self.guiding = GuidingMap.of(scene.layout, config.cost)
        self.destination_xy = np.asarray(scene.destination.view_point, float)
        self.board_xyz = scene.panel_center(scene.task.destination)
        self._last_xy: np.ndarray | None = None
        self._previous_xy: np.ndarray | None = None
        self._dt = 0.0

    @cached_property
    def arm_room(self) -> Room:
        """Where an arm swung out from the base touches nothing: the exact distance from the
        base centre to walls, obstacles and board panels is at least the behavior's
        clearance."""
        return Room(self.scene)

    def track(self, plant: Plant) -> None:
        """Note the base's position (before every control period): :attr:`velocity` is
        taken from the last two, when it is read."""
        self._previous_xy, self._last_xy = self._last_xy, plant.robot_xy()
        self._dt = plant.control_dt
        now = self.people_xy(plant)
        self._people = (now, now if self._people is None or self._people[0].shape != now.shape
                        else self._people[0])

    @property
    def velocity(self) -> np.ndarray:
        """The base's velocity over the last control period [m/s] (zero before two)."""
        if self._previous_xy is None or self._last_xy is None:
            return np.zeros(2)
        return (self._last_xy - self._previous_xy) / self._dt

    def stop_point(self, robot_xy: np.ndarray) -> np.ndarray:
        """Where the base would stop braking now, from its velocity over the last period."""
        return stop_point(robot_xy, self.velocity, self.braking)

    def base_waypoints(self, robot_xy: np.ndarray, target_xy: np.ndarray,
                       people_xy: np.ndarray | None = None, keep: float = 0.0) -> np.ndarray:
        """A collision-free base path (n, 2) to the target (straight when clear). With
        ``people_xy`` (n, 2): where that path would take the base nearer to a person than
        ``keep`` [m] (and than it is now), or the base stands outside the free cells (pushed
        into an obstacle's margin, where the path would be the straight line into it), the
        path goes round every person by ``keep`` instead, if there is such a way
        (:func:`round_people`)."""
        layout = self.layout
        target = np.asarray(target_xy, float)
        if not layout.lookup(layout.free_robot, target):
            return np.zeros((0, 2))  # never drive into an obstacle: hold position
        start = np.asarray(robot_xy, float)
        if layout.segment_clear(start, target, layout.free_robot):
            path = target[None]
        else:
            path = self.guiding.robot_path(start, target)[1:]
        if people_xy is None or not len(people_xy) or keep <= 0.0:
            return path
        people = np.asarray(people_xy, float).reshape(-1, 2)
        if layout.lookup(layout.free_robot, start) and passes_clear(start, path, people, keep):
            return path
        around = round_people(self.guiding, start, target, people, keep)
        return path if around is None else around[1:]

    def drive_to_gesture_spot(self, plant: Plant, cmd: Command) -> tuple[np.ndarray, bool]:
        """Drive towards this step's spot, as far as the behavior's speed allows in a step, at
        the gesture drive speed (the base then stops for the gesture); return that spot and
        whether the arm has room along the way and where the base would stop now."""
        robot_xy = plant.robot_xy()
        waypoints = self.base_waypoints(robot_xy, cmd.target_xy, self.people_xy(plant),
                                        plant.separation.gap0)
        reach = truncate(np.vstack([robot_xy[None], waypoints]),
                         cmd.behavior.speed * self.period)[1:]
        plant.drive(reach, self.params.gesture_drive_speed)
        drive = resample(np.vstack([robot_xy[None], reach]), ROOM_SPACING)
        room = self.arm_room.enough(np.vstack([drive, self.stop_point(robot_xy)]),
                                    cmd.behavior.clearance)
        return (reach[-1] if len(reach) else robot_xy), room

    def people_xy(self, plant: Plant) -> np.ndarray:
        """(n, 2) the centres [m] of the visitor and every bystander."""
        people = getattr(plant, "bystanders_xy", None)
        crowd = np.zeros((0, 2)) if people is None else people()
        return np.vstack([np.asarray(plant.visitor_xy(), float)[None], crowd])

    def arm_clear_of_people(self, plant: Plant, side: Side, aim_xyz: np.ndarray) -> bool:
        """Whether ``side``'s arm, stretched from its shoulder as posed now towards
        ``aim_xyz`` and as it is posed now, passes every person's body (the visitor's, each
        bystander's) by ``separation.arm_margin``, also when the person and the base keep
        closing on each other (at their speeds over the last control period) while it comes
        down (guide_sim.sim.plants.separation.arm_clear)."""
        arm = next(a for a in plant.posed_bodies().arms if a.side == side)
        length = float(np.linalg.norm(arm.elbow_xyz - arm.shoulder_xyz)
                       + np.linalg.norm(arm.fingertip_xyz - arm.elbow_xyz))
        now = self.people_xy(plant)
        v = np.zeros_like(now)
        if self._people is not None and self._people[0].shape == now.shape and self._dt > 0:
            v = (self._people[0] - self._people[1]) / self._dt
        v = v - self.velocity[None]  # relative to the base: the arm moves with it
        posed = np.array([arm.shoulder_xyz[:2], arm.elbow_xyz[:2], arm.fingertip_xyz[:2]])
        return arm_clear(arm.shoulder_xyz[:2], length, np.asarray(aim_xyz, float)[:2],
                         np.c_[now, v], self.layout.human_radius + self.separation.arm_margin,
                         self.arm_lead_time, posed)

    def gesture_target(self, point_at_xy: np.ndarray) -> np.ndarray:
        """World point (3,) [m] a gesture aims at: the board's panel when pointing at the
        destination, else the floor point at ``point_height``."""
        if np.linalg.norm(np.asarray(point_at_xy) - self.destination_xy) < 1e-6:
            return self.board_xyz.copy()
        return np.array([*point_at_xy, self.params.point_height])


class KindExecutor(Protocol):
    """Executes the commands of one execution kind: ``start`` at a decision, ``tick`` before
    every control period while it is the current one."""

    def start(self, plant: Plant, cmd: Command) -> Execution: ...

    def tick(self, plant: Plant) -> None: ...


ExecutorFactory = Callable[[ExecutionContext], KindExecutor]

class DriveExecutor:
    """Drive to the commanded spot at the behavior's speed, facing the direction of travel,
    arms at rest, looking ahead, silent."""

    def __init__(self, context: ExecutionContext) -> None:
        self.context = context

    def start(self, plant: Plant, cmd: Command) -> Execution:
        ctx = self.context
        plant.drive(ctx.base_waypoints(plant.robot_xy(), cmd.target_xy, ctx.people_xy(plant),
                                       plant.separation.gap0), cmd.behavior.speed)
        plant.rest_arms()
        plant.look_at(None)
        return Execution()

    def tick(self, plant: Plant) -> None:
        plant.face(None)


class DriveThenGestureExecutor:
    """Drive to the spot (no further than a step at the behavior's speed), stop, point at the
    command's target where there is room for the arm, look at the visitor and speak."""

    def __init__(self, context: ExecutionContext) -> None:
        self.context = context
        self.gesture: Gesture | None = None
        self._solved_at: tuple[float, float, float] | None = None
        self._solved_time = -float("inf")
        self._clearance = 0.0
        self._facing: float | None = None

    def start(self, plant: Plant, cmd: Command) -> Execution:
        ctx, p = self.context, self.context.params
        spot, room = ctx.drive_to_gesture_spot(plant, cmd)  # then stop and point
        self.gesture = None
        head = np.array([*plant.visitor_xy(), p.head_height])
        aim = None if cmd.point_at_xy is None else ctx.gesture_target(cmd.point_at_xy)
        self._facing = None if aim is None else pointing_facing(
            plant.robot_pose()[2], spot, aim[:2], p.arm_reach)
        if aim is not None and room and p.arm_gestures:
            self.gesture = Gesture(aim, head)
            self._clearance = cmd.behavior.clearance
        self._solved_at = None
        execution = Execution(cmd.utterance, aim, gesturing=True, arm=self.gesture is not None)
        if self.gesture is not None:
            plant.look_at(self.gesture.look_at_xyz)
            if ctx.arm_clear_of_people(plant, self._side(plant), self.gesture.target_xyz):
                self._aim_arm(plant)  # the gesture starts with the step
            else:
                plant.rest_arms()  # until no person stands in the arm's way (tick)
            return execution
        plant.rest_arms()
        plant.look_at(head if cmd.utterance is not None else None)
        return execution

    def tick(self, plant: Plant) -> None:
        """Keep the heading and the gesture's aim up to date as the base moves; lower the arm
        while the base lacks room for it."""
        plant.face(self._facing)
        if self.gesture is None:
            return
        ctx, p = self.context, self.context.params
        xy = plant.robot_xy()
        here = np.vstack([xy, ctx.stop_point(xy)])
        if not (ctx.arm_room.enough(here, self._clearance)
                and ctx.arm_clear_of_people(plant, self._side(plant), self.gesture.target_xyz)):
            if executing(plant, PointAt) is not None:
                plant.rest_arms()
            self._solved_at = None
            return
        pose = plant.robot_pose()
        if self._solved_at is not None:
            x0, y0, yaw0 = self._solved_at
            if plant.sim_time - self._solved_time < p.resolve_period - 1e-9 or (
                    math.hypot(pose[0] - x0, pose[1] - y0) < p.resolve_move
                    and abs(wrap_angle(pose[2] - yaw0)) < p.resolve_turn):
                return
        self._aim_arm(plant)

    def _side(self, plant: Plant) -> Side:
        """The arm on the target's side of the base as it stands (turned to its facing)."""
        assert self.gesture is not None
        pose = plant.robot_pose()
        facing = pose[2] if self._facing is None else self._facing
        pointing = plant.gesturing_arm if executing(plant, PointAt) is not None else None
        return target_side((pose[0], pose[1], facing), self.gesture.target_xyz[:2],
                           pointing, self.context.params.side_hysteresis)

    def _aim_arm(self, plant: Plant) -> None:
        """Solve the gesture for the base as it stands (turned to its facing), with the arm on
        the target's side of that facing."""
        assert self.gesture is not None
        pose = plant.robot_pose()
        facing = pose[2] if self._facing is None else self._facing
        plant.gesture(self._side(plant), PointAt(self.gesture.target_xyz), base_yaw=facing)
        self._solved_at = pose
        self._solved_time = plant.sim_time

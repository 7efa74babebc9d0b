"""The posed bodies a plant hands to perception: where the robot's base, head, speaker and arms
are, and where the visitor stands, at one instant (world frame, metres).

The MuJoCo plant reads them off its simulated state (guide_sim.sim.plants.mujoco_plant); the
kinematic plant, which simulates no arm, builds an *ideal* robot (:func:`ideal_bodies`): an
arm that points exactly at what the executor aims it at, at once, so a kinematic trial takes
every gesture as perfectly executed.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from guide_sim.perception.rays import DOWN, Ray, angle, norm

IDEAL_SHOULDER_HEIGHT = 1.06
"""Shoulder height [m] of the ideal robot of kinematic trials (the shipped robot's: torso
0.36 m plus shoulder 0.70 m, guide_sim/data/models/robot.xml) ..."""
IDEAL_SHOULDER_OFFSET = 0.22
"""... its shoulders' lateral offset from the base centre [m] ..."""
IDEAL_ARM_LENGTH = 0.69
"""... its arm's length from the shoulder to the fingertip [m] ..."""
IDEAL_HEAD_HEIGHT = 1.26
"""... the height of its eyes [m] ..."""
IDEAL_SPEAKER_HEIGHT = 0.98
"""... and of its speaker [m]."""


@dataclass(frozen=True)
class PosedArm:
    """One arm of the robot as posed.

    Attributes:
        side: "left" or "right".
        shoulder_xyz: (3,) the shoulder joint [m].
        elbow_xyz: (3,) the elbow joint [m].
        fingertip_xyz: (3,) the index fingertip [m].
        finger_axis: (3,) unit pointing axis of the hand at the fingertip (the direction the
            pointing IK aligns with fingertip -> target).
    """

    side: str
    shoulder_xyz: np.ndarray
    elbow_xyz: np.ndarray
    fingertip_xyz: np.ndarray
    finger_axis: np.ndarray

    @cached_property
    def ray(self) -> Ray:
        """The arm's pointing ray: from the fingertip along the hand's pointing axis (made
        unit); computed once per posed arm, as every observer of the pose reads the same."""
        d = np.asarray(self.finger_axis, float)
        return Ray(np.asarray(self.fingertip_xyz, float),
                   d / max(norm(d), 1e-12))

    @cached_property
    def from_down(self) -> float:
        """The angle [rad] of the finger axis from hanging straight down."""
        return angle(np.asarray(self.finger_axis, float), DOWN)


@dataclass(frozen=True)
class PosedBodies:
    """The robot's and the visitor's bodies at ``time``.

    Attributes:
        time: Simulated time [s].
        robot_xy: (2,) base centre [m].
        robot_yaw: Base heading [rad].
        head_xyz: (3,) the robot's eyes (its gaze site) [m].
        gaze_axis: (3,) unit direction the robot's head looks in.
        speaker_xyz: (3,) where its voice comes from [m].
        arms: Both arms as posed.
        visitor_xy: (2,) the visitor's body centre [m].
        ideal: The arms are not simulated (a kinematic plant's ideal robot): every gesture is
            exactly what the executor aimed at.
        bystanders_xy: (n, 2) the other visitors' body centres [m] (bodies that block
            sight).
    """

    time: float
    robot_xy: np.ndarray
    robot_yaw: float
    head_xyz: np.ndarray
    gaze_axis: np.ndarray
    speaker_xyz: np.ndarray
    arms: tuple[PosedArm, ...]
    visitor_xy: np.ndarray
    ideal: bool = False
    bystanders_xy: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))

    def arm(self, side: str) -> PosedArm:
        for a in self.arms:
            if a.side == side:
                return a
        raise KeyError(side)


def _unit(v: np.ndarray) -> np.ndarray:
    n = norm(v)
    return v / n if n > 1e-12 else np.array([1.0, 0.0, 0.0])


def ideal_arm(side: str, robot_xy: np.ndarray, robot_yaw: float,
              aim_xyz: np.ndarray | None) -> PosedArm:
    """The ideal robot's arm: hanging straight down, or stretched from the shoulder exactly
    towards ``aim_xyz`` with the finger on that line."""
    c, s = np.cos(robot_yaw), np.sin(robot_yaw)
    lateral = IDEAL_SHOULDER_OFFSET if side == "left" else -IDEAL_SHOULDER_OFFSET
    shoulder = np.array([robot_xy[0] - s * lateral, robot_xy[1] + c * lateral,
                         IDEAL_SHOULDER_HEIGHT])
    direction = np.array([0.0, 0.0, -1.0]) if aim_xyz is None else _unit(
        np.asarray(aim_xyz, float) - shoulder)
    return PosedArm(side, shoulder, shoulder + 0.5 * IDEAL_ARM_LENGTH * direction,
                    shoulder + IDEAL_ARM_LENGTH * direction, direction)


def ideal_bodies(time: float, robot_xy: np.ndarray, visitor_xy: np.ndarray, *,
                 robot_yaw: float = 0.0, pointing: tuple[str, np.ndarray] | None = None,
                 look_at_xyz: np.ndarray | None = None,
                 bystanders_xy: np.ndarray | None = None) -> PosedBodies:
    """The ideal robot of kinematic trials: ``pointing`` (side, aim [m]) points that arm
    exactly at the aim, the other hangs; the head looks at ``look_at_xyz`` (None: ahead)."""
    xy = np.asarray(robot_xy, float)
    head = np.array([xy[0], xy[1], IDEAL_HEAD_HEIGHT])
    gaze = (np.array([np.cos(robot_yaw), np.sin(robot_yaw), 0.0]) if look_at_xyz is None
            else _unit(np.asarray(look_at_xyz, float) - head))
    arms = tuple(ideal_arm(side, xy, robot_yaw,
                           pointing[1] if pointing is not None and pointing[0] == side else None)
                 for side in ("left", "right"))
    return PosedBodies(time, xy.copy(), robot_yaw, head, gaze,
                       np.array([xy[0], xy[1], IDEAL_SPEAKER_HEIGHT]), arms,
                       np.asarray(visitor_xy, float).copy(), ideal=True,
                       bystanders_xy=np.zeros((0, 2)) if bystanders_xy is None
                       else np.asarray(bystanders_xy, float).reshape(-1, 2).copy())

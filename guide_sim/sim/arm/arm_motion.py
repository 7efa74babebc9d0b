"""The one arm verb: an :class:`ArmMotion` that a plant's arm executes.

A plant has one arm command, ``Plant.gesture(side, motion, base_yaw=None)``, and reports
``gesturing_arm`` and ``gesture_motion``; it never knows a gesture by name. A motion carries
its own parameters (what it aims at, how it moves) and is started from a configuration (the
robot's joint positions, the base turned as commanded) and ticked before every control period
by the MuJoCo plant, through the :class:`Arm` it drives; the kinematic plant poses any motion
ideally, the arm straight at the motion's ``aim_xyz``. The kinds shipped:
:class:`guide_sim.sim.arm.point_at.PointAt` (the pointing IK, re-aimed as the base moves) and
:class:`guide_sim.sim.arm.beckon.Beckon` (the same IK's raise, then strokes towards the body).
A new arm motion is one module of this shape.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol, TypeVar

import numpy as np

if TYPE_CHECKING:  # annotations only: these load MuJoCo and mink
    from guide_sim.sim.arm.gestures import GestureSolver
    from guide_sim.sim.motion import MinimumJerk
    from guide_sim.sim.names import Side


class Arm(Protocol):
    """What a motion drives on a simulated robot (the MuJoCo plant): its arms' servo
    profiles, the pointing IK, and the clock."""

    solver: GestureSolver
    sim_time: float

    def arm_servo(self, side: Side) -> MinimumJerk:
        """The minimum-jerk profile ``side``'s arm servos follow."""

    def rest_arm(self, side: Side) -> None:
        """Lower ``side``'s arm to rest as a gesture of its own (nothing if on its way)."""

    def arm_qpos_adr(self, side: Side) -> np.ndarray:
        """The qpos addresses (6,) of ``side``'s arm joints."""


class ArmMotion(Protocol):
    """A motion of one arm, with its parameters."""

    @property
    def aim_xyz(self) -> np.ndarray:
        """The world point (3,) [m] the motion is addressed to (the ideal arm points at it)."""

    def start(self, arm: Arm, side: Side, q: np.ndarray,
              previous: ArmMotion | None) -> ArmMotion:
        """Begin on ``side``'s arm from configuration ``q`` (full qpos, the base turned as
        commanded); ``previous`` is the motion that arm executes now (None: it rests or the
        other arm gestured). Returns the motion the arm executes from now on (this one, or
        ``previous`` continued)."""

    def tick(self, arm: Arm, side: Side) -> None:
        """Before every control period while the arm executes this motion."""


M = TypeVar("M")


def executing(plant: object, kind: type[M]) -> M | None:
    """The plant's current arm motion if it is a ``kind`` (an executor asking after its own
    gesture), else None."""
    motion = getattr(plant, "gesture_motion", None)
    return motion if isinstance(motion, kind) else None


class GesturingArm:
    """A plant's record of its one arm motion (both plants): ``gesturing_arm`` and
    ``gesture_motion`` of the Plant protocol."""

    _gesture: ArmMotion | None = None
    _gesture_side: Side | None = None

    @property
    def gesturing_arm(self) -> Side | None:
        """The arm executing a motion (None while the arms rest)."""
        return self._gesture_side

    @property
    def gesture_motion(self) -> ArmMotion | None:
        """The motion the gesturing arm executes (None while the arms rest)."""
        return self._gesture

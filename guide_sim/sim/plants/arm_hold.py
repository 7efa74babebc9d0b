"""The arm's protective stop: an arm never swings into a person.

The separation monitor (guide_sim.sim.plants.separation) keeps people off a raised arm's
segments as far as the *base* carries the arm; the arm's own motion (raising, re-aiming,
beckoning, coming down to rest, and the base turning under it) it does not see. A minimum-jerk
profile in joint space does not keep to the vertical plane through the aim either: an arm
lowered from a pointing swings sideways on its way down (a hand came down onto a group
member walking past in generated and shipped halls). So, as speed and separation monitoring
asks of every moving part of a robot (ISO/TS 15066:2016, 5.5.4: the robot keeps the
protective separation or stops; a protective stop holds the part where it is, ISO
10218-1:2011, 5.5.3), every control period in which an arm moves and a person is within its
reach, :class:`ArmHold` poses the arm where its motion would carry it after the monitor's
reaction time T_r (the profile's command then, the base turned at its commanded yaw rate;
forward kinematics on a scratch copy of the state) and *holds* the motion (the profile's
clock stopped, the base's turn too) when that brings a segment (shoulder to elbow, elbow to
fingertip) nearer to a person who is inside the arm's protective separation (the monitor's
``gap_arm``: the body discs with the arm's thickness, C, Z_d, Z_r and the person's approach
over T_r). A motion that carries the arm away from everybody goes on, so an arm held up beside
a person comes down once its path leads away from them or they have walked on. A person who
walks into a held arm does so on their own: the contact is theirs (``*_into_robot``). The
MuJoCo plant holds its arms so; the kinematic plant's ideal arm is posed at once and sweeps
nothing.
"""

from __future__ import annotations

import math

import mujoco
import numba
import numpy as np

from guide_sim.sim.names import SIDES, Side
from guide_sim.sim.robot import RobotHandle


@numba.njit(cache=True)
def _nearest(points: np.ndarray, px: float, py: float) -> float:
    """Distance [m] of (px, py) from the polyline ``points`` (k, 2)."""
    best = math.inf
    for i in range(points.shape[0] - 1):
        ax, ay = points[i, 0], points[i, 1]
        dx, dy = points[i + 1, 0] - ax, points[i + 1, 1] - ay
        length2 = dx * dx + dy * dy
        s = 0.0 if length2 <= 0.0 else ((px - ax) * dx + (py - ay) * dy) / length2
        s = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
        d = math.hypot(px - ax - s * dx, py - ay - s * dy)
        if d < best:
            best = d
    return best


@numba.njit(cache=True)
def swings_into(now: np.ndarray, then: np.ndarray, people: np.ndarray, need: float) -> bool:
    """Whether the arm's polyline moving from ``now`` to ``then`` (k, 2 each: shoulder,
    elbow, fingertip) [m] comes nearer to a person (rows x, y, ... of ``people``) who is, or
    would be, within ``need`` [m] of it."""
    for j in range(people.shape[0]):
        px, py = people[j, 0], people[j, 1]
        after = _nearest(then, px, py)
        if after < need and after < _nearest(now, px, py) - 1e-9:
            return True
    return False


class ArmHold:
    """Decides, per control period, whether an arm's motion is held (the module's rule).

    Args:
        model: The plant's model (a scratch MjData of it poses the arm ahead).
        robot: The robot's handles.
        need: The arm's protective separation [m] (segment to person centre).
        lookahead: T_r [s]: how far ahead the motion is posed.
        reach: Base centre to fingertip at full stretch [m], with ``need``: people farther
            from the base than both are not checked.
    """

    def __init__(self, model: mujoco.MjModel, robot: RobotHandle, *, need: float,
                 lookahead: float, reach: float) -> None:
        self.model, self.robot = model, robot
        self.need, self.lookahead = need, lookahead
        self._range = reach + need
        self._scratch = mujoco.MjData(model)
        self._yaw_adr = int(robot.base_qpos_adr[2])
        self._joints = {s: robot.shoulder_elbow_joints(s) for s in SIDES}
        self._hand = {s: robot.hand_site_id(s) for s in SIDES}
        self.holds = 0
        """Control periods in which an arm was held."""

    def near(self, x: float, y: float, people: np.ndarray) -> bool:
        """Whether a person is within the arm's reach of the base centre (x, y) (cheap: the
        exact test runs only then)."""
        reach = self._range
        return any(math.hypot(row[0] - x, row[1] - y) < reach for row in people.tolist())

    def _polyline(self, data: mujoco.MjData, side: Side) -> np.ndarray:
        """(3, 2) the arm's shoulder, elbow and fingertip on the floor [m] as ``data`` poses
        it."""
        anchors = data.xanchor[self._joints[side], :2]
        return np.vstack([anchors, data.site_xpos[self._hand[side], :2][None]])

    def swings_into_people(self, data: mujoco.MjData, side: Side, arm_goal: np.ndarray,
                           yaw_rate: float, people: np.ndarray) -> bool:
        """Whether ``side``'s arm, its joints at ``arm_goal`` (6,) [rad] (its command T_r
        ahead) and the base turned at ``yaw_rate`` [rad/s] over T_r, comes nearer to a person
        inside its protective separation (``people`` rows x, y, ...)."""
        scratch = self._scratch
        scratch.qpos[:] = data.qpos
        mujoco.mj_kinematics(self.model, scratch)  # now (data's own is a physics step old)
        now = self._polyline(scratch, side)
        scratch.qpos[self.robot.arm_qpos_adr(side)] = arm_goal
        scratch.qpos[self._yaw_adr] += yaw_rate * self.lookahead
        mujoco.mj_kinematics(self.model, scratch)
        return bool(swings_into(now, self._polyline(scratch, side),
                                np.ascontiguousarray(people), self.need))

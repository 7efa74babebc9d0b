"""The arm's protective stop: an arm never swings into a person.

The separation monitor (guide_sim.sim.plants.separation) keeps people off a raised arm's
segments as far as the *base* carries the arm; the arm's own motion (raising, re-aiming,
beckoning, coming down to rest, and the base turning under it) it does not see. A minimum-jerk
profile in joint space does not keep to the vertical plane through the aim either: an arm
lowered from a pointing swings sideways on its way down (a hand came down onto a group member
walking past). So, as speed and separation monitoring asks of every moving part of a robot
(ISO/TS 15066:2016, 5.5.4: the robot keeps the protective separation or stops; a protective
stop holds the part where it is, ISO 10218-1:2011, 5.5.3), every control period in which an
arm moves (or the base turns under a raised arm) and a person is within its reach,
:class:`ArmHold` poses the arm along the rest of its motion (its profile's commands to the
motion's end, at least the monitor's reaction time T_r ahead, the base turning at its
commanded yaw rate; forward kinematics on a scratch copy of the state) and stops what would
bring the arm nearer to a person than the held arm would be, with the person walking on at
their velocity, and inside the arm's protective separation (the monitor's ``gap_arm``: the
body discs with the arm's thickness, C, Z_d, Z_r and the person's approach over T_r): first
the base's turn (which carries a raised arm round at up to 1.35 m/s at the hand), then, if the
arm's own motion still would, the arm (its profile's clock stopped). So an arm that sweeps
towards a person stops, and an arm comes down when a person walks towards where it is
(holding it up there would have them walk into it, as a visitor crossing the robot's front
did). A person who walks into a held arm does so on their own (a ``*_into_robot`` contact).
The MuJoCo plant holds its arms so; the kinematic plant's ideal arm is posed at once and sweeps
nothing.
"""

from __future__ import annotations

import math

import mujoco
import numba
import numpy as np

from guide_sim.common.planar import segment_distance
from guide_sim.common.rotations import wrap_angle
from guide_sim.sim.motion import MinimumJerk
from guide_sim.sim.names import SIDES, Side
from guide_sim.sim.robot import RobotHandle

SAMPLE = 0.06
"""Spacing [s] of the poses of a motion's way ahead (three control periods: a 0.6 s gesture
is posed ten times)."""
MAX_HORIZON = 1.2
"""The farthest [s] a motion is posed ahead (twice a gesture's duration: what a person's
constant velocity still predicts)."""


@numba.njit(cache=True)
def _nearest(points: np.ndarray, px: float, py: float) -> float:
    """Distance [m] of (px, py) from the polyline ``points`` (k, 2)."""
    best = math.inf
    for i in range(points.shape[0] - 1):
        d = segment_distance(px, py, points[i, 0], points[i, 1], points[i + 1, 0],
                             points[i + 1, 1])
        if d < best:
            best = d
    return best


@numba.njit(cache=True)
def swings_into(held: np.ndarray, moving: np.ndarray, times: np.ndarray, people: np.ndarray,
                need: float, tolerance: float) -> bool:
    """Whether an arm moving along ``moving`` (m, k, 2: its polyline, shoulder to fingertip,
    at each of ``times`` (m,) [s] ahead) comes nearer to a person (rows x, y, vx, vy of
    ``people``, each walking on at its velocity) than the arm held as ``held`` (k, 2) would
    over the same time, by more than ``tolerance`` [m], and within ``need`` [m] of them: an
    arm that sweeps towards a person stops, an arm that comes away from a person walking into
    it goes on."""
    for j in range(people.shape[0]):
        closest_held, closest_moving = math.inf, math.inf
        for i in range(times.shape[0]):
            px = people[j, 0] + people[j, 2] * times[i]
            py = people[j, 1] + people[j, 3] * times[i]
            closest_held = min(closest_held, _nearest(held, px, py))
            closest_moving = min(closest_moving, _nearest(moving[i], px, py))
        if closest_moving < need and closest_moving < closest_held - tolerance:
            return True
    return False


class ArmHold:
    """Decides, per control period, whether the base's turn and an arm's motion are held
    (the module's rule).

    Args:
        model: The plant's model (a scratch MjData of it poses the arm ahead).
        robot: The robot's handles.
        need: The arm's protective separation [m] (segment to person centre).
        lookahead: T_r [s]: the shortest horizon the motion is posed over.
        reach: Base centre to fingertip at full stretch [m], with ``need``: people farther
            from the base than both are not checked.
        tolerance: How much nearer [m] than the held arm the moving one may come (Z_r, the
            robot's own position uncertainty: less is no measurable approach).
    """

    def __init__(self, model: mujoco.MjModel, robot: RobotHandle, *, need: float,
                 lookahead: float, reach: float, tolerance: float) -> None:
        self.model, self.robot = model, robot
        self.need, self.lookahead, self.tolerance = need, lookahead, tolerance
        self._range = reach + need
        self._scratch = mujoco.MjData(model)
        self._yaw_adr = int(robot.base_qpos_adr[2])
        self._joints = {s: robot.shoulder_elbow_joints(s) for s in SIDES}
        self._hand = {s: robot.hand_site_id(s) for s in SIDES}
        self.holds = 0
        """Control periods in which an arm was held."""

    def decide(self, data: mujoco.MjData, motions: dict[Side, MinimumJerk],
               gesturing: Side | None, yaw_rate: float, yaw_error: float,
               people: np.ndarray, period: float) -> tuple[dict[Side, np.ndarray] | None, float]:
        """The next control period's arm holds and the base's turn: the arms in motion (the
        ``gesturing`` one too while the base turns at ``yaw_rate`` [rad/s], by ``yaw_error``
        [rad] at most) that would swing into a person (:meth:`swings_into_people`). The
        base's turn stops first (it sweeps a raised arm round fastest); an arm still
        swinging into somebody without it holds (its profile's clock stopped for
        ``period`` [s]). Returns each held arm with the command it holds (None: none) and the
        yaw rate to command."""
        t = float(data.time)
        step = float(self.model.opt.timestep)
        sides = [s for s, m in motions.items()
                 if m.moving(t + step, step) or (s == gesturing and yaw_rate != 0.0)]
        if yaw_rate != 0.0:
            if not any(self.swings_into_people(data, s, motions[s], yaw_rate, yaw_error,
                                               people) for s in sides):
                return None, yaw_rate  # turning, no arm swings into anybody
            yaw_rate = 0.0
        held = {s: motions[s].hold(t, period) for s in sides
                if motions[s].moving(t + step, step)
                and self.swings_into_people(data, s, motions[s], yaw_rate, yaw_error, people)}
        if held:
            self.holds += 1
        return held or None, yaw_rate

    def near(self, x: float, y: float, people: np.ndarray) -> bool:
        """Whether a person is within the arm's reach of the base centre (x, y) (cheap: the
        exact test runs only then)."""
        reach = self._range
        return any(math.hypot(row[0] - x, row[1] - y) < reach for row in people.tolist())

    def _polyline(self, data: mujoco.MjData, side: Side, out: np.ndarray) -> np.ndarray:
        """``out`` (3, 2) filled with the arm's shoulder, elbow and fingertip on the floor [m]
        as ``data`` poses it."""
        out[:2] = data.xanchor[self._joints[side], :2]
        out[2] = data.site_xpos[self._hand[side], :2]
        return out

    def swings_into_people(self, data: mujoco.MjData, side: Side, profile: MinimumJerk,
                           yaw_rate: float, yaw_error: float, people: np.ndarray) -> bool:
        """Whether ``side``'s arm, going on along ``profile`` (its servo targets) to the end
        of its motion (at least T_r; sampled every ``SAMPLE`` s) with the base turning at
        ``yaw_rate`` [rad/s] (by at most ``yaw_error`` [rad]), comes nearer to a person
        (``people`` rows x, y, vx, vy) inside its protective separation than if it held
        (:func:`swings_into`)."""
        scratch, t = self._scratch, float(data.time)
        scratch.qpos[:] = data.qpos
        mujoco.mj_kinematics(self.model, scratch)  # now (data's own is a physics step old)
        held = self._polyline(scratch, side, np.empty((3, 2)))
        horizon = min(max(profile.end - t, self.lookahead), MAX_HORIZON)
        times = np.arange(1, math.ceil(horizon / SAMPLE - 1e-9) + 1) * SAMPLE
        times[-1] = horizon
        adr, yaw0 = self.robot.arm_qpos_adr(side), float(data.qpos[self._yaw_adr])
        turn = abs(wrap_angle(yaw_error))
        moving = np.empty((len(times), 3, 2))
        for i, tau in enumerate(times.tolist()):
            scratch.qpos[adr] = profile.command(t + tau)
            scratch.qpos[self._yaw_adr] = yaw0 + max(-turn, min(turn, yaw_rate * tau))
            mujoco.mj_kinematics(self.model, scratch)
            self._polyline(scratch, side, moving[i])
        return bool(swings_into(held, moving, times, np.ascontiguousarray(people), self.need,
                                self.tolerance))

"""Speed and separation monitoring: the robot never drives or swings into a person.

One monitor stands between every guide's command and the base's servos, in both plants, for
the guided visitor and every bystander alike (ISO/TS 15066:2016, clause 5.5.4.2.3, speed and
separation monitoring; ISO 13482:2014 applies it to mobile personal-care robots). The
protective separation distance between the robot and a person is

    S_p = S_h + S_r + S_s + C + Z_d + Z_r

with, for the robot's speed ``v`` towards the person (``separation.*``, SeparationParams):

- S_h = v_h T_r + u_h T_s, the person's approach while the robot reacts (T_r, at the
  standard's walking speed v_h = ``person_speed``, ISO 13855: the monitor cannot see a change
  within it) and while it stops (T_s = v / a, at the person's measured approach speed u_h);
- S_r = v_now T_r, the robot's travel while it reacts, at its measured approach speed;
- S_s = v^2 / (2 a), its stopping distance;
- C (``intrusion``) beyond the body discs (the planner's radii, layout.robot_radius and
  layout.human_radius, which the kinematic plant's contacts use and the physics bodies fit
  in), Z_d and Z_r (``person_uncertainty``, ``robot_uncertainty``).

T_r is the control period plus the base's servo lag (mass / kv of its velocity servos, from
the MJCF), ``a`` the braking the base plans its stops with (``base.braking``), never above
what the MJCF's force limits give (force / mass, :func:`guide_sim.sim.plants.base_limits`). Solving
S_p <= d (the bodies' distance) for ``v`` gives the speed the robot may approach at,
``-u_h + sqrt(u_h^2 + 2 a g)`` with ``g`` what is left of the distance without the
speed-dependent terms; where ``g < 0`` the robot is inside S_p: a protective stop, it may only
move away (or along the person). What a limit takes off a command is turned round the person
(to the side the command leans to), so the base goes round a person who stands in its way;
but while the base already approaches a person faster than allowed it first brakes along the
line to them, its speed across the line at most falling to the command's: the servos push per
axis with a bounded force, and a turn would clip an axis and take the braking's share (a robot
passing a visitor who stopped in its way drove into them so). Then every limit is enforced
together by scaling the command (zero always satisfies them), also to within the servos' top
speed per axis, which would otherwise clip one axis and turn the command back at a person.
The plants call :meth:`SeparationMonitor.limit` before the wall guard and
:meth:`SeparationMonitor.enforce` after it. Compiled (numba): it runs every control period.

While an arm is raised (or on its way), its planar segments (shoulder to elbow to fingertip,
:func:`raised_arms`) move with the base and keep each person out of the same S_p, measured
from the segment with the arm's thickness (ARM_RADIUS) instead of the base disc: a base
driving to its gesture spot with the arm up stops before the hand reaches a person.

The arm: :func:`arm_clear` says whether an arm stretched from its shoulder towards a
gesture's aim passes clear of every person by ``arm_margin``; the executors neither start nor
hold a gesture otherwise.
"""

from __future__ import annotations

import itertools
import math

import numba
import numpy as np

from guide_sim.common.planar import closest_on_segment
from guide_sim.perception.bodies import PosedBodies
from guide_sim.sim.params import DEFAULT_SEPARATION, SeparationParams
from guide_sim.sim.plants.base_guard import (
    LIMIT_TOLERANCE,
    NO_WALLS,
    keeps_limits,
    project_onto_limits,
)


@numba.njit(cache=True)
def _person_limits(x: float, y: float, vx: float, vy: float, vx_now: float, vy_now: float,
                   people: np.ndarray, segments: np.ndarray, gap_base: float, gap_arm: float,
                   reaction: float, braking: float
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
    """Per person (rows of ``people``: x, y, vx, vy) against the base disc (``gap_base``: S_p's
    speed-free part with the discs) and then against every raised arm's segment (rows of
    ``segments``: x0, y0, x1, y1, moving with the base; ``gap_arm``): the unit direction
    (nx, ny) towards the person and the speed [m/s] the base may approach them at along it;
    and whether a person inside S_p had the command (vx, vy) approach them (a protective
    stop). Rows: person j against the base at j, against segment a at (a + 1) n + j."""
    n, k = people.shape[0], segments.shape[0]
    m = n * (1 + k)
    nx = np.empty(m)
    ny = np.empty(m)
    allowed = np.empty(m)
    stop = False
    for r in range(m):
        j, a = r % n, r // n - 1  # person, segment (-1: the base centre)
        px, py = people[j, 0], people[j, 1]
        cx, cy, gap0 = x, y, gap_base
        if a >= 0:
            cx, cy = closest_on_segment(px, py, segments[a, 0], segments[a, 1],
                                        segments[a, 2], segments[a, 3])
            gap0 = gap_arm
        dx, dy = px - cx, py - cy
        d = math.sqrt(dx * dx + dy * dy)
        if d < 1e-9:
            ux, uy = 1.0, 0.0
        else:
            ux, uy = dx / d, dy / d
        nx[r], ny[r] = ux, uy
        u_h = -(people[j, 2] * ux + people[j, 3] * uy)  # the person's approach [m/s]
        u_h = u_h if u_h > 0.0 else 0.0
        v_now = vx_now * ux + vy_now * uy
        g = d - gap0 - (v_now if v_now > 0.0 else 0.0) * reaction
        if g < 0.0:
            allowed[r] = 0.0
            if vx * ux + vy * uy > 0.0:
                stop = True
        else:
            allowed[r] = math.sqrt(u_h * u_h + 2.0 * braking * g) - u_h
    return nx, ny, allowed, stop


@numba.njit(cache=True)
def _scaled(vx: float, vy: float, nx: np.ndarray, ny: np.ndarray, allowed: np.ndarray,
            top: float) -> tuple[float, float]:
    """(vx, vy) scaled down until it keeps every limit (zero always does) and the servos'
    top speed ``top`` per axis (their ctrlrange would clip an axis alone, which turns the
    command towards a person)."""
    scale = 1.0
    for r in range(nx.shape[0]):
        approach = vx * nx[r] + vy * ny[r]
        if approach > allowed[r] + LIMIT_TOLERANCE and approach > 0.0:
            scale = min(scale, allowed[r] / approach)
    faster = abs(vx) if abs(vx) > abs(vy) else abs(vy)
    if faster * scale > top:
        scale = top / faster
    return vx * scale, vy * scale


@numba.njit(cache=True)
def _separate(x: float, y: float, vx: float, vy: float, vx_now: float, vy_now: float,
              people: np.ndarray, segments: np.ndarray, gap_base: float, gap_arm: float,
              reaction: float, braking: float, top: float) -> tuple[float, float, bool]:
    """(vx, vy) limited for every person (:func:`_person_limits`), and whether a person inside
    S_p had the command approach them. Only the base's limits turn the command round a
    person, and only while the base does not already approach them faster than allowed (then
    it brakes along the line); all are enforced by scaling, which also keeps the command
    within the servos' top speed ``top`` per axis."""
    n = people.shape[0]
    nx, ny, allowed, stop = _person_limits(x, y, vx, vy, vx_now, vy_now, people, segments,
                                           gap_base, gap_arm, reaction, braking)
    for j in range(n):
        ux, uy = nx[j], ny[j]
        tx, ty = -uy, ux  # left of the line to the person
        now = vx_now * ux + vy_now * uy
        approach = vx * ux + vy * uy
        if now > allowed[j] and now > 0.0:
            # Already too fast towards them: brake along the line, and across it at
            # most slow down to the command's speed, never speed up (a turn). The servos'
            # force is bounded per axis: a command that also sped up across the line
            # clips an axis, turns the force and leaves a fraction of it, or none, for
            # the braking (the wall guard keeps the speed along a wall for the same
            # reason).
            a = approach if approach < allowed[j] else allowed[j]
            t_now, t_cmd = vx_now * tx + vy_now * ty, vx * tx + vy * ty
            t = 0.0 if t_now * t_cmd <= 0.0 else (
                t_cmd if abs(t_cmd) < abs(t_now) else t_now)
            vx, vy = a * ux + t * tx, a * uy + t * ty
            continue
        if approach <= allowed[j]:
            continue
        excess = approach - allowed[j]
        side = -1.0 if vx * tx + vy * ty < 0.0 else 1.0
        t = excess if excess < approach else approach
        vx, vy = vx - excess * ux + side * t * tx, vy - excess * uy + side * t * ty
    vx, vy = _scaled(vx, vy, nx, ny, allowed, top)
    return vx, vy, stop


@numba.njit(cache=True)
def _enforce(x: float, y: float, vx: float, vy: float, vx_now: float, vy_now: float,
             people: np.ndarray, segments: np.ndarray, gap_base: float, gap_arm: float,
             reaction: float, braking: float, top: float, walls: np.ndarray
             ) -> tuple[float, float]:
    """(vx, vy) unchanged where it keeps every person's limit, the wall guard's ``walls``
    (rows: unit direction away from a surface, allowed approach [m/s]) and the top speed;
    else the nearest command that keeps them all (base_guard.project_onto_limits: onto the
    half-planes), so that a base between a person and a wall slides along both instead of
    standing; where none keeps them all, scaled as :func:`_scaled` (the people's limits
    first)."""
    nx, ny, allowed, _ = _person_limits(x, y, vx, vy, vx_now, vy_now, people, segments,
                                        gap_base, gap_arm, reaction, braking)
    m, w = nx.shape[0], walls.shape[0]
    limits = np.empty((m + w + 4, 3))
    for r in range(m):  # towards a person at most allowed: away from them at least -allowed
        limits[r, 0], limits[r, 1], limits[r, 2] = -nx[r], -ny[r], allowed[r]
    limits[m:m + w] = walls
    for i in range(4):  # |vx|, |vy| <= top
        limits[m + w + i, 0] = (-1.0, 1.0, 0.0, 0.0)[i]
        limits[m + w + i, 1] = (0.0, 0.0, -1.0, 1.0)[i]
        limits[m + w + i, 2] = top
    if keeps_limits(vx, vy, limits):
        return vx, vy
    px, py = project_onto_limits(vx, vy, limits)
    if keeps_limits(px, py, limits):
        return px, py
    return _scaled(vx, vy, nx, ny, allowed, top)


NO_ARMS = np.zeros((0, 4))
"""No raised arm: the base disc alone."""

ARM_RADIUS = 0.05
"""The raised arm's half thickness [m] (the shipped robot's upper arm and hand: 0.045 m)."""


@numba.njit(cache=True)
def _min_separation(robot_xy: np.ndarray, people_xy: np.ndarray) -> float:
    """The smallest distance [m] between ``robot_xy`` (n, 2) and ``people_xy`` (n, k, 2)
    at the same samples (inf: no person)."""
    best = math.inf
    for i in range(people_xy.shape[0]):
        for j in range(people_xy.shape[1]):
            dx = people_xy[i, j, 0] - robot_xy[i, 0]
            dy = people_xy[i, j, 1] - robot_xy[i, 1]
            d = math.sqrt(dx * dx + dy * dy)
            if d < best:
                best = d
    return best


def min_separation(robot_xy: np.ndarray, people_xy: np.ndarray, radii: float) -> float | None:
    """The smallest separation [m] between the robot's body disc and a person's over a
    trajectory: centre distance less ``radii`` (the two discs' radii; negative: they
    overlap). ``people_xy`` (n, k, 2) holds every person at each sample (None: no sample)."""
    people = np.ascontiguousarray(people_xy, float)
    robot = np.ascontiguousarray(robot_xy, float).reshape(-1, 2)
    if not people.size or not len(robot):
        return None
    return float(_min_separation(robot, people.reshape(len(robot), -1, 2))) - radii


class SeparationMonitor:
    """Limits planar base velocity commands near people; counts protective stops.

    Args:
        params: The ``separation.*`` keys.
        braking: The base's braking rate a [m/s^2] (at most the MJCF's force / mass).
        reaction: T_r [s]: the control period plus the base's servo lag.
        radii: The robot's and a person's body radii [m] together.
        top_speed: The base servos' top speed per axis [m/s] (their ctrlrange).
    """

    def __init__(self, params: SeparationParams = DEFAULT_SEPARATION, *, braking: float,
                 reaction: float, radii: float, person_radius: float = 0.25,
                 top_speed: float = math.inf) -> None:
        self.params = params
        self.braking, self.reaction, self.radii = braking, reaction, radii
        self.top_speed = top_speed
        margins = (params.intrusion + params.person_uncertainty + params.robot_uncertainty
                   + params.person_speed * reaction)
        self.gap0 = radii + margins
        """The part of S_p that does not depend on the robot's speed (S_h's reaction part,
        C, Z_d, Z_r) plus the body discs [m]: inside it the robot stands or moves away."""
        self.gap_arm = person_radius + ARM_RADIUS + margins
        """The same from a raised arm's segment [m]."""
        self.protective_stops = 0
        """Onsets of a protective stop: a control period in which a person inside S_p had
        the command approach them, after one in which none had."""
        self.stop_times: list[float] = []
        """The simulated time [s] of each protective stop's onset."""
        self._stopping = False

    def reset(self) -> None:
        """No protective stop counted."""
        self.protective_stops, self.stop_times, self._stopping = 0, [], False

    def limit(self, t: float, x: float, y: float, vx: float, vy: float, vx_now: float,
              vy_now: float, people: np.ndarray, arms: np.ndarray = NO_ARMS
              ) -> tuple[float, float]:
        """The command (vx, vy) [m/s] of the base at (x, y) [m] moving at (vx_now, vy_now),
        with its approach to each person (rows x, y, vx, vy of ``people`` (n, 4)) limited
        and turned round them, also for every raised arm (its planar segments, rows x0, y0,
        x1, y1 of ``arms``: the arm moves with the base); counts a protective stop's onset
        at time ``t``."""
        if not len(people):
            self._stopping = False
            return vx, vy
        vx, vy, stop = _separate(x, y, vx, vy, vx_now, vy_now, people, arms, self.gap0,
                                 self.gap_arm, self.reaction, self.braking, self.top_speed)
        if stop and not self._stopping:
            self.protective_stops += 1
            self.stop_times.append(t)
        self._stopping = stop
        return vx, vy

    def enforce(self, x: float, y: float, vx: float, vy: float, vx_now: float,
                vy_now: float, people: np.ndarray, arms: np.ndarray = NO_ARMS,
                walls: np.ndarray = NO_WALLS) -> tuple[float, float]:
        """The command with every person's limit enforced after the wall guard, whose braking
        may have turned the command: unchanged where it keeps them, the guard's ``walls``
        (BaseGuard.limits) and the top speed, else the nearest command that keeps them all
        (no turn round a person; where none does, scaled)."""
        if not len(people):
            return vx, vy
        return _enforce(x, y, vx, vy, vx_now, vy_now, people, arms, self.gap0, self.gap_arm,
                        self.reaction, self.braking, self.top_speed, walls)


@numba.njit(cache=True)
def segments_clear(people: np.ndarray, segments: np.ndarray, need: np.ndarray,
                   lead_time: float) -> bool:
    """Whether every person j (rows x, y[, vx, vy] of ``people``) is at least ``need[j]`` [m]
    from every segment (rows x0, y0, x1, y1 of ``segments``), each person's approach towards
    the segment over ``lead_time`` [s] taken off (rows with a velocity only): the arm's
    clearance (:func:`arm_clear`) and the base's path past people
    (guide_sim.trial.execution.passes_clear)."""
    moving = people.shape[1] >= 4 and lead_time > 0.0
    for j in range(people.shape[0]):
        px, py = people[j, 0], people[j, 1]
        for a in range(segments.shape[0]):
            cx, cy = closest_on_segment(px, py, segments[a, 0], segments[a, 1],
                                        segments[a, 2], segments[a, 3])
            gap = math.hypot(px - cx, py - cy)
            if moving and gap > 1e-9:
                approach = (people[j, 2] * (cx - px) + people[j, 3] * (cy - py)) / gap
                gap -= (approach if approach > 0.0 else 0.0) * lead_time
            if gap < need[j]:
                return False
    return True


def raised_arms(bodies: PosedBodies, robot_radius: float) -> np.ndarray:
    """The planar segments (k, 4) [m] of the arms that reach out of the base's disc (shoulder
    to elbow, elbow to fingertip), for :meth:`SeparationMonitor.limit`."""
    x, y = float(bodies.robot_xy[0]), float(bodies.robot_xy[1])
    rows = []
    for arm in bodies.arms:
        # each coordinate read once, as a float
        e, f = arm.elbow_xyz, arm.fingertip_xyz
        ex, ey, fx, fy = float(e[0]), float(e[1]), float(f[0]), float(f[1])
        if max(math.hypot(ex - x, ey - y), math.hypot(fx - x, fy - y)) <= robot_radius:
            continue  # at rest, inside the disc
        s = arm.shoulder_xyz
        rows.append((float(s[0]), float(s[1]), ex, ey))
        rows.append((ex, ey, fx, fy))
    return np.array(rows, float).reshape(-1, 4) if rows else NO_ARMS


def arm_clear(shoulder_xy: np.ndarray, length: float, aim_xy: np.ndarray,
              people: np.ndarray, need: float, lead_time: float = 0.0,
              posed: np.ndarray | None = None) -> bool:
    """Whether an arm of ``length`` [m] stretched from its shoulder (planar position [m])
    towards ``aim_xy`` passes at least ``need`` [m] from every person's centre (rows x, y, vx,
    vy of ``people``, or x, y alone), with each person's approach towards the arm over
    ``lead_time`` [s] added (an arm that stops comes down in a gesture's duration: the
    person must not reach it meanwhile). The floor projection of the arm's sweep from hanging
    down to its aim is the segment (the arm swings in the vertical plane through the aim; its
    full length is the farthest it reaches). ``posed`` (k, 2), the arm's polyline on the floor
    as it is now (shoulder, elbow, fingertip), is held to the same: an arm still on its way to
    the aim, or carried round by the turning base, must not be where a person walks either."""
    sx, sy = float(shoulder_xy[0]), float(shoulder_xy[1])
    dx, dy = float(aim_xy[0]) - sx, float(aim_xy[1]) - sy
    d = math.hypot(dx, dy)
    ex, ey = (sx + dx / d * length, sy + dy / d * length) if d > 1e-9 else (sx, sy)
    segments = [(sx, sy, ex, ey)]
    if posed is not None:
        pts = np.asarray(posed, float).reshape(-1, 2).tolist()
        segments += [(*a, *b) for a, b in itertools.pairwise(pts)]
    rows = np.asarray(people, float)
    rows = rows.reshape(len(rows), -1) if rows.size else np.zeros((0, 2))
    return bool(segments_clear(np.ascontiguousarray(rows), np.array(segments, float),
                               np.full(len(rows), float(need)), float(lead_time)))

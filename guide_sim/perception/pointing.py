"""The executed pointing gesture as an observer reads it: the ray, its error, where it lands.

**The ray.** An arm points when it is raised (its finger axis at least
``PerceptionParams.raised_angle`` from hanging straight down). Its ray starts at the index
fingertip and runs along the hand's pointing axis: the distal end of the arm-finger line that
observers extrapolate (Herbort & Kunde 2016, "Spatial (mis-)interpretation of pointing gestures
to distal referents", J. Exp. Psychol. Hum. Percept. Perform. 42(1):78-89). The distal end
rather than the shoulder: occluding the upper arm (shoulder to elbow) does not lower observers'
accuracy (Bangerter & Oppenheimer 2006, Gesture 6(1):85-102, experiment 3), and the robot's
arm bends at the elbow and the wrist, so its shoulder-fingertip line is not where it points
(6-13 deg off its finger axis, median, in closed-loop trials); the pointing IK aligns exactly
this axis with fingertip -> target, so the robot's own aim and the observer's reading are the
same line when the robot points well.

**The reading.** The observer turns the ray by its own error (a bias of its own plus a fresh
error per reading, in azimuth and elevation: :class:`ObserverError`) and takes the first
surface the turned ray meets: a board's panel (then it reads the board), the floor, or a wall
of the hall (:func:`ray_hit`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from guide_sim.perception.bodies import PosedArm, PosedBodies
from guide_sim.perception.rays import Ray, angle
from guide_sim.scene import Scene

__all__ = ["Hit", "ObserverError", "Ray", "angle", "arm_ray", "pointing_arm", "raised",
           "ray_error", "ray_hit", "turned"]


@dataclass(frozen=True)
class Hit:
    """Where a ray lands: ``xyz`` (3,) [m] on ``surface`` ("board", "floor" or "wall"),
    ``board`` the board's name when it is one."""

    xyz: np.ndarray
    surface: str
    board: str | None = None


def arm_ray(arm: PosedArm) -> Ray:
    """The arm's pointing ray: from the fingertip along the hand's pointing axis."""
    return arm.ray


def raised(arm: PosedArm, raised_angle: float) -> bool:
    """Whether the arm is raised to point: its finger axis ``raised_angle`` [rad] or more from
    hanging straight down."""
    return arm.from_down >= raised_angle


def pointing_arm(bodies: PosedBodies, raised_angle: float) -> PosedArm | None:
    """The arm seen pointing: the raised one (the higher if both are), else None."""
    up = [a for a in bodies.arms if raised(a, raised_angle)]
    if not up:
        return None
    return max(up, key=lambda a: a.from_down)


def ray_error(ray: Ray, target_xyz: np.ndarray) -> float:
    """The angle [rad] between the ray and the line from its origin to ``target_xyz``."""
    return angle(ray.direction, np.asarray(target_xyz, float) - ray.origin)


def turned(direction: np.ndarray, d_azimuth: float, d_elevation: float) -> np.ndarray:
    """A unit direction (3,) turned by ``d_azimuth`` [rad] about the vertical and raised by
    ``d_elevation`` [rad] (elevation clipped within +-89.9 deg)."""
    d = np.asarray(direction, float)
    az = math.atan2(d[1], d[0]) + d_azimuth
    el = math.atan2(d[2], math.hypot(d[0], d[1])) + d_elevation
    el = max(-math.radians(89.9), min(math.radians(89.9), el))
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


class ObserverError:
    """One observer's misreading of pointing gestures: a bias of its own (azimuth,
    elevation) drawn once, and a fresh error per reading, both normal (spreads
    ``bias_sd``, ``noise_sd`` [rad]), from the observer's own generator."""

    def __init__(self, rng: np.random.Generator, bias_sd: float, noise_sd: float) -> None:
        self.rng = rng
        self.noise_sd = noise_sd
        self.bias = rng.normal(0.0, 1.0, 2) * bias_sd
        """(azimuth, elevation) [rad] this observer adds to every reading."""

    def read(self, ray: Ray, *, noise: bool = True) -> Ray:
        """The ray as this observer reads it (``noise`` False: its bias alone)."""
        err = self.bias + (self.rng.normal(0.0, 1.0, 2) * self.noise_sd if noise else 0.0)
        return Ray(ray.origin, turned(ray.direction, float(err[0]), float(err[1])))


def _board_hit(ray: Ray, scene: Scene) -> tuple[float, str] | None:
    """(distance along the ray, board name) of the nearest board panel the ray crosses."""
    hall, best = scene.hall, None
    for b in scene.boards:
        yaw = b.facing_yaw
        normal = np.array([math.cos(yaw), math.sin(yaw), 0.0])
        denom = float(ray.direction @ normal)
        if abs(denom) < 1e-9:
            continue
        centre = b.panel_center(hall)
        t = float((centre - ray.origin) @ normal) / denom
        if t <= 0.0:
            continue
        p = ray.at(t)
        along = np.array([-math.sin(yaw), math.cos(yaw), 0.0])
        if (abs(float((p - centre) @ along)) <= hall.board_width / 2
                and abs(p[2] - centre[2]) <= hall.board_height / 2
                and (best is None or t < best[0])):
            best = (t, b.name)
    return best


def _wall_distance(ray: Ray, size: tuple[float, float]) -> float:
    """Distance along the ray to where its ground track leaves the hall (inf: never)."""
    t = math.inf
    for axis, extent in enumerate(size):
        d = float(ray.direction[axis])
        if d > 1e-12:
            t = min(t, (extent - float(ray.origin[axis])) / d)
        elif d < -1e-12:
            t = min(t, -float(ray.origin[axis]) / d)
    return max(t, 0.0)


def ray_hit(ray: Ray, scene: Scene) -> Hit:
    """The first of a board panel, the floor and the hall's walls the ray meets."""
    t_floor = -float(ray.origin[2]) / float(ray.direction[2]) if ray.direction[2] < -1e-12 \
        else math.inf
    t_wall = _wall_distance(ray, scene.hall_size)
    board = _board_hit(ray, scene)
    if board is not None and board[0] <= min(t_floor, t_wall):
        return Hit(ray.at(board[0]), "board", board[1])
    if t_floor <= t_wall:
        p = ray.at(t_floor)
        p[2] = 0.0
        return Hit(p, "floor")
    if math.isinf(t_wall):  # straight up or down inside the hall: where it stands
        return Hit(np.array([ray.origin[0], ray.origin[1], 0.0]), "floor")
    return Hit(ray.at(t_wall), "wall")

"""What one visitor perceives of the robot at one of its decisions: :class:`Perceiver`.

From the posed bodies (guide_sim.perception.bodies), the sentence the robot is saying and the
point its gesture is meant for, a visitor perceives:

- **sight**: the robot in line of sight (the layout's: obstacles at least 1.3 m high block
  it, and so does a bystander's body, a disc of the visitor's radius that the line from the
  visitor to the robot crosses: a person stands taller than the robot's 1.3 m), within
  ``sight_distance``, and, while the visitor walks, within its ``field_of_view``
  of its walking direction; a visitor standing still looks around, and one that hears the
  robot speak turns to it (any direction);
- **hearing**: the sentence, when its speaker is within ``hearing_distance`` of the visitor's
  eyes;
- **a pointing gesture**, when it sees the robot and an arm is raised: the executed ray
  (guide_sim.perception.pointing), its error against the point it is meant for, whether the
  head looks along it or at the visitor, and the *perceived* target, where the ray read with
  this visitor's error (bias and noise) lands;
- the gesture's **quality** q in [0, 1] (:func:`pointing_quality`): 1 when the executed ray
  is within ``pointing_tolerance`` of its target, tolerance / error beyond; 0 without a seen
  gesture.

The point a gesture is meant for grades the gesture (q) and is never what a visitor walks to:
that is the perceived target.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from guide_sim.perception.bodies import PosedBodies
from guide_sim.perception.params import PerceptionParams
from guide_sim.perception.pointing import (
    Hit,
    ObserverError,
    Ray,
    angle,
    arm_ray,
    pointing_arm,
    ray_error,
    ray_hit,
)
from guide_sim.perception.rays import norm
from guide_sim.scene import Scene


@dataclass(frozen=True)
class PointingPercept:
    """A pointing gesture as one visitor perceives it.

    Attributes:
        side: The arm that points.
        ray: The executed ray (fingertip, pointing axis).
        error: Angle [rad] between the ray and the point the gesture is meant for (None:
            it is meant for nothing, e.g. an arm still raised while the robot leads).
        gaze_along_ray: Angle [rad] between the robot's gaze and the ray ...
        gaze_at_visitor: ... and between its gaze and the line to the visitor's eyes.
        perceived: Where the ray, read with this visitor's error, lands: the target it
            perceives (a board when ``perceived.board`` is set; None: not read).
        ideal: The gesture is an ideal robot's (a kinematic trial): executed perfectly.
    """

    side: str
    ray: Ray
    error: float | None
    gaze_along_ray: float
    gaze_at_visitor: float
    perceived: Hit | None
    ideal: bool = False


@dataclass(frozen=True)
class Percept:
    """What a visitor perceives of the robot at a decision.

    Attributes:
        robot_xy: (2,) where the robot's base is [m].
        distance: From the visitor's centre to the robot's [m].
        line_of_sight: No obstacle and no bystander blocks the view between them.
        robot_seen: The robot is seen (line of sight, distance and field of view).
        heard: The sentence heard (None: silence, or out of earshot).
        pointing: The pointing gesture seen (None: none seen).
    """

    robot_xy: np.ndarray
    distance: float
    line_of_sight: bool
    robot_seen: bool
    heard: str | None
    pointing: PointingPercept | None


def pointing_quality(percept: Percept | None, tolerance: float) -> float:
    """q in [0, 1]: 1 for a seen gesture within ``tolerance`` [rad] of its target,
    ``tolerance / error`` beyond, 0 when no gesture meant for a target is seen."""
    if percept is None or percept.pointing is None or percept.pointing.error is None:
        return 0.0
    err = percept.pointing.error
    return 1.0 if err <= tolerance else tolerance / err


def blocked_by_bodies(a_xy: np.ndarray, b_xy: np.ndarray, centers_xy: np.ndarray,
                      radius: float) -> bool:
    """Whether the segment from ``a_xy`` to ``b_xy`` [m] crosses a disc of ``radius`` [m]
    about any of ``centers_xy`` (n, 2)."""
    c = np.asarray(centers_xy, float).reshape(-1, 2)
    if not len(c):
        return False
    a, b = np.asarray(a_xy, float), np.asarray(b_xy, float)
    d = b - a
    s = np.clip((c - a) @ d / max(float(d @ d), 1e-12), 0.0, 1.0)
    gap = np.linalg.norm(a + s[:, None] * d[None] - c, axis=1)
    return bool((gap < radius).any())


def in_view(visitor_xy: np.ndarray, heading: float | None, point_xy: np.ndarray,
            field_of_view: float) -> bool:
    """Whether ``point_xy`` is within the field of view around ``heading`` [rad] (None: the
    visitor stands and looks around)."""
    d = np.asarray(point_xy, float) - np.asarray(visitor_xy, float)
    if heading is None or float(np.hypot(*d)) < 1e-6:
        return True
    off = abs((math.atan2(d[1], d[0]) - heading + math.pi) % (2 * math.pi) - math.pi)
    return off <= field_of_view / 2


class Perceiver:
    """One visitor's perception: its parameters, its eye height and its own observer error,
    drawn from a stream of the trial seed that nothing else draws from.

    Args:
        scene: The hall (walls, obstacles, boards).
        params: What and how far it perceives.
        eye_height: Height [m] of the visitor's eyes.
        seed: The trial seed.
    """

    def __init__(self, scene: Scene, params: PerceptionParams, eye_height: float,
                 seed: int) -> None:
        self.scene, self.params, self.eye_height = scene, params, eye_height
        rng = np.random.default_rng(np.random.SeedSequence([seed, 0x9E2C]))
        self.observer = ObserverError(rng, params.observer_bias_sd, params.observer_noise_sd)
        self._last_ray: tuple[float, np.ndarray] | None = None

    def eye(self, visitor_xy: np.ndarray) -> np.ndarray:
        return np.array([visitor_xy[0], visitor_xy[1], self.eye_height])

    def perceive(self, bodies: PosedBodies, *, heading: float | None,
                 utterance: str | None = None, aim_xyz: np.ndarray | None = None,
                 read: bool = True) -> Percept:
        """What the visitor perceives of ``bodies`` while walking along ``heading`` [rad]
        (None: standing), the robot saying ``utterance``, its gesture meant for
        ``aim_xyz`` [m] (None: for nothing). A gesture seen is read (``read`` False: not, the
        perceived target None), drawing one reading error."""
        p = self.params
        visitor, robot = np.asarray(bodies.visitor_xy, float), np.asarray(bodies.robot_xy, float)
        eye = self.eye(visitor)
        distance = norm(robot - visitor)
        (vx, vy), (rx, ry) = visitor.tolist(), robot.tolist()
        los = self.scene.layout.line_of_sight_xy(vx, vy, rx, ry) and not blocked_by_bodies(
            visitor, robot, bodies.bystanders_xy, self.scene.layout.human_radius)
        heard = utterance if utterance and norm(
            np.asarray(bodies.speaker_xyz, float) - eye) <= p.hearing_distance \
            else None
        seen = los and distance <= p.sight_distance and (
            heard is not None or in_view(visitor, heading, robot, p.field_of_view))
        pointing = self._pointing(bodies, eye, aim_xyz, read) if seen else None
        return Percept(robot, distance, los, seen, heard, pointing)

    def arm_motion(self, bodies: PosedBodies) -> str | None:
        """How a raised arm moves: "held" when its ray turned slower than ``held_speed``
        since the previous call, one control period before, else "moving"; None without a
        raised arm (a gap between calls starts over: "moving"). Called every control period
        while a gesture is watched."""
        arm = pointing_arm(bodies, self.params.raised_angle)
        last, self._last_ray = self._last_ray, (
            None if arm is None else (bodies.time, arm_ray(arm).direction))
        if self._last_ray is None:
            return None
        if last is None or not 0.0 < bodies.time - last[0] < 0.1:
            return "moving"
        rate = angle(self._last_ray[1], last[1]) / (bodies.time - last[0])
        return "held" if rate < self.params.held_speed else "moving"

    def _pointing(self, bodies: PosedBodies, eye: np.ndarray, aim_xyz: np.ndarray | None,
                  read: bool) -> PointingPercept | None:
        arm = pointing_arm(bodies, self.params.raised_angle)
        if arm is None:
            return None
        ray = arm_ray(arm)
        error = None if aim_xyz is None else ray_error(ray, aim_xyz)
        gaze = np.asarray(bodies.gaze_axis, float)
        head = np.asarray(bodies.head_xyz, float)
        return PointingPercept(arm.side, ray, error, angle(gaze, ray.direction),
                               angle(gaze, eye - head), self.reading(ray) if read else None,
                               bodies.ideal)

    def reading(self, ray: Ray, *, noise: bool = True) -> Hit:
        """Where ``ray`` lands as this visitor reads it (``noise`` False: with its bias
        alone, drawing nothing: what a recording shows every tick)."""
        return ray_hit(self.observer.read(ray, noise=noise), self.scene)

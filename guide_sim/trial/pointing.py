"""How well the robot's arm points in a trial: the executed ray against its aim, every control
period of a step in which an arm gestures (summary fields ``pointing_error_deg``,
``pointing_within_5deg``, ``gesture_onset_s``; docs/metrics.md).

A step's gesture has its *onset* at the first control period in which the executed ray
(guide_sim.perception.pointing: the fingertip along the finger axis, of the arm closer to the
aim) is within 5 deg of the aim; its *hold* runs from the onset to the end of the step. A step
whose arm never gets within 5 deg counts with the whole step as its onset and holds nothing.
Kinematic trials simulate no arm (their ideal robot's gestures are exact): nothing is
measured there.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from guide_sim.perception.bodies import PosedBodies
from guide_sim.perception.pointing import Ray, arm_ray, ray_error

WITHIN_DEG = 5.0
"""The tolerance of ``pointing_within_5deg`` and of the onset [deg] (issue 19's target)."""


@dataclass(frozen=True)
class PointingSample:
    """One control period of a gesture: the executed ray and its error against the aim.

    Attributes:
        time: Simulated time [s].
        since_start: Time since the step started [s].
        error_deg: Angle [deg] between the executed ray and the line to the aim.
        ray: The executed ray (of the arm closer to the aim).
        aim_xyz: (3,) the point the gesture is meant for [m].
    """

    time: float
    since_start: float
    error_deg: float
    ray: Ray
    aim_xyz: np.ndarray


def first_min(values: list[float]) -> int:
    """``np.argmin(values)`` of a short list of floats without an array: the first NaN, else
    the first smallest."""
    best = 0
    for i, v in enumerate(values):
        if v != v:
            return i
        if v < values[best]:
            best = i
    return best


class PointingMonitor:
    """The errors of every gesture step's control periods, and the step's onset."""

    def __init__(self) -> None:
        self.hold_errors: list[float] = []
        """Errors [deg] of every control period of every hold."""
        self.onsets: list[float] = []
        """Each gesture step's onset [s] after the step started."""
        self._aim: np.ndarray | None = None
        self._start = 0.0
        self._onset: float | None = None
        self._last = 0.0
        self._measured = False

    @property
    def active(self) -> bool:
        """A gesture step is under way."""
        return self._aim is not None

    def start_step(self, time: float, aim_xyz: np.ndarray | None) -> None:
        """A new step at ``time`` [s], its arm gesturing at ``aim_xyz`` (None: no gesture)."""
        self._finish()
        self._aim = None if aim_xyz is None else np.asarray(aim_xyz, float)
        self._start = self._last = time
        self._onset = None
        self._measured = False

    def tick(self, bodies: PosedBodies) -> PointingSample | None:
        """Measure one control period (None outside gesture steps, and for ideal bodies)."""
        if self._aim is None or bodies.ideal:
            return None
        rays = [arm_ray(a) for a in bodies.arms]
        errors = [math.degrees(ray_error(r, self._aim)) for r in rays]
        i = first_min(errors)
        t = bodies.time
        self._last, self._measured = t, True
        if self._onset is None and errors[i] <= WITHIN_DEG:
            self._onset = t - self._start
        if self._onset is not None:
            self.hold_errors.append(errors[i])
        return PointingSample(t, t - self._start, errors[i], rays[i], self._aim)

    def _finish(self) -> None:
        if self._aim is not None and self._measured:
            self.onsets.append(self._onset if self._onset is not None
                               else self._last - self._start)
        self._aim = None

    def summary(self) -> dict[str, dict[str, float] | float | None]:
        """The summary's ``pointing_error_deg``, ``pointing_within_5deg``, ``gesture_onset_s``
        (null where nothing was measured); ends the step under way."""
        self._finish()
        held = np.array(self.hold_errors)
        onsets = np.array(self.onsets)
        return {
            "pointing_error_deg": None if not held.size else {
                "mean": float(held.mean()), "p90": float(np.percentile(held, 90))},
            "pointing_within_5deg": None if not held.size else float(
                np.mean(held <= WITHIN_DEG)),
            "gesture_onset_s": None if not onsets.size else {
                "mean": float(onsets.mean()), "max": float(onsets.max())},
        }

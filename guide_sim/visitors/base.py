"""What every simulated visitor offers the closed loop, and what the world shows it of the
robot (what it perceives of that is its perception's to say: guide_sim.perception)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from guide_sim.perception.bodies import PosedBodies
from guide_sim.perception.percept import Perceiver, Percept
from planner.behaviors import Behavior


@dataclass(frozen=True)
class RobotCue:
    """What the world shows the visitor of the robot at a decision step.

    A visitor acts on what it perceives of this (its :class:`Perceiver` reads the posed
    bodies, the speech within earshot and the executed gesture), never on the planner's
    command: a gesture the arm does not execute, or executes badly, is perceived as it is.

    Attributes:
        position_xy: (2,) where the robot is visibly heading this step [m] (the end of its
            step at the behavior's speed).
        behavior: The configured record of the behavior the robot's body executes: how
            strongly it conveys the destination when it is perceived (xi), its sample radius
            and its execution kind (how the body moves), as the trial's configuration defines
            it, whatever numbers a guide's Command carries.
        bodies: The posed bodies at the decision.
        utterance: The sentence of the robot's current gesture (said at its start; None:
            silent); heard only within earshot.
        aim_xyz: (3,) the point the robot's gesture is meant for [m] (None: none): it grades
            the executed gesture, and is never where a visitor walks (that is the perceived
            target).
    """

    position_xy: np.ndarray
    behavior: Behavior
    bodies: PosedBodies
    utterance: str | None = None
    aim_xyz: np.ndarray | None = None


class Visitor(Protocol):
    """A simulated visitor: once per decision period where to walk next, and optionally a
    finer steering command every control period (a pedestrian model's own dynamics).

    Attributes:
        perceiver: Its perception (its own observer error); a recording reads the executed
            gesture through it.
        percept: What it perceived at its last decision (None: nothing yet, or no robot).
        sampled: The person the trial drew for it, by name (the summary's
            ``visitor_sample``; None: it draws no person).
    """

    perceiver: Perceiver
    percept: Percept | None
    sampled: dict[str, float] | None

    def decide(self, visitor_xy: np.ndarray, cue: RobotCue | None) -> np.ndarray:
        """Target position (2,) [m] to reach by the end of the period, from the visitor's
        measured position and what the world shows it of the robot (None: no robot)."""

    def reconsider(self, visitor_xy: np.ndarray, cue: RobotCue, remaining: float
                   ) -> np.ndarray | None:
        """Every control period of a step in which an arm gestures, what the world shows of
        the robot now: a gesture the visitor could not perceive at its decision (the arm starts
        to move with the step) may change its mind; a new target (2,) [m] for the
        ``remaining`` [s] of the step, or None to keep to its decision. A visitor may say
        when it would not (:func:`watches`)."""

    def steer(self, sim_time: float, visitor_xy: np.ndarray, robot_xy: np.ndarray
              ) -> tuple[np.ndarray, float] | None:
        """(target (2,) [m], speed [m/s]) for this control period, or None to keep walking to
        the period's target."""


def watches(visitor: Visitor) -> bool:
    """Whether ``visitor`` still watches the gesture of its step: its optional ``watching``
    (False: its ``reconsider`` would keep to its decision whatever it is shown, so the loop
    builds no cue for it); a visitor without one is shown every control period."""
    return bool(getattr(visitor, "watching", True))

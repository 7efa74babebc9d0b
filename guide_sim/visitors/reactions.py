"""How the visitors react to a behavior of each execution kind: the sets of reactions a kind
names.

:data:`REACTIONS` lists the sets by name; an execution kind (planner.behaviors.KINDS) names
its set (``ExecutionKind.reactions``), and :func:`reactions_of` finds the set of a kind: what
the model visitor (guide_sim.visitors.model_visitor) makes of it, the perceived quality q in
[0, 1] that scales the behavior's xi, and how the independent visitor
(guide_sim.visitors.pedestrian) reacts to it. A kind that reacts as another names that set;
a kind whose set is not listed counts for the model visitor while the robot is seen and leads
the independent one nowhere (it keeps to what it was doing). A new way of reacting is its line
here (or ``REACTIONS.register(name, Reactions(...))`` at run time).

- ``led`` (leading's kind, ``drive``): q = 1 while the robot is seen; the independent visitor
  follows a robot that drives ahead.
- ``shown`` (pointing's, ``drive-then-gesture``): q of the seen gesture; the independent
  visitor goes where it perceives the robot to point.
- ``called-over`` (beckoning's, ``drive-then-beckon``): a call is seen (the robot in sight)
  or heard (within earshot): q = 1 when it is, else 0 (a kinematic trial's ideal robot is
  perceived the same way, exactly); the independent visitor takes the robot as its leader
  again (``IndependentPedestrian.acquire_leader``) and the board it hears named becomes its
  intended one.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from guide_sim.perception.params import PerceptionParams
from guide_sim.perception.percept import Percept, pointing_quality
from planner.behaviors import KINDS
from planner.registry import Registry


class Pedestrian(Protocol):
    """What a reaction uses of the independent visitor
    (guide_sim.visitors.pedestrian.IndependentPedestrian): named here, so that this module
    does not import the visitor that imports it."""

    intended: int

    def _led(self, xy: np.ndarray, robot: np.ndarray, percept: Percept) -> bool: ...

    def _shown(self, xy: np.ndarray, robot: np.ndarray, percept: Percept) -> bool: ...

    def named_board(self, sentence: str | None) -> int | None: ...

    def acquire_leader(self, percept: Percept) -> bool: ...

Quality = Callable[[Percept, PerceptionParams], float]
"""(what the model visitor perceives, its perception's parameters) -> q in [0, 1]."""

Reaction = Callable[[Pedestrian, np.ndarray, np.ndarray, Percept], bool]
"""(pedestrian, its position, where the robot is visibly heading, what it perceives) ->
whether its waypoint is new. A reaction calls the pedestrian's leader bookkeeping
(``_track_leader``) or its ``acquire_leader`` itself."""


def seen_quality(percept: Percept, params: PerceptionParams) -> float:
    """A behavior that shows the destination by where the robot goes (leading): q = 1 while
    the robot is seen (line of sight, distance, field of view while the visitor walks), else
    0: a visitor walking away from a robot behind it is not led by it. A leading robot waiting
    ahead (APF holds back when it is far ahead) still shows the way by where it stands."""
    return 1.0 if percept.robot_seen else 0.0


def gesture_quality(percept: Percept, params: PerceptionParams) -> float:
    """A pointing behavior: q of its seen gesture (guide_sim.perception.pointing_quality); 0
    while no gesture is seen (an arm at rest, or still on its way up)."""
    return pointing_quality(percept, params.pointing_tolerance)


def call_quality(percept: Percept, params: PerceptionParams) -> float:
    """q of a call for the model visitor: 1 when the robot is seen or its call heard, else 0."""
    return 1.0 if percept.robot_seen or percept.heard is not None else 0.0


def led(pedestrian: Pedestrian, xy: np.ndarray, robot: np.ndarray,
        percept: Percept) -> bool:
    """It follows a robot that drives ahead of it."""
    return pedestrian._led(xy, robot, percept)


def shown(pedestrian: Pedestrian, xy: np.ndarray, robot: np.ndarray,
          percept: Percept) -> bool:
    """It goes where it perceives a pointing robot to show."""
    return pedestrian._shown(xy, robot, percept)


def called_over(pedestrian: Pedestrian, xy: np.ndarray, robot: np.ndarray,
                percept: Percept) -> bool:
    """The independent visitor called over takes the robot as its leader again; the board
    the call names, heard, becomes its intended one."""
    named = pedestrian.named_board(percept.heard)
    if named is not None:
        pedestrian.intended = named
    return pedestrian.acquire_leader(percept)


@dataclass(frozen=True)
class Reactions:
    """How the visitors react to a behavior of one execution kind.

    Attributes:
        quality: The model visitor's perceived quality q of it.
        independent: The independent visitor's reaction (None: it leads nowhere).
        watched: The independent visitor keeps watching a gesture of it it has not seen yet
            (and reconsiders when it does).
    """

    quality: Quality = seen_quality
    independent: Reaction | None = None
    watched: bool = False


UNDECLARED = Reactions()
"""The reactions to a kind whose set is not listed: seen while the robot is, leading
nowhere."""

REACTIONS: Registry[Reactions] = Registry("set of reactions", {
    "led": Reactions(seen_quality, led),
    "shown": Reactions(gesture_quality, shown, watched=True),
    "called-over": Reactions(call_quality, called_over),
})
"""The visitors' sets of reactions, by the name an execution kind gives."""


def reactions_of(kind: str) -> Reactions:
    """The visitors' reactions to a behavior of execution kind ``kind`` (the set it names;
    UNDECLARED for a kind not registered or a set not listed)."""
    declared = KINDS.get(kind, None)
    return UNDECLARED if declared is None else REACTIONS.get(declared.reactions, UNDECLARED)

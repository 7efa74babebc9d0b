"""Guiding behaviors as named records of an execution kind: adding one is a record and its
line in the built-in list, not a new code path.

A :class:`Behavior` carries what the prediction model and the search need (the legibility gain
xi, the sample arc's radius, the base's speed, the room it needs) and the name of its
execution kind: how the robot carries it out, ``drive`` (the base drives to the commanded
spot), ``drive-then-gesture`` (it drives there, stops, points, looks at the visitor and
speaks) or ``drive-then-beckon`` (it stops, turns to the visitor, waves it over and calls).

An :class:`ExecutionKind` declares a kind once, whole: its executor in the trial layer (an
entry point, ``package.module:Class``, which the trial layer imports: this package never
does), the visitors' reactions to it (the name of a set in
guide_sim/visitors/reactions.py, so a kind that reacts as another names that set) and what
the planner's own visitor model reads of it (whether it raises an arm, whether its gesture
shows the way). This file lists the built-in kinds (:data:`KINDS`) and behaviors
(:data:`BEHAVIORS`); a trial configuration's behavior set (configuration keys
``behaviors.<name>.*``) is the built-in behaviors unless it is given others, so what has been
registered at run time never changes a configuration's digest.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass

from planner.params import Checked, ParameterError, param
from planner.registry import Registry

DRIVE = "drive"
"""Execution kind: drive the base to the commanded spot, arms at rest, silent."""
DRIVE_THEN_GESTURE = "drive-then-gesture"
"""Execution kind: drive to the spot (no further than a step at the behavior's speed), stop,
point at the command's target with the arm on its side, look at the visitor and speak."""
BECKON = "drive-then-beckon"
"""Execution kind: drive to the spot (no further than a step at the behavior's speed), stop,
turn to the visitor, beckon with the arm on its side, look at it and call it over."""

@dataclass(frozen=True)
class ExecutionKind:
    """How the robot carries out behaviors of one kind, declared once.

    Attributes:
        name: The kind's name (a behavior's ``kind``).
        executor: Its executor, ``package.module:Class`` (a class with ``cls(context)``,
            ``start(plant, cmd) -> Execution`` and ``tick(plant)``: guide_sim.trial.execution),
            imported by the trial layer when a trial first executes the kind.
        reactions: The visitors' reactions to it: the name of a set of
            guide_sim.visitors.reactions.REACTIONS (a name without a set: seen while the
            robot is, leading the independent visitor nowhere).
        gestures: Whether it raises an arm and speaks (the adaptive planner's model: the
            gesture is readable only once the arm is up, and it is heard within earshot).
        shows_way: Whether a gesture of it that the visitor perceives shows it the way (a
            follower then walks that way as the paper's walker does; another gesture calls it
            to follow).
    """

    name: str
    executor: str
    reactions: str
    gestures: bool = False
    shows_way: bool = False


KINDS: Registry[ExecutionKind] = Registry("execution kind", {
    DRIVE: ExecutionKind(DRIVE, "guide_sim.trial.execution:DriveExecutor", reactions="led"),
    DRIVE_THEN_GESTURE: ExecutionKind(
        DRIVE_THEN_GESTURE, "guide_sim.trial.execution:DriveThenGestureExecutor",
        reactions="shown", gestures=True, shows_way=True),
    BECKON: ExecutionKind(BECKON, "guide_sim.trial.beckoning:BeckoningExecutor",
                          reactions="called-over", gestures=True),
})
"""The execution kinds a behavior may name; a new kind is its line here (or
``KINDS.register(name, ExecutionKind(...))`` at run time) and its executor's file."""


def execution_kinds() -> frozenset[str]:
    """The execution kinds a behavior may name."""
    return frozenset(KINDS)


@dataclass(frozen=True)
class Behavior(Checked):
    """A robot guiding behavior.

    Attributes:
        name: Identifier used in plans, logs and summaries.
        legibility_gain: The paper's xi (> 1): how strongly the behavior conveys the
            destination.
        sample_radius: Radius [m] of the behavior's sample arc around the visitor (Fig. 3).
        speed: Robot base speed limit [m/s] while executing the behavior (the shipped base
            drives at up to 1.5 m/s; its velocity actuators clip at that).
        kind: How the robot executes it: ``drive``, ``drive-then-gesture`` or
            ``drive-then-beckon``, or a kind registered with its executor.
        clearance: Free space [m] the robot needs around its base centre at the behavior's
            positions (its base, or its reach with an arm out).
    """

    name: str = param("behavior")
    legibility_gain: float = param(2.0, 1.0, 100.0, low_open=True)
    sample_radius: float = param(3.0, 0.0, 20.0, low_open=True, unit="m")
    speed: float = param(1.5, 0.0, 5.0, low_open=True, unit="m/s")
    kind: str = param(DRIVE, choices=execution_kinds)
    clearance: float = param(0.35, 0.0, 5.0, unit="m")


LEADING = Behavior("leading", legibility_gain=2.0, sample_radius=3.0, speed=1.5, kind=DRIVE)
"""Leading guide: navigation only, ahead of the visitor (xi = 2, paper section IV-A)."""

POINTING = Behavior("pointing", legibility_gain=4.0, sample_radius=2.2, speed=0.6,
                    kind=DRIVE_THEN_GESTURE, clearance=1.0)
"""Pointing guide: speech and an arm gesture, closer to the visitor (xi = 4)."""

BECKONING = Behavior("beckoning", legibility_gain=4.0, sample_radius=3.6, speed=0.6,
                     kind=BECKON, clearance=1.0)
"""Beckoning guide: stop, turn, wave the visitor over and call it ("Please follow me to board
C."; xi = 4, radius 3.6 m). The paper closes asking for "more types of guiding behaviors";
beckoning is the first added, and the example of adding one (docs/architecture.md). In the
prediction model it is a behavior like the other two: its legibility factor kappa raises the
destination goal and the modality-impact fan about the visitor -> robot line
(planner.prediction) -- a visitor called over walks towards the robot. Its values
(docs/paper-reading.md says where each comes from):

- xi = 4: the paper's pointing value. A call is speech plus an arm gesture addressed to the
  visitor, as pointing is; the paper gives no value of its own for it.
- sample radius 3.6 m: the far limit of Hall's social zone (Hall 1966, 12 ft; the metrics'
  ``d_social``): a robot that calls stands ahead, where a visitor lagging behind still counts
  it as addressing it, beyond the pointing arc (2.2 m) and the leading one (3.0 m).
- speed 0.6 m/s and clearance 1 m: the pointing values (it drives to its spot as a pointing
  step does, and it needs room for the arm).

The guides that search over it name it (``mcts-beckoning``), ``mcts`` keeps the paper's two."""

BEHAVIORS: Registry[Behavior] = Registry("behavior", {
    LEADING.name: LEADING,
    POINTING.name: POINTING,
    BECKONING.name: BECKONING,
})
"""The built-in behaviors, in order; ``BEHAVIORS.register(b.name, b)`` adds one at run time
(a configuration holds it when built with ``BehaviorSet.registered()``)."""


@dataclass(frozen=True, eq=True)
class BehaviorSet(Mapping[str, Behavior]):
    """The behaviors of a trial configuration by name (keys ``behaviors.<name>.*``); default:
    the built-in behaviors (:data:`BEHAVIORS`' built-ins, whatever has been registered since).
    ``behaviors["pointing"]`` or ``behaviors.pointing``."""

    members: tuple[Behavior, ...] = ()

    def __post_init__(self) -> None:
        if not self.members:
            object.__setattr__(self, "members",
                               tuple(BEHAVIORS[n] for n in BEHAVIORS.builtin()))
        names = [b.name for b in self.members]
        for b in self.members:
            if not isinstance(b, Behavior):
                raise ParameterError("behaviors", b, "Behavior records")
            if names.count(b.name) > 1:
                raise ParameterError(f"{b.name}.name", b.name, "a name no other behavior has")

    def __getitem__(self, name: str) -> Behavior:
        for b in self.members:
            if b.name == name:
                return b
        raise KeyError(name)

    def __getattr__(self, name: str) -> Behavior:
        if name.startswith("_") or name == "members":
            raise AttributeError(name)
        try:
            return self[name]
        except KeyError:
            raise AttributeError(name) from None

    def __iter__(self) -> Iterator[str]:
        return iter(b.name for b in self.members)

    def __len__(self) -> int:
        return len(self.members)

    def __hash__(self) -> int:
        return hash(self.members)

    @classmethod
    def registered(cls) -> BehaviorSet:
        """Every behavior of :data:`BEHAVIORS`, the ones registered at run time included."""
        return cls(BEHAVIORS.values())

    def all(self) -> tuple[Behavior, ...]:
        """The behaviors in order."""
        return self.members

    def replace(self, name: str, behavior: Behavior) -> BehaviorSet:
        """The set with ``name``'s record replaced by ``behavior``."""
        return BehaviorSet(tuple(behavior if b.name == name else b for b in self.members))

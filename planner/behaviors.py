"""Guiding behaviors as named records of an execution kind: adding one is a record and its
registration, not a new code path.

A :class:`Behavior` carries what the prediction model and the search need (the legibility gain
xi, the sample arc's radius, the base's speed, the room it needs) and the name of its
execution kind: how the robot carries it out, ``drive`` (the base drives to the commanded
spot) or ``drive-then-gesture`` (it drives there, stops, points, looks at the visitor and
speaks). Each kind has one executor in guide_sim/trial/execution.py; a new way of moving is a
new executor registered under a new kind (``register_kind`` here, done by the executor's
registration). The registered behaviors make the trial configuration's behavior set
(configuration keys ``behaviors.<name>.*``).
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass

from planner.params import Checked, ParameterError, param

DRIVE = "drive"
"""Execution kind: drive the base to the commanded spot, arms at rest, silent."""
DRIVE_THEN_GESTURE = "drive-then-gesture"
"""Execution kind: drive to the spot (no further than a step at the behavior's speed), stop,
point at the command's target with the arm on its side, look at the visitor and speak."""

_KINDS: set[str] = {DRIVE, DRIVE_THEN_GESTURE}


def execution_kinds() -> frozenset[str]:
    """The execution kinds a behavior may name (each has an executor in the trial layer)."""
    return frozenset(_KINDS)


def register_kind(kind: str) -> None:
    """Accept ``kind`` as a behavior's execution kind (the trial layer's executor
    registration calls this)."""
    if not kind or not all(c.isalnum() or c == "-" for c in kind):
        raise ValueError(f"execution kind {kind!r}: letters, digits and '-' only")
    _KINDS.add(kind)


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
            ``drive-then-beckon`` (planner/beckoning.py), or a kind registered with its
            executor.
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

_REGISTERED: dict[str, Behavior] = {}


def register_behavior(behavior: Behavior) -> Behavior:
    """Add ``behavior`` to the behaviors every trial configuration made from now on holds
    (``behaviors.<name>.*``); a guide searches over the ones it names (``mcts`` the paper's
    two, ``mcts-beckoning`` beckoning as well)."""
    if behavior.name in _REGISTERED and _REGISTERED[behavior.name] != behavior:
        raise ValueError(f"behavior {behavior.name!r} is already registered")
    _REGISTERED[behavior.name] = behavior
    return behavior


def unregister_behavior(name: str) -> None:
    """Remove a registered behavior (tests; the built-in ones stay)."""
    if name in (LEADING.name, POINTING.name):
        raise ValueError(f"behavior {name!r} is built in")
    _REGISTERED.pop(name, None)


register_behavior(LEADING)
register_behavior(POINTING)


def registered_behaviors() -> tuple[Behavior, ...]:
    """Every registered behavior, in registration order (leading, pointing, ...)."""
    return tuple(_REGISTERED.values())


@dataclass(frozen=True, eq=True)
class BehaviorSet(Mapping[str, Behavior]):
    """The behaviors of a trial configuration by name (keys ``behaviors.<name>.*``); default:
    every registered behavior. ``behaviors["pointing"]`` or ``behaviors.pointing``."""

    members: tuple[Behavior, ...] = ()

    def __post_init__(self) -> None:
        if not self.members:
            object.__setattr__(self, "members", registered_behaviors())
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

    def all(self) -> tuple[Behavior, ...]:
        """The behaviors in order."""
        return self.members

    def replace(self, name: str, behavior: Behavior) -> BehaviorSet:
        """The set with ``name``'s record replaced by ``behavior``."""
        return BehaviorSet(tuple(behavior if b.name == name else b for b in self.members))

"""A plug-in's Command, checked: plain data from the plug-in's process back to a Command.

:func:`plain_command` runs in the plug-in's process (guide_sim.plugins.plugin_guide) and turns
whatever ``command()`` returned into builtin values that say what it was, without judging;
:func:`checked_command` runs in guide-sim's process and either rebuilds the Command from the
trial's own records or names the first thing wrong: the type, a field's type, a shape other
than (2,), a value that is not finite or lies too far away, a behavior that is not one of the
trial's, a speed beyond the robot's limit, a sentence that is not one printable line.
"""

from __future__ import annotations

import math
from dataclasses import fields
from typing import Any

import numpy as np

from planner.behaviors import Behavior
from planner.guide import Command, PlanSummary

MAX_COORDINATE = 1e4
"""A target or a planned position lies within 10 km of the hall's origin [m] (as on the
command line): beyond, float arithmetic in the executor loses the centimetre."""
MAX_UTTERANCE = 500
"""Characters in a sentence the robot says (the shipped guides' longest is ~70)."""
MAX_PLAN_POINTS = 100_000
"""Points in one of a plan's paths (a 3600 s trial at 0.2 m steps is well below)."""
_MAX_ELEMENTS = MAX_PLAN_POINTS * 2


def _describe(x: Any) -> Any:
    """A plain picture of ``x``: builtin scalars as they are, numbers in arrays as
    ("array", kind, shape, flat floats), anything else as ("type", description)."""
    if x is None or isinstance(x, bool | int | float | str):
        return x[:MAX_UTTERANCE + 1] if isinstance(x, str) else x
    if isinstance(x, np.generic) and x.dtype.kind in "biuf":
        return x.item()
    try:
        a = np.asarray(x)
    except Exception:  # anything a plug-in returns
        return ("type", type(x).__name__)
    if a.dtype.kind in "biuf" and a.size <= _MAX_ELEMENTS:
        return ("array", a.dtype.kind, tuple(a.shape), a.astype(float).ravel().tolist())
    what = (f"{type(x).__name__} of shape {a.shape} ({a.size:,} {a.dtype})"
            if a.dtype.kind in "biuf" else
            f"{type(x).__name__} of {a.dtype}" if a.dtype.kind != "O" or a.ndim else
            type(x).__name__)
    return ("type", what)


def plain_command(cmd: Any) -> Any:
    """What ``command()`` returned, as plain data (in the plug-in's process)."""
    if cmd is None:
        return None
    if not isinstance(cmd, Command):
        return ("type", type(cmd).__name__)
    b = cmd.behavior
    behavior: Any = ({f.name: _describe(getattr(b, f.name, None)) for f in fields(Behavior)}
                     if isinstance(b, Behavior) else ("type", type(b).__name__))
    plan: Any = None
    if isinstance(cmd.plan, PlanSummary):
        plan = {f.name: (_describe(getattr(cmd.plan, f.name)) if f.name != "behaviors" else
                         [_describe(v) for v in cmd.plan.behaviors]
                         if isinstance(cmd.plan.behaviors, tuple | list) else
                         ("type", type(cmd.plan.behaviors).__name__))
                for f in fields(PlanSummary)}
    elif cmd.plan is not None:
        plan = ("type", type(cmd.plan).__name__)
    return {"behavior": behavior, "target_xy": _describe(cmd.target_xy),
            "point_at_xy": _describe(cmd.point_at_xy), "utterance": _describe(cmd.utterance),
            "plan": plan}


class CommandError(ValueError):
    """What is wrong with a Command, in words (the plug-in boundary adds who and when)."""


def _what(v: Any) -> str:
    if v is None:
        return "None"
    if isinstance(v, tuple) and len(v) == 2 and v[0] == "type":
        return f"a {v[1]}"
    if isinstance(v, tuple) and len(v) == 4 and v[0] == "array":
        return f"an array of shape {v[2]}"
    return f"a {type(v).__name__} ({v!r})"[:120]


def _point(v: Any, key: str, *, rows: bool = False) -> np.ndarray:
    """A (2,) point, or with ``rows`` an (n, 2) array of points, finite and not too far."""
    if not (isinstance(v, tuple) and len(v) == 4 and v[0] == "array"):
        raise CommandError(f"{key} is {_what(v)}, not " + (
            f"an (n, 2) array of points with n <= {MAX_PLAN_POINTS:,}" if rows
            else "2 numbers (x, y)"))
    _, kind, shape, flat = v
    if kind == "b":
        raise CommandError(f"{key} is an array of booleans, not numbers")
    a = np.array(flat, dtype=float).reshape(shape)
    if rows and not (a.ndim == 2 and a.shape[1] == 2 and a.shape[0] <= MAX_PLAN_POINTS):
        raise CommandError(f"{key} has shape {a.shape}, expected (n, 2) with n <= "
                             f"{MAX_PLAN_POINTS:,}")
    if not rows and a.shape != (2,):
        raise CommandError(f"{key} has shape {a.shape}, expected (2,)")
    if not np.all(np.isfinite(a)):
        raise CommandError(f"{key} is not finite ({_short(a)})")
    if a.size and float(np.max(np.abs(a))) > MAX_COORDINATE:
        raise CommandError(f"{key} is {_short(a)}, more than {MAX_COORDINATE:g} m from the "
                             "hall's origin")
    return a


def _short(a: np.ndarray) -> str:
    return np.array2string(a.ravel()[:4], precision=4, separator=", ")


def _number(v: Any, key: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise CommandError(f"{key} is {_what(v)}, not a number")
    if not math.isfinite(v):
        raise CommandError(f"{key} is not finite ({v})")
    return float(v)


def _behavior(v: Any, known: dict[str, Behavior], speed_limit: float) -> Behavior:
    if not isinstance(v, dict):
        raise CommandError(f"behavior is {_what(v)}, not a planner.behaviors.Behavior "
                             f"(the trial's: {', '.join(known)})")
    name = v.get("name")
    if not isinstance(name, str) or name not in known:
        raise CommandError(f"behavior {name!r} is not one of the trial's behaviors "
                             f"({', '.join(known)})")
    speed = _number(v.get("speed"), f"behavior {name!r}: speed")
    if not 0.0 < speed <= speed_limit:
        raise CommandError(f"behavior {name!r}: speed {speed:g} m/s is outside (0, "
                             f"{speed_limit:g}], the robot's limit")
    record = known[name]
    for f in fields(Behavior):
        mine, theirs = getattr(record, f.name), v.get(f.name)
        same_type = type(theirs) is type(mine) or (
            isinstance(mine, float) and isinstance(theirs, int) and not isinstance(theirs, bool))
        if not same_type or theirs != mine:
            raise CommandError(
                f"behavior {name!r}: {f.name} is {theirs!r}, the trial's {name} behavior has "
                f"{mine!r} (a plug-in chooses a behavior; its parameters are the trial's "
                f"configuration, behaviors.{name}.{f.name})")
    return record


def _plan(v: Any, known: dict[str, Behavior]) -> PlanSummary | None:
    if v is None:
        return None
    if not isinstance(v, dict):
        raise CommandError(f"plan is {_what(v)}, not a planner.guide.PlanSummary or None")
    names = v["behaviors"]
    if not isinstance(names, list) or not all(isinstance(n, str) and n in known
                                              for n in names):
        raise CommandError(f"plan.behaviors must be a tuple of the trial's behavior names "
                             f"({', '.join(known)})")
    iterations = v["iterations"]
    if isinstance(iterations, bool) or not isinstance(iterations, int) or iterations < 0:
        raise CommandError(f"plan.iterations is {_what(iterations)}, not a count >= 0")
    if not isinstance(v["time_capped"], bool):
        raise CommandError(f"plan.time_capped is {_what(v['time_capped'])}, not a bool")
    return PlanSummary(tuple(names), _point(v["robot_path"], "plan.robot_path", rows=True),
                       _point(v["visitor_path"], "plan.visitor_path", rows=True),
                       _number(v["expected_cost"], "plan.expected_cost"),
                       _point(v["target_path"], "plan.target_path", rows=True),
                       iterations, v["time_capped"])


def _utterance(v: Any) -> str | None:
    if v is None:
        return None
    if not isinstance(v, str):
        raise CommandError(f"utterance is {_what(v)}, not a str or None")
    if len(v) > MAX_UTTERANCE:
        raise CommandError(f"utterance is longer than {MAX_UTTERANCE} characters")
    if not v.isprintable():
        raise CommandError("utterance is not one printable line")
    return v


def checked_command(plain: Any, behaviors: tuple[Behavior, ...], speed_limit: float
                    ) -> Command:
    """The Command that ``plain`` (:func:`plain_command`) describes, built from the trial's
    own behavior records; CommandError naming the first thing wrong."""
    if not isinstance(plain, dict):
        raise CommandError(f"returned {_what(plain)}, not a planner.guide.Command")
    known = {b.name: b for b in behaviors}
    behavior = _behavior(plain["behavior"], known, speed_limit)
    target = _point(plain["target_xy"], "target_xy")
    point_at = (None if plain["point_at_xy"] is None else
                _point(plain["point_at_xy"], "point_at_xy"))
    return Command(behavior, target, point_at, _utterance(plain["utterance"]),
                   _plan(plain["plan"], known))

"""Dotted configuration keys: every leaf of a tree of parameter records by name, its value
parsed from text (``--set KEY=VALUE``) or taken from Python, checked where the record declares
it (planner.params), and put in place with ``dataclasses.replace`` down the path.

Generic over any tree of frozen dataclasses (the trial configuration is one): a record's own
``__post_init__`` refuses a value out of range, and :func:`replace_path` turns that refusal
into one line naming the key, the value and what is accepted.
"""

from __future__ import annotations

import dataclasses
import difflib
import math
import re
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from guide_sim.common.errors import GuideSimError
from planner.behaviors import BehaviorSet
from planner.params import ParameterError, Range, checked_value, format_value

__all__ = ["Leaf", "ParameterError", "apply_values", "closest_keys", "config_leaves",
           "format_value", "parse_assignment", "parse_value", "python_value", "replace_path",
           "split_values"]


@dataclass(frozen=True)
class Leaf:
    """One configuration field: its dotted key, accepted values and default."""

    key: str
    range: Range | None
    """What the field accepts (None: not a checked field)."""
    default: Any
    owner: type
    """The parameter dataclass it belongs to (whose docstring describes it)."""

    @property
    def kind(self) -> str:
        return self.range.kind if self.range is not None else "optional"

    @property
    def type_name(self) -> str:
        return {"tuple": "tuple of floats", "optional": "optional"}.get(self.kind, self.kind)

    @property
    def settable(self) -> bool:
        """Whether ``--set`` can give it a value (not a name, not an optional model input)."""
        return self.kind not in ("optional",) and not (
            self.kind == "str" and self.range is not None and self.range.choices is None)

    def accepted(self) -> str:
        """What the key accepts, in words (docs/configuration.md's range column)."""
        if self.kind == "optional":
            return "an optional model input (not set by --set)"
        assert self.range is not None
        if not self.settable:
            return "a name (not set by --set)"
        return self.range.describe()


def config_leaves(config: Any, prefix: str = "") -> dict[str, Leaf]:
    """Every leaf of a configuration dataclass by dotted key, in declaration order (a
    behavior set's members by name: ``behaviors.pointing.speed``)."""
    out: dict[str, Leaf] = {}
    if isinstance(config, BehaviorSet):
        for b in config.all():
            out |= config_leaves(b, f"{prefix}{b.name}.")
        return out
    for f in dataclasses.fields(config):
        v = getattr(config, f.name)
        key = f"{prefix}{f.name}"
        if dataclasses.is_dataclass(v):
            out |= config_leaves(v, key + ".")
        else:
            out[key] = Leaf(key, f.metadata.get("range"), v, type(config))
    return out


RENAMED = {"gestures": "kind"}
"""Last parts of keys that were renamed: the old name suggests the new one."""

ALIASES: dict[str, str] = {}
"""Keys renamed that are still accepted, under their new name (summaries record the new)."""


def closest_keys(key: str, leaves: Mapping[str, Leaf], n: int = 3) -> list[str]:
    """The keys most like ``key`` (renamed keys, typos, and the same last part under another
    record)."""
    head, _, last = key.rpartition(".")
    renamed = f"{head}.{RENAMED[last]}" if last in RENAMED and head else ""
    if renamed in leaves:
        return [renamed]
    near = difflib.get_close_matches(key, list(leaves), n=n, cutoff=0.75)
    near += [k for k in leaves if k.rsplit(".", 1)[-1] == last and k not in near]
    if not near:
        near = [k for k in leaves if k.rsplit(".", 1)[-1].startswith(last[:4])] if last else []
    return near[:n]


def unknown_key(key: str, leaves: Mapping[str, Leaf], where: str) -> GuideSimError:
    near = closest_keys(key, leaves)
    hint = (f" (did you mean {', '.join(near)}?)" if near
            else " (guide-sim experiment --list-keys lists them)")
    return GuideSimError(f"{where}: unknown configuration key{hint}")


def split_values(text: str) -> list[str]:
    """Split at commas outside brackets: ``1,2`` -> [1, 2]; ``[0,1],[2,3]`` -> two tuples."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        if ch == "[":
            depth += 1
        elif ch == "]":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    parts.append(cur)
    return [p.strip() for p in parts]


_INT = re.compile(r"^[+-]?\d{1,18}$")


def _refuse(where: str, text: str, leaf: Leaf, problem: str | None = None) -> GuideSimError:
    return GuideSimError(f"{where}={text}: {problem or 'accepted: ' + leaf.accepted()}")


def _number(where: str, leaf: Leaf, t: str, text: str) -> float:
    try:
        return float(t)
    except ValueError:
        raise _refuse(where, text, leaf, f"expected a number ({leaf.accepted()})") from None


PRINTED_DIGITS = 10
"""Significant digits of a bound as messages and docs print it (planner.params.format_number)."""


def _typed_back(rng: Range, x: Any) -> Any:
    """A number just outside a closed bound by less than one unit in the bound's last printed
    digit is the bound typed back from a message or docs/configuration.md (``3.141592654``
    for pi): it is the bound. Anything else is left for the range check."""
    if isinstance(x, bool) or not isinstance(x, int | float) or not math.isfinite(x) \
            or rng.contains(float(x)):
        return x
    for bound, is_open in ((rng.low, rng.low_open), (rng.high, rng.high_open)):
        if is_open or not math.isfinite(bound) or bound == 0:
            continue
        unit = 10.0 ** (math.floor(math.log10(abs(bound))) - (PRINTED_DIGITS - 1))
        if abs(float(x) - bound) <= unit:
            return bound
    return x


def typed_back(rng: Range, value: Any) -> Any:
    """``value`` (a number or a list of them) with printed bounds typed back made exact."""
    if rng.kind in ("float", "tuple", "optional") and isinstance(value, tuple | list):
        return type(value)(_typed_back(rng, x) for x in value)
    if rng.kind == "float":
        return _typed_back(rng, value)
    return value


def parse_value(leaf: Leaf, text: str, flag: str = "--set") -> Any:
    """One value of ``leaf`` from its --set spelling, checked for type and range (one line
    naming the key, the value and what is accepted)."""
    where = f"{flag} {leaf.key}"
    if not leaf.settable:
        raise GuideSimError(f"{where}: {leaf.accepted()}")
    kind = leaf.kind
    if kind == "bool":
        low = text.lower()
        if low not in ("true", "false"):
            raise _refuse(where, text, leaf, "expected true or false")
        value: Any = low == "true"
    elif kind == "int":
        if not _INT.match(text):
            raise _refuse(where, text, leaf, f"expected an integer ({leaf.accepted()})")
        value = int(text)
    elif kind == "float":
        value = _number(where, leaf, text, text)
    elif kind == "tuple":
        assert leaf.range is not None
        if not (text.startswith("[") and text.endswith("]")):
            raise _refuse(where, text, leaf, f"expected a list like "
                          f"{format_value(leaf.default)} ({leaf.accepted()})")
        items = split_values(text[1:-1])
        n = leaf.range.length or len(leaf.default)
        if len(items) != n:
            raise _refuse(where, text, leaf, f"expected {n} numbers (as the default "
                          f"{format_value(leaf.default)})")
        value = tuple(_number(where, leaf, t, text) for t in items)
    else:  # a choice (an execution kind)
        value = text
    assert leaf.range is not None
    try:
        return checked_value(leaf.key, leaf.range, typed_back(leaf.range, value))
    except ParameterError:
        raise _refuse(where, text, leaf) from None


def _builtin(value: Any) -> Any:
    """numpy's scalars as the Python numbers and bools they hold, its arrays as (nested)
    lists of them, so that they are taken as the command line takes numbers; anything else
    as it is (and refused by the range check if it is not of the field's type)."""
    if isinstance(value, np.generic) and value.dtype.kind in "biuf":
        return value.item()
    if isinstance(value, np.ndarray) and value.dtype.kind in "biuf":
        return value.item() if value.ndim == 0 else value.tolist()
    if isinstance(value, tuple | list):
        return type(value)(_builtin(x) if isinstance(x, np.generic) else x for x in value)
    return value


def python_value(leaf: Leaf, value: Any, flag: str) -> Any:
    """A value given from Python (the environment's overrides): text is parsed as --set
    parses it; numpy scalars and arrays count as the numbers they hold; anything else must
    already be of the field's type and in range."""
    value = _builtin(value)
    if isinstance(value, str) and leaf.kind != "str":
        return parse_value(leaf, value, flag)
    where = f"{flag} {leaf.key}"
    if not leaf.settable:
        raise GuideSimError(f"{where}: {leaf.accepted()}")
    assert leaf.range is not None
    try:
        return checked_value(leaf.key, leaf.range, typed_back(leaf.range, value))
    except ParameterError:
        raise _refuse(where, format_value(value) if not isinstance(value, complex | bytes)
                      else repr(value), leaf) from None


def parse_assignment(text: str, leaves: Mapping[str, Leaf], flag: str = "--set"
                     ) -> tuple[str, str]:
    """``KEY=VALUE`` -> (key, value text); the key must exist (else the closest keys)."""
    if not isinstance(text, str):
        raise GuideSimError(f"{flag}: expected KEY=VALUE text, got {type(text).__name__}")
    key, sep, value = text.partition("=")
    key = ALIASES.get(key.strip(), key.strip())
    if not sep or not key:
        raise GuideSimError(f"{flag}: expected KEY=VALUE, got {text!r}")
    if key not in leaves:
        raise unknown_key(key, leaves, f"{flag} {key}")
    if not value.strip():
        raise GuideSimError(f"{flag} {key}: empty value in {text!r}")
    return key, value.strip()


def _child(obj: Any, name: str) -> Any:
    return obj[name] if isinstance(obj, BehaviorSet) else getattr(obj, name)


def replace_path(obj: Any, path: list[str], value: Any) -> Any:
    """``obj`` with the field at ``path`` replaced (dataclasses.replace at every level)."""
    return _apply(obj, {".".join(path): value}, "")


def _apply(obj: Any, updates: Mapping[str, Any], prefix: str) -> Any:
    """``obj`` with every (relative dotted key, value) of ``updates`` in place, each record
    rebuilt once (so that values that only fit together are checked together); a record's
    refusal comes out as ParameterError with the full dotted key."""
    changes: dict[str, Any] = {}
    nested: dict[str, dict[str, Any]] = {}
    for key, value in updates.items():
        head, _, rest = key.partition(".")
        if rest:
            nested.setdefault(head, {})[rest] = value
        else:
            changes[head] = value
    for head, sub in nested.items():
        changes[head] = _apply(_child(obj, head), sub, f"{prefix}{head}.")
    try:
        if isinstance(obj, BehaviorSet):
            for name, b in changes.items():
                obj = obj.replace(name, b)
            return obj
        return dataclasses.replace(obj, **changes)
    except ParameterError as e:
        raise e.qualify(prefix) from None


def apply_values(config: Any, values: Mapping[str, Any], flag: str = "--set") -> Any:
    """``config`` with every (key, checked value) of ``values`` in place; an inconsistency
    they make (a record's or the whole configuration's check) is one line naming the key
    set, its value, and the key whose check refused with what it accepts."""
    try:
        return _apply(config, values, "")
    except ParameterError as e:
        if e.key in values:
            raise GuideSimError(f"{flag} {e.key}={format_value(e.value)}: accepted: "
                                f"{e.accepted}") from None
        shown = ", ".join(f"{k}={format_value(v)}" for k, v in values.items())
        raise GuideSimError(f"{flag} {shown}: {e}") from None

"""The words a summary field is declared in: its JSON value and check, unit, meaning, when it
is null, whether it measures wall-clock time, and the report column it feeds.

Every field of :class:`~guide_sim.summary.results.TrialSummary` carries one :class:`FieldSpec`
as dataclass metadata (:func:`summary_field`); from that one declaration come the schema's
checks (guide_sim.study.schema), the report's columns and labels (guide_sim.study.records)
and docs/summary.md (guide_sim.summary.text). A check returns None when a value is fine,
else what is wrong with it, in words that name the value.
"""

from __future__ import annotations

import dataclasses
import enum
import math
import re
from dataclasses import dataclass
from typing import Any, Protocol

SPEC_KEY = "summary"
"""The dataclass metadata key that holds a field's :class:`FieldSpec`."""

NAME = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]*$")
"""A scene, planner or visitor name: printable, no path separators, not dots only."""

PLUGIN = re.compile(r"^[A-Za-z_][A-Za-z0-9_.]*:[A-Za-z_][A-Za-z0-9_]*$")
"""A guide plug-in's name: package.module:Class."""


def show(v: Any) -> str:
    """A value as an error message quotes it (at most 40 characters)."""
    s = repr(v)
    return s if len(s) <= 40 else s[:37] + "..."


class Value(Protocol):
    """What a JSON value must be: ``check`` says what is wrong, ``doc`` the docs' type column."""

    def check(self, v: Any) -> str | None: ...

    @property
    def doc(self) -> str: ...


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


@dataclass(frozen=True)
class Number:
    """A finite number in [low, high]."""

    low: float = -math.inf
    high: float = math.inf

    def check(self, v: Any) -> str | None:
        if not _is_number(v):
            return f"expected a number, got {show(v)}"
        if not math.isfinite(v):
            return f"{v} is not finite"
        if not self.low <= v <= self.high:
            return f"{v} is not in [{self.low:g}, {self.high:g}]"
        return None

    @property
    def doc(self) -> str:
        if math.isinf(self.high):
            return "number" if math.isinf(self.low) else f"number >= {self.low:g}"
        return f"number in [{self.low:g}, {self.high:g}]"


@dataclass(frozen=True)
class Integer:
    """An integer >= low."""

    low: int = 0

    def check(self, v: Any) -> str | None:
        if isinstance(v, bool) or not isinstance(v, int):
            return f"expected an integer, got {show(v)}"
        if v < self.low:
            return f"{v} is below {self.low}"
        return None

    @property
    def doc(self) -> str:
        return f"integer >= {self.low}"


@dataclass(frozen=True)
class Boolean:
    def check(self, v: Any) -> str | None:
        return None if isinstance(v, bool) else f"expected true or false, got {show(v)}"

    doc = "boolean"


@dataclass(frozen=True)
class Text:
    def check(self, v: Any) -> str | None:
        return None if isinstance(v, str) else f"expected a string, got {show(v)}"

    doc = "string"


@dataclass(frozen=True)
class Name:
    """A name (:data:`NAME`), or with ``plugin`` also a plug-in's package.module:Class."""

    plugin: bool = False

    def check(self, v: Any) -> str | None:
        if not isinstance(v, str):
            return f"expected a string, got {show(v)}"
        if NAME.match(v) or (self.plugin and PLUGIN.match(v)):
            return None
        return f"{v!r} is not a name"

    @property
    def doc(self) -> str:
        return "string: a name or `package.module:Class`" if self.plugin else "string: a name"


@dataclass(frozen=True)
class AnyObject:
    def check(self, v: Any) -> str | None:
        return None if isinstance(v, dict) else f"expected an object, got {show(v)}"

    doc = "object"


class Table(enum.Enum):
    """The tables of a study's tables.md that take their columns from the summary fields."""

    PAPER = "Tables I-III (the paper's metrics)"
    SOCIAL = "social-navigation metrics"
    CONTACTS = "contacts"
    COST = "the paper's cost of the real walk"


@dataclass(frozen=True)
class Column:
    """A report column: the table it is in, its label (the field's unit is appended in
    brackets), and whether a sweep's per-factor tables and figures show it too."""

    table: Table
    label: str
    sweep: bool = False


@dataclass(frozen=True)
class Part:
    """One key of an object-valued field: its meaning, whether the schema requires it, and
    its report column (the object's values share the field's unit)."""

    key: str
    meaning: str = ""
    required: bool = True
    column: Column | None = None


@dataclass(frozen=True)
class Mapping:
    """An object whose values all pass ``values``: with ``parts``, the keys it has (the
    required ones checked); without, any keys, each described by ``key_doc``."""

    values: Value
    parts: tuple[Part, ...] = ()
    key_doc: str = "key"

    def check(self, v: Any) -> str | None:
        if not isinstance(v, dict):
            return f"expected an object, got {show(v)}"
        for p in self.parts:
            if p.required and p.key not in v:
                return f"missing {p.key!r}"
        for k, x in v.items():
            problem = self.values.check(x)
            if problem:
                return f"{k}: {problem}"
        return None

    @property
    def doc(self) -> str:
        keys = ", ".join(f"`{p.key}`" for p in self.parts) if self.parts else self.key_doc
        return f"object {{{keys}}} of {self.values.doc}s"


class Section(enum.Enum):
    """The sections of docs/summary.md, in order."""

    TRIAL = "The trial"
    OUTCOME = "Outcome"
    PAPER = "The paper's metrics (section IV)"
    SOCIAL = "Distances, paths and the social-navigation metrics (docs/metrics.md)"
    GUIDE = "The guide's work"
    PROVENANCE = "Provenance (docs/study.md)"


@dataclass(frozen=True)
class FieldSpec:
    """One summary field, declared once.

    Text (``meaning``, ``null_when``, labels) may name configuration defaults as
    ``{c.metrics.d_intimate:g}`` (``c`` is the default TrialConfig): the docs and the report
    fill them in, so a default has one owner.

    Attributes:
        name: The JSON key (the dataclass field's name, filled in by :func:`fields_of`).
        value: What the value must be when not null.
        meaning: What it is, for docs/summary.md.
        section: Where docs/summary.md lists it.
        unit: Its unit ("" for counts, ratios, names).
        null_when: When it is null; None when it never is.
        required: Written since the first study, so the schema requires it; the keys added
            since are checked when present (lines of older versions lack them).
        wall_clock: It measures wall-clock time: the one thing the seed does not fix.
        column: Its report column (scalar fields; object fields name theirs per part).
    """

    value: Value
    meaning: str
    section: Section
    unit: str = ""
    null_when: str | None = None
    required: bool = False
    wall_clock: bool = False
    column: Column | None = None
    name: str = ""

    @property
    def nullable(self) -> bool:
        return self.null_when is not None

    def check(self, v: Any) -> str | None:
        """None when ``v`` is a valid value of this field, else what is wrong with it."""
        return None if v is None and self.nullable else self.value.check(v)

    @property
    def parts(self) -> tuple[Part, ...]:
        return self.value.parts if isinstance(self.value, Mapping) else ()

    def columns(self) -> list[tuple[str, Column]]:
        """(dotted key, column) of each report column this field feeds."""
        if self.column is not None:
            return [(self.name, self.column)]
        return [(f"{self.name}.{p.key}", p.column) for p in self.parts if p.column is not None]


def summary_field(value: Value, meaning: str, section: Section, *,
                  default: Any = dataclasses.MISSING, **spec: Any) -> Any:
    """A dataclass field declared as a summary field (``spec``: the other FieldSpec
    attributes), with ``default`` if given."""
    return dataclasses.field(default=default,
                             metadata={SPEC_KEY: FieldSpec(value, meaning, section, **spec)})


def fields_of(cls: type) -> tuple[FieldSpec, ...]:
    """The FieldSpec of every field of a dataclass, named, by section (in declaration order
    within one); a field without one is an error (every summary field is declared)."""
    out = []
    for f in dataclasses.fields(cls):
        spec = f.metadata.get(SPEC_KEY)
        if spec is None:
            raise TypeError(f"{cls.__name__}.{f.name} is not declared with summary_field()")
        out.append(dataclasses.replace(spec, name=f.name))
    order = list(Section)
    return tuple(sorted(out, key=lambda f: order.index(f.section)))


PERSON = Mapping(Number(), (
    Part("free_speed", "its free walking speed [m/s]"),
    Part("gap", "the spacing at which it follows at its free speed [m]"),
    Part("side_offset", "its side offset from its leader's track [m]: > 0 left, < 0 right"),
    Part("delay", "its reaction delay to a leader [s]"),
    Part("attention", "its probability of stopping at a board it passes"),
    Part("personal_distance", "the gap it keeps between its body and the robot's [m]"),
    Part("observer_bias_azimuth", "the bias with which it reads pointing gestures, "
         "about the vertical [rad] ..."),
    Part("observer_bias_elevation", "... and in elevation [rad]")))
"""A person drawn from the independent visitor's population (``visitor_sample``,
``member_samples``)."""

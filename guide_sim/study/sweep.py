"""Parameter sweeps: ``--set KEY=V1,V2,...`` over the dotted keys of TrialConfig, as a grid.

A KEY names a leaf of the configuration (``planner.iterations``,
``behaviors.pointing.legibility_gain``, ``visitor.mismatched_legibility_scale``, ...); each of
its values is parsed and checked at the configuration layer (guide_sim.config.keys, the same
checks as ``run --set``) before anything runs. Several ``--set`` options span a grid; every
cell is the base configuration with that cell's values (:meth:`TrialConfig.with_overrides`,
which checks the values together too) and is identified by its digest.
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from typing import Any

from guide_sim.common.errors import GuideSimError
from guide_sim.config.keys import Leaf, format_value, parse_assignment, parse_value, split_values
from guide_sim.config.readers import unread
from guide_sim.config.trial_config import TrialConfig, config_leaves
from guide_sim.scene import Scene
from guide_sim.visitors.bystanders import effective_count
from guide_sim.visitors.group_params import effective_size

__all__ = ["MAX_CELLS", "Cell", "Factor", "apply", "config_leaves", "format_value", "grid",
           "parse_set", "parse_sets", "unread_settings"]

Value = Any

MAX_CELLS = 1000
"""A grid larger than this is refused (a typo rather than a study)."""


@dataclass(frozen=True)
class Factor:
    """A swept key and its values, in the order given."""

    key: str
    values: tuple[Value, ...]


@dataclass(frozen=True)
class Cell:
    """One point of the grid: the values of every factor and the configuration they make."""

    assignment: tuple[tuple[str, Value], ...]
    config: TrialConfig

    @property
    def digest(self) -> str:
        return self.config.digest()

    def label(self) -> str:
        return ", ".join(f"{k}={format_value(v)}" for k, v in self.assignment) or "base"


def parse_set(text: str, leaves: dict[str, Leaf] | None = None, flag: str = "--set") -> Factor:
    """``KEY=V1,V2,...`` -> Factor; GuideSimError naming the key on any problem."""
    leaves = leaves if leaves is not None else config_leaves()
    if "=" not in text:
        raise GuideSimError(f"{flag}: expected KEY=V1,V2,..., got {text!r}")
    key, values = parse_assignment(text, leaves, flag)
    items = split_values(values)
    if any(not t for t in items):
        raise GuideSimError(f"{flag} {key}: empty value in {values!r}")
    parsed = tuple(parse_value(leaves[key], t, flag) for t in items)
    if len(set(parsed)) != len(parsed):
        raise GuideSimError(f"{flag} {key}: repeated value in {values!r}")
    return Factor(key, parsed)


def parse_sets(texts: tuple[str, ...] | list[str], flag: str = "--set") -> tuple[Factor, ...]:
    """Every --set option; a key given twice is refused."""
    leaves = config_leaves()
    factors = tuple(parse_set(t, leaves, flag) for t in texts)
    keys = [f.key for f in factors]
    for k in keys:
        if keys.count(k) > 1:
            raise GuideSimError(f"{flag} {k}: given more than once")
    cells = math.prod(len(f.values) for f in factors)
    if cells > MAX_CELLS:
        raise GuideSimError(f"{flag}: {cells} cells, more than the limit of {MAX_CELLS}")
    return factors


def apply(config: TrialConfig, assignment: tuple[tuple[str, Value], ...],
          flag: str = "--set") -> TrialConfig:
    """``config`` with a cell's values in place (checked together)."""
    return config.with_overrides(dict(assignment), flag) if assignment else config


def grid(base: TrialConfig, factors: tuple[Factor, ...]) -> list[Cell]:
    """Every combination of the factors' values (the first factor varies slowest); a
    combination the configuration refuses is refused before anything runs."""
    combos = itertools.product(*[[(f.key, v) for v in f.values] for f in factors])
    return [Cell(tuple(a), apply(base, tuple(a))) for a in combos]


def unread_settings(factors: tuple[Factor, ...], base: TrialConfig, planners: tuple[str, ...],
                    visitor: str, scenes: list[Scene]) -> list[str]:
    """Refuse a sweep over a key that no trial of the study reads (guide_sim.config.readers:
    its cells would be identical trials under different digests), in one line naming the
    key, who reads it and the study's guides and visitor; return a warning for each key set
    to one value that none reads."""
    cells = grid(base, factors)
    crowd = any(effective_count(s, c.config.bystanders) > 0 for s in scenes for c in cells)
    groups = any(effective_size(getattr(s, "group_size", 1), c.config.group) > 1
                 for s in scenes for c in cells)
    unread_keys = unread([f.key for f in factors], planners, visitor, crowd, groups)
    study = (f"this study: --planners {','.join(planners)}, --visitor {visitor}"
             + ("" if crowd else ", no bystanders") + ("" if groups else ", no group"))
    warnings = []
    for f in factors:
        if f.key not in unread_keys:
            continue
        if len(f.values) > 1:
            raise GuideSimError(f"--set {f.key}: a sweep over a key no trial reads "
                                f"({unread_keys[f.key]}; {study}): its cells would be the "
                                "same trials")
        warnings.append(f"--set {f.key}: no trial reads it ({unread_keys[f.key]}; {study})")
    return warnings

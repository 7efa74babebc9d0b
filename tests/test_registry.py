"""The one registry class: built-ins in order, a one-line refusal listing the choices, entry
points resolved by the registry's loader, run-time registrations removable, built-ins not."""

from __future__ import annotations

import pytest

from guide_sim.cli import COMMANDS
from guide_sim.common.errors import GuideSimError
from guide_sim.env.guide_env import PLANTS
from guide_sim.study.executors import EXECUTORS as STUDY_EXECUTORS
from guide_sim.trial.guides import GUIDES
from guide_sim.trial.visitors import VISITORS
from guide_sim.visitors.reactions import REACTIONS
from planner.behaviors import BEHAVIORS, KINDS
from planner.registry import Registry, import_entry_point


def test_a_registry_refuses_in_one_line_with_the_choices():
    r = Registry("colour", {"red": 1, "green": 2}, error=GuideSimError)
    assert r.names() == ("red", "green") and r["green"] == 2 and "red" in r
    with pytest.raises(GuideSimError, match=r"^--colour: unknown 'blue' \(choose red, green\)$"):
        r.check("blue", "--colour")
    with pytest.raises(GuideSimError, match=r"^colour unknown 'blue'"):
        r["blue"]
    r.register("blue", 3)
    assert r.names() == ("red", "green", "blue") and r.builtin() == ("red", "green")
    with pytest.raises(ValueError, match="already registered"):
        r.register("blue", 4)
    with pytest.raises(ValueError, match="built in"):
        r.unregister("red")
    r.unregister("blue")
    assert "blue" not in r


def test_entry_points_are_resolved_by_the_loader():
    r: Registry[object] = Registry("thing", {"a": 1}, entry_points=import_entry_point)
    assert r["planner.registry:Registry"] is Registry
    assert "or package.module:Class" in r.refusal("zzz")
    with pytest.raises(ValueError, match="without ':'"):
        r.register("x:y", 2)


def test_every_registry_is_one_class():
    for r in (GUIDES, VISITORS, REACTIONS, BEHAVIORS, KINDS, COMMANDS,
              STUDY_EXECUTORS, PLANTS):
        assert isinstance(r, Registry)
    assert list(GUIDES) == ["mcts", "mcts-beckoning", "mcts-leading", "mcts-adaptive", "apf"]

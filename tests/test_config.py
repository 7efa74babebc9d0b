"""The trial configuration: every parameter in one frozen record, written whole and hashed."""

from __future__ import annotations

import dataclasses
import importlib.util
import json

import pytest

from guide_sim.trial.config import DEFAULT_CONFIG, TrialConfig
from guide_sim.trial.guides import GUIDES, make_guide
from guide_sim.trial.visitors import NEEDS_NAVGROUND, VISITORS, make_visitor
from planner.mcts_guide import MCTSPlanner


def _leaves(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}"


def test_config_is_frozen_json_and_its_digest_tracks_every_change():
    d = DEFAULT_CONFIG.to_dict()
    assert json.loads(json.dumps(d)) == d
    with pytest.raises(dataclasses.FrozenInstanceError):
        DEFAULT_CONFIG.planner = None  # type: ignore[misc]
    keys = list(_leaves(d))
    assert {"prediction.beta_a", "planner.iterations", "behaviors.pointing.legibility_gain",
            "cost.C_0", "execution.control_dt", "world.timestep"} <= set(keys)
    assert TrialConfig().digest() == DEFAULT_CONFIG.digest()
    changed = dataclasses.replace(DEFAULT_CONFIG, planner=dataclasses.replace(
        DEFAULT_CONFIG.planner, iterations=301))
    assert changed.digest() != DEFAULT_CONFIG.digest()


def test_registries_build_what_the_config_says(scene1):
    config = dataclasses.replace(DEFAULT_CONFIG, planner=dataclasses.replace(
        DEFAULT_CONFIG.planner, iterations=77))
    mcts = make_guide("mcts", scene1, config)
    assert isinstance(mcts, MCTSPlanner) and mcts.params.iterations == 77
    assert [b.name for b in mcts.behaviors] == ["leading", "pointing"]
    leading_only = make_guide("mcts-leading", scene1, config)
    assert [b.name for b in leading_only.behaviors] == ["leading"]
    assert list(GUIDES) == ["mcts", "mcts-beckoning", "mcts-leading", "apf"]
    beckoning = make_guide("mcts-beckoning", scene1, config)
    assert [b.name for b in beckoning.behaviors] == ["leading", "pointing", "beckoning"]
    for name in VISITORS:
        if name in NEEDS_NAVGROUND and not importlib.util.find_spec("navground"):
            continue  # the sfm extra is not installed: its refusal is tested in test_pedestrian
        assert make_visitor(name, scene1, config, 0) is not None

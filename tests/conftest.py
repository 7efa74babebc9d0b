"""Shared fixtures: heavy things (scenes, solved MDPs) are loaded once per session."""

from __future__ import annotations

import pytest

from guide_sim.scene import Scene, load_scene
from planner.prediction import HumanMotionPredictor
from tests.hostile import kill_started

SCENE_NAMES = ("scene1", "scene2", "scene3")


@pytest.fixture(scope="session")
def scenes() -> dict[str, Scene]:
    return {name: load_scene(name) for name in SCENE_NAMES}


@pytest.fixture(scope="session")
def scene1(scenes: dict[str, Scene]) -> Scene:
    return scenes["scene1"]


@pytest.fixture(scope="session")
def predictor1(scene1: Scene) -> HumanMotionPredictor:
    return HumanMotionPredictor(scene1.layout)


@pytest.fixture(autouse=True)
def _no_child_outlives_its_test():
    """A test that fails half-way must not leave a command it started running."""
    yield
    kill_started()

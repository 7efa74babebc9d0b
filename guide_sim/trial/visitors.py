"""The visitor registry: visitor name -> a factory building that visitor for a trial; the
built-ins listed in :data:`VISITORS`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import TrialConfig
from guide_sim.perception.percept import Perceiver
from guide_sim.scene import Scene
from guide_sim.visitors.base import Visitor
from guide_sim.visitors.locomotion import require_navground
from guide_sim.visitors.model_visitor import StochasticVisitor, mismatched_prediction
from guide_sim.visitors.pedestrian import IndependentPedestrian
from planner.registry import Registry

VisitorFactory = Callable[[Scene, TrialConfig, int], Visitor]
"""(scene, configuration, trial seed) -> a visitor at the scene's human start."""


def _visitor_model(config: TrialConfig):
    """The planner's prediction model with the visitor's own personal distance."""
    return replace(config.prediction, personal_distance=config.visitor.personal_distance)


def perceiver(scene: Scene, config: TrialConfig, seed: int) -> Perceiver:
    """A visitor's perception in a trial: ``perception.*``, its eyes at
    ``execution.head_height`` (where the robot looks), its own observer error."""
    return Perceiver(scene, config.perception, config.execution.head_height, seed)


def _model(scene: Scene, config: TrialConfig, seed: int) -> Visitor:
    """The paper's setting: sampled from the planner's own prediction model."""
    return StochasticVisitor(scene.layout, _visitor_model(config), seed,
                             np.array(scene.task.human_start), perceiver(scene, config, seed))


def _mismatched(scene: Scene, config: TrialConfig, seed: int) -> Visitor:
    """Less rational, slower and less responsive to gestures than the planner's model."""
    return StochasticVisitor(scene.layout, mismatched_prediction(_visitor_model(config)), seed,
                             np.array(scene.task.human_start), perceiver(scene, config, seed),
                             legibility_scale=config.visitor.mismatched_legibility_scale)


def _sfm(scene: Scene, config: TrialConfig, seed: int) -> Visitor:
    """A follower the planner did not model (guide_sim.visitors.pedestrian), sampled from
    its population with the trial's seed (its personal distance too), walking with
    navground's HL."""
    return IndependentPedestrian(scene, config.visitor.follower, config.visitor.exhibits, None,
                                 config.execution.control_dt, config.decision_period, seed,
                                 perceiver(scene, config, seed))


VISITORS: Registry[VisitorFactory] = Registry("visitor", {
    "model": _model,
    "mismatched": _mismatched,
    "sfm": _sfm,
    "follower": _sfm,
}, error=GuideSimError)
"""``follower`` is an alias of ``sfm`` (the name it has had since the first studies): the same
visitor; a summary records the name a trial was given."""

NEEDS_NAVGROUND = frozenset({"sfm", "follower"})
"""The visitors that walk with navground."""


def check_visitor(name: str, flag: str = "--visitor") -> str:
    """Refuse an unknown visitor name with the choices, or one whose library is missing."""
    VISITORS.check(name, flag)
    if name in NEEDS_NAVGROUND:
        require_navground()
    return name


def make_visitor(name: str, scene: Scene, config: TrialConfig, seed: int) -> Visitor:
    return VISITORS[check_visitor(name)](scene, config, seed)

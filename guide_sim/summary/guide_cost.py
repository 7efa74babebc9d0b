"""The paper's cost (eq. 1-10) of what actually happened: the visitor's walk, one position per
decision period, against the target human path from the visitor's start.

The planner minimises the expected value of this cost over predicted walks; measured on the
real walk it says how well the guide did by its own objective. Its per-step form is the
Gymnasium environment's reward (negated), so an episode's return is minus the summary's
``guide_cost.final``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from guide_sim.config.trial_config import TrialConfig
from guide_sim.scene import Scene
from planner.cost import (
    GuidingMap,
    TargetPath,
    affordance_cost,
    distance_cost,
    final_cost,
    step_cost,
    time_cost,
)


@dataclass(frozen=True)
class CostTerms:
    """C_dist, C_time, C_aff and C_final of one walk (eq. 1-10)."""

    distance: float
    time: float
    affordance: float
    final: float


class GuideCost:
    """The paper's C_final of the visitor's walk in one trial."""

    def __init__(self, scene: Scene, config: TrialConfig) -> None:
        self.scene = scene
        self.params = config.cost
        self.period = config.decision_period
        spacing = config.prediction.motion.nominal_speed * self.period
        self.target: TargetPath = GuidingMap.of(scene.layout, config.cost).target_path(
            np.asarray(scene.task.human_start, float), spacing)

    def step(self, i: int, visitor_xy: np.ndarray) -> float:
        """Step i's share (i = 1, 2, ...: the visitor's position at the end of period i)."""
        xy = np.asarray(visitor_xy, float).reshape(1, 2)
        return float(step_cost(np.array([i]), xy, self.scene.in_avoid(xy), self.target,
                               self.period, self.params)[0])

    def terms(self, visitor_xy: np.ndarray) -> CostTerms:
        """The terms of a walk (L, 2): the positions at the end of periods 1 .. L."""
        xy = np.asarray(visitor_xy, float).reshape(-1, 2)
        c_dist = float(distance_cost(xy, self.target))
        c_time = float(time_cost(len(xy), self.target.n_g, self.period))
        c_aff = float(affordance_cost(self.scene.in_avoid(xy), self.params.C_0))
        return CostTerms(c_dist, c_time, c_aff,
                         float(final_cost(c_dist, c_time, c_aff, self.params)))

"""The simulated visitor: the prediction model used as a generator, reacting to the robot.

At each of its decision steps the visitor samples its goal and next cell from the model given
its own recent positions and what the robot actually does (behavior and measured position);
its body (kinematic or MuJoCo) is then driven to that cell. ``mismatched`` visitors differ
from the planner's model, for robustness studies.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import numpy as np

from guide_sim.errors import GuideSimError
from planner.behaviors import Behavior
from planner.layout import Layout
from planner.mdp import MotionModel
from planner.prediction import HumanMotionPredictor, PredictionParams


@dataclass(frozen=True)
class VisitorProfile:
    """How the simulated visitor decides.

    Attributes:
        name: "model" (the planner's own model) or "mismatched".
        prediction: Its motion model parameters.
        legibility_scale: Multiplies each behavior's xi as this visitor perceives it.
    """

    name: str
    prediction: PredictionParams = field(default_factory=PredictionParams)
    legibility_scale: float = 1.0


VISITOR_PROFILES: dict[str, VisitorProfile] = {
    "model": VisitorProfile("model"),
    "mismatched": VisitorProfile(
        "mismatched",
        prediction=replace(PredictionParams(), beta_g=0.35, beta_a=0.35,
                           motion=replace(MotionModel(), speeds=(0.0, 0.5, 1.0))),
        legibility_scale=0.75,
    ),
}


def visitor_profile(name: str) -> VisitorProfile:
    if name not in VISITOR_PROFILES:
        raise GuideSimError(f"--visitor: unknown {name!r} (choose {', '.join(VISITOR_PROFILES)})")
    return VISITOR_PROFILES[name]


class StochasticVisitor:
    """Samples the visitor's next cell each decision step; seeded."""

    def __init__(self, layout: Layout, profile: VisitorProfile, seed: int,
                 start_xy: np.ndarray) -> None:
        self.layout = layout
        self.profile = profile
        self.model = HumanMotionPredictor(layout, profile.prediction)
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 0x715170]))
        l = self.model.params.history
        self.history = [int(self.model.snap(layout.to_cell(np.asarray(start_xy, float))))] * (l + 1)

    @property
    def step_duration(self) -> float:
        return self.model.params.motion.t_per_step

    def decide(self, visitor_xy: np.ndarray, robot_xy: np.ndarray | None,
               behavior: Behavior | None) -> np.ndarray:
        """Next target position [m] (a cell centre) from the measured position."""
        cur = int(self.model.snap(self.layout.to_cell(np.asarray(visitor_xy, float))))
        self.history = self.history[1:] + [cur]
        h = self.history
        if behavior is None or robot_xy is None:
            args: tuple = (None, None, None)
        else:
            args = (np.asarray(robot_xy, float)[None],
                    np.array([behavior.legibility_gain * self.profile.legibility_scale]),
                    np.array([behavior.sample_radius]))
        nxt = self.model.step(self.rng, np.array([cur]), np.array([h[0]]), np.array([h[-2]]),
                              *args)
        return self.model._centers[int(nxt[0])].copy()

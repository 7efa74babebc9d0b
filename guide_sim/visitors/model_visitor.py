"""The simulated visitor: the prediction model used as a generator, reacting to what it
perceives of the robot.

At each of its decision steps the visitor samples its goal and next cell from the model given
its own recent positions and the robot's guidance as it perceives it: the behavior the robot's
body executes, with its legibility gain xi scaled by the perceived quality q in [0, 1]
(guide_sim.visitors.reactions): a gesture counts as far as it is seen and points right (q = 1 for
a seen gesture within the perception's tolerance of its target: the paper's model exactly), a
leading robot as far as it is seen. Its body (kinematic or MuJoCo) is then driven to that cell.
``mismatched`` visitors differ from the planner's model, for robustness studies.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from guide_sim.perception.percept import Perceiver, Percept
from guide_sim.visitors.base import RobotCue
from guide_sim.visitors.reactions import reactions_of
from planner.layout import Layout
from planner.prediction import HumanMotionPredictor, PredictionParams

WALKING = 0.1
"""A visitor that moved more than this [m] in its last step walks (and looks where it goes);
less, it stands and looks around."""


def mismatched_prediction(p: PredictionParams) -> PredictionParams:
    """A visitor less rational (beta 0.35 against 0.5) and slower (up to 1.0 m/s against
    1.2 m/s) than the planner's model ``p``."""
    return replace(p, beta_g=0.35, beta_a=0.35, motion=replace(p.motion, speeds=(0.0, 0.5, 1.0)))


class StochasticVisitor:
    """Samples the visitor's next cell each decision step from a prediction model; seeded.

    Args:
        prediction: The model it samples from (the planner's own for ``model``).
        perceiver: Its perception.
        legibility_scale: Multiplies each behavior's xi as this visitor perceives it.
    """

    def __init__(self, layout: Layout, prediction: PredictionParams, seed: int,
                 start_xy: np.ndarray, perceiver: Perceiver, *,
                 legibility_scale: float = 1.0) -> None:
        self.layout = layout
        self.legibility_scale = legibility_scale
        self.perceiver = perceiver
        self.percept: Percept | None = None
        self.sampled: dict[str, float] | None = None
        """It draws no person: every model visitor is the model."""
        self.quality: float | None = None
        """q of the guidance at its last decision (None: no robot)."""
        self._pending: tuple | None = None
        """(model arguments, cue, heading, position) of a step whose gesture may still be
        perceived (None: nothing to reconsider)."""
        self._moved = False
        """The arm was seen moving since the decision."""
        self.model = HumanMotionPredictor(layout, prediction)
        self.period = prediction.motion.t_per_step
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, 0x715170]))
        l = self.model.params.history
        self.history = [int(self.model.snap(layout.to_cell(np.asarray(start_xy, float))))] * (l + 1)

    def heading(self) -> float | None:
        """Its walking direction [rad] over its last step (None: it stood)."""
        a, b = (self.model.cell_center(c) for c in self.history[-2:])
        d = b - a
        return math.atan2(d[1], d[0]) if float(np.hypot(*d)) > WALKING else None

    def decide(self, visitor_xy: np.ndarray, cue: RobotCue | None) -> np.ndarray:
        """Next target position [m] (a cell centre) from the measured position."""
        cur = int(self.model.snap(self.layout.to_cell(np.asarray(visitor_xy, float))))
        self.history = self.history[1:] + [cur]
        h = self.history
        cells = (np.array([cur]), np.array([h[0]]), np.array([h[-2]]))
        self._pending = None
        if cue is None:
            self.percept = self.quality = None
            return self._draw(cells, None)
        heading = self.heading()
        self.percept = self.perceiver.perceive(cue.bodies, heading=heading,
                                               utterance=cue.utterance, aim_xyz=cue.aim_xyz)
        self.quality = self._quality(cue, self.percept)
        if self.quality < 1.0 and cue.aim_xyz is not None:
            self._pending = (cells, cue, heading, np.asarray(visitor_xy, float).copy())
            self._moved = False
        return self._draw(cells, cue)

    @property
    def watching(self) -> bool:
        """Whether the gesture of its step may still change its mind (guide_sim.visitors.base
        .watches): it did not perceive it fully at its decision and has not reconsidered."""
        return self._pending is not None

    def reconsider(self, visitor_xy: np.ndarray, cue: RobotCue, remaining: float
                   ) -> np.ndarray | None:
        """During a gesture step, every control period: once the gesture it did not perceive
        fully at its decision conveys its target (q = 1), or is held with a better q after it
        was seen moving, its step drawn again from the decision's state with that q; returns
        the new target for the ``remaining`` [s] of the step (the new draw's velocity from
        where it is), else None. At most once per step."""
        if self._pending is None:
            return None
        cells, first, heading, start = self._pending
        percept = self.perceiver.perceive(cue.bodies, heading=heading, utterance=cue.utterance,
                                          aim_xyz=cue.aim_xyz, read=False)
        motion = self.perceiver.arm_motion(cue.bodies)
        held = motion == "held" and self._moved
        self._moved = self._moved or motion == "moving"
        q = self._quality(first, percept)
        if not (q >= 1.0 or (held and q > self.quality)):
            return None
        self._pending = None
        self.percept, self.quality = percept, q
        velocity = (self._draw(cells, first) - start) / self.period
        return np.asarray(visitor_xy, float) + velocity * remaining

    def _quality(self, cue: RobotCue, percept: Percept) -> float:
        return reactions_of(cue.behavior.kind).quality(percept, self.perceiver.params)

    def _draw(self, cells: tuple, cue: RobotCue | None) -> np.ndarray:
        """A cell centre [m] drawn from the model, with the robot's guidance at the visitor's
        current q (none without a cue)."""
        if cue is None:
            args: tuple = (None, None, None)
        else:
            b = cue.behavior
            assert self.quality is not None
            args = (np.asarray(cue.position_xy, float)[None],
                    np.array([b.legibility_gain * self.legibility_scale * self.quality]),
                    np.array([b.sample_radius]))
        nxt = self.model.step(self.rng, *cells, *args)
        return self.model.cell_center(int(nxt[0]))

    def steer(self, sim_time: float, visitor_xy: np.ndarray, robot_xy: np.ndarray
              ) -> tuple[np.ndarray, float] | None:
        """The model visitor walks straight to its sampled cell."""
        return None

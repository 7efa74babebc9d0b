"""An example guide plug-in: always point at the target path's next turn.

It implements the Guide protocol (planner/guide.py) with planner-level code only (numpy and
the planner package, no simulator): every decision period it computes the visitor's target
path to the destination, points at the path's next turn (or at the destination board once no
turn is left) and stands beside the path a little ahead of the visitor, where an arm has room.

It ships inside the package, so it runs from any directory wherever guide-sim is installed
(docs/guides.md)::

    guide-sim run scene1 --kinematic --planner guide_sim.examples.next_turn:NextTurnGuide
    guide-sim experiment --kinematic --trials 5 \
        --planners mcts,apf,guide_sim.examples.next_turn:NextTurnGuide
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from planner.behaviors import Behavior
from planner.cost import GuidingMap
from planner.guide import Command, Observation
from planner.layout import Layout
from planner.mcts_guide import pointing_cue
from planner.mdp import MotionModel
from planner.paths import truncate

if TYPE_CHECKING:  # only for the types: the trial hands these in
    from guide_sim.config.trial_config import TrialConfig
    from guide_sim.scene import Scene

AHEAD = 2.0
"""Where the robot stands: this far [m] along the target path from the visitor ..."""
BESIDE = (1.0, -1.0, 1.5, -1.5)
"""... and this far [m] to its left (+) or right (-), the first spot with room for an arm."""


class NextTurnGuide:
    """Points at the next turn of the visitor's target path, standing beside the path.

    Built by the registry with :meth:`from_scene`, from the trial's configuration: its
    pointing behavior and the visitor's motion model are the trial's (``--set
    behaviors.pointing.*`` or ``prediction.motion.*`` change them here too), never copies.
    """

    name = "next-turn"

    def __init__(self, layout: Layout, pointing: Behavior, motion: MotionModel) -> None:
        self.layout = layout
        self.guiding = GuidingMap(layout)
        self.spacing = motion.nominal_speed * motion.t_per_step  # target path resolution [m]
        self.behavior = pointing

    @classmethod
    def from_scene(cls, scene: Scene, config: TrialConfig) -> NextTurnGuide:
        """The guide for ``scene`` with the trial's pointing behavior and motion model."""
        return cls(scene.layout, config.behaviors["pointing"], config.prediction.motion)

    def command(self, obs: Observation) -> Command:
        visitor = np.asarray(obs.visitor_xy, float)
        target = self.guiding.target_path(visitor, self.spacing)
        point_at, utterance = pointing_cue(self.layout, target, visitor)
        return Command(self.behavior, self.spot(target.points), point_at, utterance)

    def spot(self, path: np.ndarray) -> np.ndarray:
        """Beside the path AHEAD metres on: the first of the BESIDE offsets that is inside the
        hall, out of the avoid areas and has the gesture's clearance; else the roomiest."""
        ahead = truncate(path, AHEAD)
        p = ahead[-1]
        u = ahead[-1] - ahead[-2] if len(ahead) > 1 else np.array([1.0, 0.0])
        u = u / max(float(np.linalg.norm(u)), 1e-9)
        left = np.array([-u[1], u[0]])
        spots = p + np.array(BESIDE)[:, None] * left  # (k, 2)
        L = self.layout
        clearance = np.where(L.inside_hall(spots), L.lookup(L.clearance, spots), -np.inf)
        ok = (clearance >= self.behavior.clearance) & ~L.lookup(L.avoid, spots)
        return spots[int(np.argmax(ok))] if ok.any() else spots[int(np.argmax(clearance))]

"""Beckoning in the closed loop: the executor of its kind (the behavior's record and its
prediction values: planner.behaviors.BECKONING; how the visitors perceive it:
guide_sim.visitors.reactions).

The executor (``drive-then-beckon``) drives to the step's spot as a pointing step does (no
further than the behavior's speed allows in a decision period, at
``execution.gesture_drive_speed``), stops, turns to the visitor, waves it over with the arm on
its side (guide_sim.sim.arm.beckon.Beckon: the pointing IK's raise towards the visitor, then strokes
towards the body), looks at it and calls "Please follow me to board C." (said once while the
beckoning continues, by the loop's Speech). Where the arm lacks room (the behavior's
clearance, checked as for pointing), where the visitor is within the arm's reach (that
clearance plus the visitor's body radius: the wave would touch it), or
``execution.arm_gestures`` is false, it turns, looks and calls with its arms at rest: still
beckoning; an arm that waves comes down when either happens during the step.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from guide_sim.sim.arm.arm_motion import executing
from guide_sim.sim.arm.beckon import Beckon
from guide_sim.sim.arm.side import target_side
from guide_sim.sim.plants.plant import Plant
from guide_sim.trial.execution import Execution, ExecutionContext
from planner.guide import Command

if TYPE_CHECKING:  # a Literal, for annotations only: names.py loads MuJoCo
    from guide_sim.sim.names import Side


def call_sentence(board: str) -> str:
    """What a beckoning robot says."""
    return f"Please follow me to board {board}."


class BeckoningExecutor:
    """Drive to the spot, stop, turn to the visitor, wave it over where there is room for the
    arm, look at it and call it."""

    def __init__(self, context: ExecutionContext) -> None:
        self.context = context
        self._facing: float | None = None
        self._clearance = 0.0
        self._near = 0.0
        self._arm: tuple[Side, np.ndarray] = ("left", np.zeros(3))
        """The waving arm's side and the point it is raised towards [m]."""
        self.waving = False
        """An arm is commanded to wave this step."""

    def start(self, plant: Plant, cmd: Command) -> Execution:
        ctx, p = self.context, self.context.params
        spot, room = ctx.drive_to_gesture_spot(plant, cmd)
        visitor = plant.visitor_xy()
        pose = plant.robot_pose()
        d = visitor - spot
        self._facing = math.atan2(d[1], d[0]) if float(np.hypot(*d)) > 1e-6 else pose[2]
        self._clearance = cmd.behavior.clearance
        plant.face(self._facing)
        self._near = cmd.behavior.clearance + ctx.layout.human_radius
        # The arm on the visitor's side of the base as it stands (before it turns).
        waving = plant.gesturing_arm if executing(plant, Beckon) is not None else None
        side = target_side(pose, visitor, waving, p.side_hysteresis)
        self._arm = (side, np.array([*visitor, ctx.config.beckon.aim_height]))
        self.waving = room and p.arm_gestures and not self._within_reach(spot, visitor) \
            and ctx.arm_clear_of_people(plant, *self._arm)
        if self.waving:
            side, toward = self._arm
            plant.gesture(side, Beckon(toward, ctx.config.beckon), base_yaw=self._facing)
        else:
            plant.rest_arms()
        plant.look_at(np.array([*visitor, p.head_height]))
        return Execution(call_sentence(ctx.scene.task.destination), None, gesturing=True)

    def tick(self, plant: Plant) -> None:
        """Keep turned to the visitor; lower the arm once the base lacks room for it, the
        visitor comes within its reach or a person into its way."""
        plant.face(self._facing)
        if not self.waving:
            return
        ctx = self.context
        xy = plant.robot_xy()
        if not ctx.arm_room.enough(np.vstack([xy, ctx.stop_point(xy)]), self._clearance) \
                or self._within_reach(xy, plant.visitor_xy()) \
                or not ctx.arm_clear_of_people(plant, *self._arm):
            plant.rest_arms()
            self.waving = False

    def _within_reach(self, robot_xy: np.ndarray, visitor_xy: np.ndarray) -> bool:
        """The visitor's body within the arm's reach (the behavior's clearance) of the base
        centre: a wave there would touch it, and a visitor that close is called by voice."""
        d = np.asarray(visitor_xy, float) - np.asarray(robot_xy, float)
        return float(np.hypot(*d)) < self._near

"""Pointing as an arm motion: the arm's pointing ray through a target, solved by the pointing
IK (guide_sim.sim.arm.gestures) from the configuration it starts in; a new target for the arm
that already points re-aims the motion under way at ``gesture.reaim_speed``, else the arm
moves there in ``gesture.gesture_duration``; the other arm rests."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from guide_sim.sim.arm.arm_motion import Arm, ArmMotion

if TYPE_CHECKING:  # annotations only: these load MuJoCo and mink
    from guide_sim.sim.arm.gestures import Gesture
    from guide_sim.sim.names import Side


class PointAt:
    """Point ``side``'s arm at ``target_xyz`` [m].

    Attributes:
        target_xyz: (3,) the world point pointed at [m].
        solution: The IK solution the arm executes (None before it starts, and on a plant
            that poses the arm ideally).
    """

    def __init__(self, target_xyz: np.ndarray) -> None:
        self.target_xyz = np.asarray(target_xyz, float).copy()
        self.solution: Gesture | None = None

    @property
    def aim_xyz(self) -> np.ndarray:
        return self.target_xyz

    def start(self, arm: Arm, side: Side, q: np.ndarray,
              previous: ArmMotion | None) -> ArmMotion:
        """Solve the IK from ``q``, warm-started from the pose being executed when the same
        arm keeps pointing."""
        t, p = arm.sim_time, arm.solver.params
        servo = arm.arm_servo(side)
        again = isinstance(previous, PointAt)
        if again:
            q[arm.arm_qpos_adr(side)] = servo.goal
        g = arm.solver.solve_pointing(q, self.target_xyz, side=side)
        if again:
            servo.reaim(g.q_arm, t, p.reaim_speed)
        else:
            servo.move(g.q_arm, t, p.gesture_duration)
        arm.rest_arm("right" if side == "left" else "left")
        self.solution = g
        return self

    def tick(self, arm: Arm, side: Side) -> None:
        """A pointing arm holds its solution (the executor re-aims it as the base moves)."""

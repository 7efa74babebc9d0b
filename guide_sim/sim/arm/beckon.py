"""The beckoning wave as an arm motion (:class:`Beckon`): the arm on the visitor's side raised
towards it, then drawn back towards the body and out again, stroke after stroke (parameters
``beckon.*``, guide_sim.sim.params.BeckonParams).

The raised pose is the pointing IK's (guide_sim.sim.arm.gestures, the same mink solve) aimed at
the visitor's chest; the stroke towards the body bends the elbow by ``curl`` more. The arm's
minimum-jerk motion (guide_sim.sim.motion) carries each stroke: a stroke starts when the
previous one (or the raise) has ended.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from guide_sim.sim.arm.arm_motion import Arm, ArmMotion
from guide_sim.sim.params import BeckonParams

if TYPE_CHECKING:  # annotations only: these load MuJoCo and mink (a kinematic trial builds
    # a Beckon without either)
    from guide_sim.sim.arm.gestures import GestureSolver
    from guide_sim.sim.motion import MinimumJerk
    from guide_sim.sim.names import Side

ELBOW = "elbow"
"""The joint the stroke bends (its index in an arm's joint vector: names.ARM_JOINT_SUFFIXES)."""


def beckon_poses(solver: GestureSolver, q_current: np.ndarray, side: Side,
                 toward_xyz: np.ndarray, params: BeckonParams) -> tuple[np.ndarray, np.ndarray]:
    """(out, in) joint targets (6,) [rad] of ``side``'s arm: pointing at ``toward_xyz`` [m]
    from pose ``q_current`` (full qpos), and the same with the elbow bent by ``curl`` more,
    inside its range less the IK's limit margin."""
    from guide_sim.sim import names  # loads MuJoCo: only where the arm is simulated

    elbow = names.ARM_JOINT_SUFFIXES.index(ELBOW)
    out = solver.solve_pointing(q_current, toward_xyz, side=side).q_arm
    joint = solver.model.joint(names.ARM_JOINTS[side][elbow])
    lo, hi = (float(v) for v in joint.range)
    margin = solver.params.limit_margin
    inward = out.copy()
    inward[elbow] = min(max(out[elbow] + params.curl, lo + margin), hi - margin)
    if inward[elbow] - out[elbow] < 0.5 * params.curl:  # an elbow near its end: unbend
        inward[elbow] = max(out[elbow] - params.curl, lo + margin)
    return out, inward


class BeckonWave:
    """One arm's wave between its ``out`` and ``in`` poses, a stroke of ``stroke`` [s] each
    time the arm's motion has arrived (the raise to ``out`` is already under way)."""

    def __init__(self, side: Side, out: np.ndarray, inward: np.ndarray, stroke: float) -> None:
        self.side = side
        self.poses = (np.asarray(out, float), np.asarray(inward, float))
        self.stroke = stroke
        self.strokes = 0
        """Strokes started so far (the raise not counted)."""

    def tick(self, t: float, motion: MinimumJerk) -> None:
        """Start the next stroke at ``t`` [s] once the arm has arrived (before every control
        period)."""
        if motion.arrived(t):
            self.strokes += 1
            motion.move(self.poses[self.strokes % 2], t, self.stroke)


class Beckon:
    """Wave the visitor over with ``side``'s arm, raised towards ``toward_xyz`` [m], with the
    stroke of ``params``; an arm that already waves keeps waving."""

    def __init__(self, toward_xyz: np.ndarray, params: BeckonParams) -> None:
        self.toward_xyz = np.asarray(toward_xyz, float).copy()
        self.params = params
        self.wave: BeckonWave | None = None
        """The wave under way (None before it starts, and on a plant that poses ideally)."""

    @property
    def aim_xyz(self) -> np.ndarray:
        return self.toward_xyz

    def start(self, arm: Arm, side: Side, q: np.ndarray,
              previous: ArmMotion | None) -> ArmMotion:
        """Both arms to rest, then ``side``'s raised to the out pose (the pointing IK from
        ``q``) in ``gesture.gesture_duration``; the strokes follow."""
        if isinstance(previous, Beckon):
            return previous
        for s in ("left", "right"):  # names.SIDES
            arm.rest_arm(s)
        out, inward = beckon_poses(arm.solver, q, side, self.toward_xyz, self.params)
        arm.arm_servo(side).move(out, arm.sim_time, arm.solver.params.gesture_duration)
        self.wave = BeckonWave(side, out, inward, self.params.stroke_duration)
        return self

    def tick(self, arm: Arm, side: Side) -> None:
        assert self.wave is not None
        self.wave.tick(arm.sim_time, arm.arm_servo(side))

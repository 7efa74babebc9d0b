"""The beckoning wave: the arm on the visitor's side raised towards it, then drawn back
towards the body and out again, stroke after stroke (parameters ``beckon.*``,
guide_sim.sim.params.BeckonParams).

The raised pose is the pointing IK's (guide_sim.sim.gestures, the same mink solve) aimed at
the visitor's chest; the stroke towards the body bends the elbow by ``curl`` more. The arm's
minimum-jerk motion (guide_sim.sim.motion) carries each stroke: a stroke starts when the
previous one (or the raise) has ended.
"""

from __future__ import annotations

import numpy as np

from guide_sim.sim import names
from guide_sim.sim.gestures import GestureSolver
from guide_sim.sim.motion import MinimumJerk
from guide_sim.sim.names import Side
from guide_sim.sim.params import BeckonParams

ELBOW = names.ARM_JOINT_SUFFIXES.index("elbow")
"""Index of the elbow in an arm's joint vector (names.ARM_JOINTS)."""


def beckon_poses(solver: GestureSolver, q_current: np.ndarray, side: Side,
                 toward_xyz: np.ndarray, params: BeckonParams) -> tuple[np.ndarray, np.ndarray]:
    """(out, in) joint targets (6,) [rad] of ``side``'s arm: pointing at ``toward_xyz`` [m]
    from pose ``q_current`` (full qpos), and the same with the elbow bent by ``curl`` more,
    inside its range less the IK's limit margin."""
    out = solver.solve_pointing(q_current, toward_xyz, side=side).q_arm
    joint = solver.model.joint(names.ARM_JOINTS[side][ELBOW])
    lo, hi = (float(v) for v in joint.range)
    margin = solver.params.limit_margin
    inward = out.copy()
    inward[ELBOW] = min(max(out[ELBOW] + params.curl, lo + margin), hi - margin)
    if inward[ELBOW] - out[ELBOW] < 0.5 * params.curl:  # an elbow near its end: unbend
        inward[ELBOW] = max(out[ELBOW] - params.curl, lo + margin)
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

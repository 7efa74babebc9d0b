"""Which arm gestures: the one on the target's side of the base.

Used by the pointing IK (guide_sim.sim.arm.gestures) and by the executors that choose an arm;
kept apart from the arm-motion protocol so the IK does not import the protocol that names it.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from guide_sim.sim.names import Side


def lateral_offset(pose: tuple[float, float, float], target_xy: np.ndarray) -> float:
    """Signed distance [m] of a target to the left of the base (+y of its frame)."""
    x, y, yaw = pose
    return -math.sin(yaw) * (target_xy[0] - x) + math.cos(yaw) * (target_xy[1] - y)


def target_side(pose: tuple[float, float, float], target_xy: np.ndarray,
                current: Side | None = None, hysteresis: float = 0.0) -> Side:
    """The arm on the target's side of the base; ``current`` keeps pointing while the target
    is within ``hysteresis`` [m] of the midline (no flapping between arms)."""
    lateral = lateral_offset(pose, target_xy)
    if current is not None and abs(lateral) < hysteresis:
        return current
    return "left" if lateral >= 0.0 else "right"

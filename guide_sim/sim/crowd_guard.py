"""The base's guard against bystanders: never drive into another visitor of the hall.

Bystanders move, so the guides' plans (made for the guided visitor alone) may lead the base
through one. Every control period, after the path follower and before the wall guard
(guide_sim.sim.base_guard), each bystander within reach limits the base's speed *towards* it
to what the base can brake before ``base.safe_gap`` from its centre (the gap the follower
keeps from the visitor), ``sqrt(2 a (d - safe_gap))`` with ``d`` less the drift the servo lag
still adds, plus the speed at which the bystander walks away; inside the gap the base backs
away. The part of the command taken off is turned along the bystander's circle (to the side
the command already leans to, the left when straight at it), so the base goes round a
bystander that stands in its way instead of waiting behind it. Plain floats
(guide_sim.common.planar): it runs every control period.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from guide_sim.common.planar import dot, hypot
from guide_sim.sim.params import DEFAULT_BASE, BaseParams


class CrowdGuard:
    """Filters planar base velocity commands near bystanders.

    Args:
        params: The base's braking rate, ``safe_gap`` and the guard's retreat gain.
        lag: Time constant [s] of the base's velocity servos (0: it moves as commanded).
    """

    def __init__(self, params: BaseParams = DEFAULT_BASE, lag: float = 0.0) -> None:
        self.safe_gap, self.braking = params.safe_gap, params.braking
        self.retreat_gain, self.lag = params.guard.retreat_gain, lag

    def filter_xy(self, x: float, y: float, vx: float, vy: float, vx_now: float,
                  vy_now: float, crowd_xy: Sequence[tuple[float, float]],
                  crowd_v: Sequence[tuple[float, float]]) -> tuple[float, float]:
        """The command (vx, vy) [m/s] of the base at (x, y) moving at (vx_now, vy_now), with
        its approach to each bystander (centres ``crowd_xy`` [m], velocities ``crowd_v``
        [m/s]) limited."""
        speed = max(hypot(vx, vy), hypot(vx_now, vy_now))
        # Farther than this nothing limits the command (a bystander closes at <= 2 m/s).
        reach = self.safe_gap + (speed + 2.0) * self.lag + speed * speed / (2.0 * self.braking)
        reach2 = reach * reach
        for (bx, by), (bvx, bvy) in zip(crowd_xy, crowd_v, strict=True):
            dx, dy = bx - x, by - y
            if dx * dx + dy * dy > reach2:
                continue
            d = hypot(dx, dy)
            if d < 1e-9:
                continue
            nx, ny = dx / d, dy / d  # towards the bystander
            away = dot(bvx, bvy, nx, ny)  # the bystander's speed away from the base
            closing_now = dot(vx_now, vy_now, nx, ny) - away
            gap = d - self.safe_gap - max(closing_now, 0.0) * self.lag
            allowed = (math.sqrt(2.0 * self.braking * gap) if gap >= 0.0
                       else self.retreat_gain * gap) + max(away, 0.0)
            approach = dot(vx, vy, nx, ny)
            if approach <= allowed:
                continue
            k = approach - allowed
            tx, ty = -ny, nx  # left of the line to the bystander
            side = -1.0 if dot(vx, vy, tx, ty) < 0.0 else 1.0
            turn = min(k, max(approach, 0.0))  # only what was driving at it goes round
            vx, vy = vx - k * nx + side * turn * tx, vy - k * ny + side * turn * ty
        return vx, vy

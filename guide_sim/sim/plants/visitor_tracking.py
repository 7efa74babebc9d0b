"""The visitor's body follows its commanded walk: a reference trajectory tracked with
velocity feed-forward and position feedback.

Each command (target, duration) starts a straight reference segment from the body to the
target, walked at constant speed so that it arrives after ``duration`` (a lag left from the
previous step is made up over this one); the body's
velocity servos get the segment's velocity plus ``gain`` times the position error to the
reference, looked ahead by one control period (the servos lag by about m / kv). So the body is
where the visitor model put it at the end of each step, not a fraction of the way there.
On its way the body yields to the robot's base (:func:`yield_to`): a person does not walk
into a robot in front of them.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from guide_sim.common.planar import norm
from guide_sim.sim.params import CONTROL_DT, DEFAULT_VISITOR_BODY


class VisitorTracker:
    """Reference segments for the visitor's body and the tracking error at their ends (plain
    floats: it runs every control period).

    Args:
        start_xy: Where the body starts [m].
        gain: Position feedback gain [1/s] (``visitor_body.tracking_gain``).
        lookahead: The reference is taken this far ahead [s]: one control period.
    """

    def __init__(self, start_xy: np.ndarray, gain: float = DEFAULT_VISITOR_BODY.tracking_gain,
                 lookahead: float = CONTROL_DT) -> None:
        self.gain, self.lookahead = gain, lookahead
        self._sx, self._sy = (float(c) for c in start_xy)
        self._tx, self._ty = self._sx, self._sy
        self._t0 = 0.0
        self._duration = 0.0
        self._pending_end: float | None = None
        self.errors: list[float] = []
        """Distance [m] between each finished segment's target and the body at its end."""

    def command(self, now: float, body_xy: np.ndarray, target_xy: np.ndarray,
                duration: float) -> None:
        """A new segment to ``target_xy``, from ``now`` [s] to ``now + duration``."""
        bx, by = (float(c) for c in body_xy)
        self._finish(now, bx, by)
        self._sx, self._sy = bx, by
        self._tx, self._ty = (float(c) for c in target_xy)
        self._t0 = now
        self._duration = max(0.0, float(duration))
        self._pending_end = now + self._duration

    def finish(self, now: float, body_xy: np.ndarray) -> None:
        """Record the error of the current segment if it has ended by ``now``."""
        self._finish(now, float(body_xy[0]), float(body_xy[1]))

    def _finish(self, now: float, bx: float, by: float) -> None:
        if self._pending_end is not None and now >= self._pending_end - 1e-9:
            self.errors.append(norm(bx - self._tx, by - self._ty))
            self._pending_end = None

    def reference(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(position (2,) [m], velocity (2,) [m/s]) of the reference at time ``t``."""
        x, y, vx, vy = self._reference(t)
        return np.array([x, y]), np.array([vx, vy])

    def _reference(self, t: float) -> tuple[float, float, float, float]:
        if self._duration <= 0.0 or t >= self._t0 + self._duration:
            return self._tx, self._ty, 0.0, 0.0
        s = max(0.0, (t - self._t0) / self._duration)
        dx, dy = self._tx - self._sx, self._ty - self._sy
        return (self._sx + s * dx, self._sy + s * dy,
                dx / self._duration, dy / self._duration)

    def velocity_xy(self, now: float, bx: float, by: float) -> tuple[float, float]:
        """The servo command (vx, vy) [m/s] of the body at (bx, by) [m]: the segment's
        velocity while it lasts, plus feedback on the error to the reference looked ahead (no
        further than the segment's end)."""
        self._finish(now, bx, by)
        rx, ry, _, _ = self._reference(min(now + self.lookahead, self._t0 + self._duration))
        _, _, vx, vy = self._reference(now)
        return vx + self.gain * (rx - bx), vy + self.gain * (ry - by)

    def yielding_velocity_xy(self, now: float, bx: float, by: float, vx_now: float,
                             vy_now: float, ox: float, oy: float, reach: float, lag: float,
                             braking: float) -> tuple[float, float]:
        """:meth:`velocity_xy` of the body at (bx, by) moving at (vx_now, vy_now), then
        :func:`yield_to` the robot's base at (ox, oy) [m]: the control period's command, in
        one compiled call."""
        self._finish(now, bx, by)
        return _tracked_yielding(now, bx, by, vx_now, vy_now, ox, oy, self._sx, self._sy,
                                 self._tx, self._ty, self._t0, self._duration, self.lookahead,
                                 self.gain, reach, lag, braking)


@numba.njit(cache=True)
def yield_to(bx: float, by: float, vx: float, vy: float, vx_now: float, vy_now: float,
             ox: float, oy: float, reach: float, lag: float, braking: float
             ) -> tuple[float, float]:
    """The body's velocity command (vx, vy) [m/s] at (bx, by), moving at (vx_now, vy_now),
    with its approach speed to the robot's base centre (ox, oy) limited to what stops it
    ``reach`` [m] from that centre (the two bodies' radii plus a margin) at ``braking``
    [m/s^2], less the drift its servos' ``lag`` [s] still adds; the speed along the robot is
    kept. Unchanged when it walks away or is far enough to stop in time."""
    dx, dy = bx - ox, by - oy
    d = math.sqrt(dx * dx + dy * dy)
    if d <= 0.0:
        return vx, vy
    nx, ny = dx / d, dy / d  # away from the robot
    approach = -(vx * nx + vy * ny)
    if approach <= 0.0:
        return vx, vy
    gap = d - reach - max(-(vx_now * nx + vy_now * ny), 0.0) * lag
    allowed = math.sqrt(2.0 * braking * gap) if gap > 0.0 else 0.0
    if approach <= allowed:
        return vx, vy
    k = approach - allowed
    return vx + k * nx, vy + k * ny


@numba.njit(cache=True)
def _reference_at(t: float, sx: float, sy: float, tx: float, ty: float, t0: float,
                  duration: float) -> tuple[float, float, float, float]:
    """VisitorTracker._reference compiled (the same operations in the same order)."""
    if duration <= 0.0 or t >= t0 + duration:
        return tx, ty, 0.0, 0.0
    s = (t - t0) / duration
    s = s if s > 0.0 else 0.0  # max(0.0, s)
    dx, dy = tx - sx, ty - sy
    return sx + s * dx, sy + s * dy, dx / duration, dy / duration


@numba.njit(cache=True)
def _tracked_yielding(now: float, bx: float, by: float, vx_now: float, vy_now: float,
                      ox: float, oy: float, sx: float, sy: float, tx: float, ty: float,
                      t0: float, duration: float, lookahead: float, gain: float, reach: float,
                      lag: float, braking: float) -> tuple[float, float]:
    """VisitorTracker.velocity_xy's command (without recording the error) yielding to the
    robot (yield_to), compiled."""
    ahead, end = now + lookahead, t0 + duration
    rx, ry, _, _ = _reference_at(end if end < ahead else ahead, sx, sy, tx, ty, t0, duration)
    _, _, vx, vy = _reference_at(now, sx, sy, tx, ty, t0, duration)
    return yield_to(bx, by, vx + gain * (rx - bx), vy + gain * (ry - by), vx_now, vy_now, ox,
                    oy, reach, lag, braking)

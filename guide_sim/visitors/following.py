"""Following a leader as people do: pursuit of its delayed position, speed matching towards a
gap (guide_sim.visitors.params.FollowerParams for the values and their sources).

Every control period the follower sees the leader as it was ``delay`` seconds ago (Rio, Rhea
& Warren 2014; Fehrenbach et al. 2015) and

- **steers at it**: its walking direction points at the leader's delayed position, not along
  the leader's path, so it cuts the leader's corners (the pursuit of Gockley, Forlizzi &
  Simmons 2007, "Natural person-following behavior for social robots", HRI: people follow
  the person, not the path); a follower with a side offset steers at its place that far to
  the side of the leader's walking direction instead (between single file and walking
  abreast, as pairs walk at low density: Moussaid et al. 2010, "The walking behaviour of
  pedestrian social groups and its impact on crowd dynamics", PLoS ONE 5(4):e10047);
- **matches its speed**: its acceleration nulls the difference between the leader's delayed
  speed and its own (Rio et al. 2014's speed model), and relaxes its speed towards what the
  spacing allows (Fehrenbach et al. 2015's relaxation), V(d) = v_free * clip((d - d_stop) /
  (gap - d_stop), 0, 1): its free speed at the gap or beyond, a stop at its personal distance
  (Jelic et al. 2012: speed grows with the spacing between 1.1 and 3 m; beside the leader,
  the spacing to its place, where it may stand):

      dv/dt = c (|v_leader(t - delay)| - v) + (V(d(t - delay)) - v) / T,

  d(t - delay) the spacing between both bodies as they were a delay ago: for a leader at
  constant speed the follower settles at the spacing where V(d) is the leader's speed.

:class:`Pursuit` holds the leader's track and the follower's speed; it knows nothing of
obstacles or of sight (the visitor walks its command with navground, and only feeds it the
leader while it sees it).
"""

from __future__ import annotations

from collections import deque

import numpy as np

from guide_sim.visitors.params import FOLLOWER_RAMP

MOVING = 0.2
"""A leader slower than this [m/s] stands: its walking direction is the last one it had."""

SPEED_WINDOW = 0.2
"""The leader's speed is read over this window [s] of its track (a walker judges speed over a
fraction of a step, not from one control period)."""


class Pursuit:
    """The follower's view of its leader and its own walking speed.

    Args:
        delay: The follower's reaction delay [s].
        gap: The spacing [m] at which it walks at its free speed.
        side_offset: How far [m] to the side of the leader's track it walks (> 0 its left,
            < 0 its right, 0 right behind it).
        free_speed: Its free speed [m/s].
        stop_distance: The spacing [m] at which it stops (its personal distance, centre to
            centre).
        speed_gain: c [1/s].
        relaxation: T [s].
        max_speed: Its fastest walk [m/s].
    """

    def __init__(self, *, delay: float, gap: float, free_speed: float, stop_distance: float,
                 speed_gain: float, relaxation: float, max_speed: float,
                 side_offset: float = 0.0) -> None:
        if gap < stop_distance + 1e-3:  # a drawn gap inside its stop distance (the
            gap = stop_distance + FOLLOWER_RAMP  # configuration keeps the mean outside)
        self.delay, self.gap, self.free_speed = delay, gap, free_speed
        self.side_offset = side_offset
        self._heading: np.ndarray | None = None
        self.stop_distance = stop_distance
        self.speed_gain, self.relaxation, self.max_speed = speed_gain, relaxation, max_speed
        self.speed = 0.0
        self._track: deque[tuple[float, np.ndarray]] = deque()
        self._own: deque[tuple[float, np.ndarray]] = deque()

    def reset(self, speed: float) -> None:
        """Forget the leader's track (a new leader, or one seen again); walk on at ``speed``."""
        self._track.clear()
        self._own.clear()
        self._heading = None
        self.speed = float(min(max(speed, 0.0), self.max_speed))

    def see(self, time: float, leader_xy: np.ndarray) -> None:
        """The leader seen at ``leader_xy`` [m] at ``time`` [s]."""
        self._track.append((float(time), np.asarray(leader_xy, float).copy()))
        horizon = time - self.delay - 2.0 * SPEED_WINDOW
        while len(self._track) > 2 and self._track[1][0] < horizon:
            self._track.popleft()

    @property
    def has_track(self) -> bool:
        return bool(self._track)

    @staticmethod
    def _at(track: deque[tuple[float, np.ndarray]], time: float) -> np.ndarray:
        """A track's position at ``time`` (interpolated; its oldest or latest sample
        outside it)."""
        ts = [t for t, _ in track]
        if time <= ts[0]:
            return track[0][1]
        if time >= ts[-1]:
            return track[-1][1]
        i = int(np.searchsorted(ts, time))
        (t0, a), (t1, b) = track[i - 1], track[i]
        w = (time - t0) / max(t1 - t0, 1e-9)
        return a + w * (b - a)

    def leader(self, time: float) -> tuple[np.ndarray, float]:
        """(position (2,) [m], speed [m/s]) of the leader as the follower sees it at
        ``time``: as it was ``delay`` earlier."""
        seen = time - self.delay
        p = self._at(self._track, seen)
        speed = float(np.linalg.norm(p - self._at(self._track, seen - SPEED_WINDOW)))
        return p, speed / SPEED_WINDOW

    def desired_speed(self, spacing: float) -> float:
        """V(d) [m/s]: the speed the spacing ``spacing`` [m] to its place allows."""
        near = max(0.0, self.stop_distance - abs(self.side_offset))
        s = (spacing - near) / (self.gap - self.stop_distance)
        return self.free_speed * float(min(max(s, 0.0), 1.0))

    def place(self, leader_xy: np.ndarray, leader_speed: float, time: float) -> np.ndarray:
        """Where beside the leader at ``leader_xy`` it walks: ``side_offset`` to the side of
        the leader's walking direction (the last one while the leader stands)."""
        if not self.side_offset:
            return leader_xy
        if leader_speed > MOVING:
            d = leader_xy - self._at(self._track, time - self.delay - SPEED_WINDOW)
            self._heading = d / max(float(np.linalg.norm(d)), 1e-9)
        if self._heading is None:
            return leader_xy
        normal = np.array([-self._heading[1], self._heading[0]])
        return leader_xy + self.side_offset * normal

    def command(self, time: float, follower_xy: np.ndarray, dt: float
                ) -> tuple[np.ndarray, float]:
        """(the point it steers at (2,) [m], its speed [m/s]) for the next ``dt`` [s]."""
        xy = np.asarray(follower_xy, float)
        self._own.append((float(time), xy.copy()))
        while len(self._own) > 2 and self._own[1][0] < time - self.delay - SPEED_WINDOW:
            self._own.popleft()
        leader, v_leader = self.leader(time)
        target = self.place(leader, v_leader, time)
        # The spacing it reacts to is the one it saw a delay ago (both bodies then).
        spacing = float(np.linalg.norm(target - self._at(self._own, time - self.delay)))
        accel = (self.speed_gain * (v_leader - self.speed)
                 + (self.desired_speed(spacing) - self.speed) / self.relaxation)
        self.speed = float(min(max(self.speed + accel * dt, 0.0), self.max_speed))
        return target, self.speed

"""Minimum-jerk motion of position-servo targets (Flash & Hogan 1985; Flash & Henis 1991).

Flash & Hogan (1985, "The coordination of arm movements: an experimentally confirmed
mathematical model", J. Neurosci. 5(7):1688-1703) found that human point-to-point arm movements
minimise the integrated squared jerk; for a movement of duration T from rest to rest the
solution is

    q(t) = q0 + (qf - q0) s(t / T),   s(tau) = 10 tau^3 - 15 tau^4 + 6 tau^5,

whose velocity is zero at both ends and peaks at tau = 1/2 with 1.875 (qf - q0) / T.

When the goal changes while a movement is under way, people do not stop and restart: Flash &
Henis (1991, "Arm trajectory modifications during reaching towards visual targets",
J. Cogn. Neurosci. 3(3):220-230) found the modified movement to be the original one, continued
unchanged, plus a second minimum-jerk movement from the old goal to the new one that starts
at the change. :class:`MinimumJerk` does exactly that: every new goal adds such a correction
(a sub-movement from rest) to the commanded motion. So a new profile starts from the commanded
position at that instant with the commanded velocity and acceleration carried over (the
corrections under way keep theirs, the new one adds none at its start): the servo targets stay
continuous up to their acceleration however often the goal changes, and their speed stays
bounded by the sum of the sub-movements' peaks (a restart that had to absorb the velocity under
way in a short remaining time would whip the arm).
"""

from __future__ import annotations

import importlib

import numpy as np

PEAK_FACTOR = 1.875
"""Peak speed of a rest-to-rest minimum-jerk movement over its mean speed, s'(1/2) = 15/8."""


def _clip_ufunc() -> np.ufunc:
    """The ufunc that ``np.clip`` calls for float bounds (its Python wrapper costs ~2.5 us a
    call, the servo targets need two per moving joint group every control period)."""
    for name in ("numpy._core.umath", "numpy.core.umath"):
        try:
            return importlib.import_module(name).clip
        except (ImportError, AttributeError):
            continue
    return np.clip


_clip = _clip_ufunc()


def s_curve(tau: np.ndarray) -> np.ndarray:
    """The normalised minimum-jerk position s(tau) (0 before, 1 after [0, 1])."""
    t = _clip(tau, 0.0, 1.0)
    return t * t * t * (10.0 + t * (-15.0 + 6.0 * t))


def s_curve_rate(tau: np.ndarray) -> np.ndarray:
    """ds/dtau = 30 tau^2 (1 - tau)^2 (0 outside [0, 1])."""
    t = _clip(tau, 0.0, 1.0)
    return 30.0 * t * t * (1.0 - t) * (1.0 - t)


class MinimumJerk:
    """Servo targets of one joint group (an arm, the head) that follow minimum-jerk movements.

    ``move`` heads for a new goal over a given duration (a gesture); ``reaim`` heads for a new
    goal at the pace of a correction, no faster than a given peak speed (the closed loop's
    re-solves as the base moves). Both add a sub-movement from the current goal to the new one,
    starting at ``t``; the command is the sum of the sub-movements, exactly the goal once the
    last one has ended. A goal equal to the current one changes nothing.

    Args:
        q: The commanded position at ``t`` (n,), at rest there.
        lo, hi: Bounds (n,) of the command (the servos' ctrlrange); goals are clipped into
            them, and so is the command.
    """

    def __init__(self, q: np.ndarray, t: float = 0.0, lo: np.ndarray | None = None,
                 hi: np.ndarray | None = None) -> None:
        q = np.asarray(q, dtype=float)
        self._lo = np.full(q.shape, -np.inf) if lo is None else np.asarray(lo, float)
        self._hi = np.full(q.shape, np.inf) if hi is None else np.asarray(hi, float)
        self._base = np.clip(q, self._lo, self._hi)
        """The goal of the sub-movements already folded in (ended)."""
        self._goal = self._base.copy()
        self._t0 = np.zeros(0)
        self._dur = np.zeros(0)
        self._delta = np.zeros((0, len(q)))
        self._start = float(t)
        self._end = float(t)

    @property
    def goal(self) -> np.ndarray:
        return self._goal.copy()

    def goal_values(self) -> list[float]:
        """The goal as floats (no array made: the closed loop compares it every period)."""
        return self._goal.tolist()

    @property
    def start(self) -> float:
        """When the latest sub-movement started [s]."""
        return self._start

    @property
    def end(self) -> float:
        """When the last sub-movement ends [s]: from then on the command is the goal."""
        return self._end

    def arrived(self, t: float) -> bool:
        """True once every sub-movement has ended."""
        return t >= self.end

    def moving(self, t: float, dt: float) -> bool:
        """True if the command at ``t`` may differ from the one at ``t - dt`` (a caller that
        commands every ``dt`` may skip the others)."""
        return self.end > t - 1.5 * dt

    def state(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Commanded (position, velocity) (n,) at ``t`` [s], unclipped."""
        tau = (t - self._t0) / self._dur
        q = self._base + s_curve(tau) @ self._delta
        v = (s_curve_rate(tau) / self._dur) @ self._delta
        return q, v

    def command(self, t: float) -> np.ndarray:
        """Commanded position (n,) at ``t`` [s], within the bounds."""
        if t >= self._end:
            return self._goal.copy()
        q = self._base + s_curve((t - self._t0) / self._dur) @ self._delta
        return _clip(q, self._lo, self._hi)

    def commands(self, times: np.ndarray) -> np.ndarray:
        """Commanded positions (k, n) at ``times`` (k,) [s], within the bounds: one call for
        the physics steps of a control period."""
        times = np.asarray(times, float)
        if not len(self._t0) or times[0] >= self._end:
            return np.broadcast_to(self._goal, (len(times), len(self._goal)))
        tau = np.subtract.outer(times, self._t0) / self._dur
        q = self._base + s_curve(tau) @ self._delta
        return _clip(q, self._lo, self._hi)

    def move(self, goal: np.ndarray, t: float, duration: float) -> None:
        """Head for ``goal`` with a movement of ``duration`` [s] starting at ``t``."""
        if not duration > 0.0:
            raise ValueError(f"duration must be > 0, got {duration}")
        self._add(goal, t, lambda delta: duration)

    def reaim(self, goal: np.ndarray, t: float, peak_speed: float) -> None:
        """Head for ``goal`` with a correction that peaks at ``peak_speed`` [rad/s]: it lasts
        1.875 * max|goal - old goal| / peak_speed (a small correction is quick, a jump of the
        goal no faster than that)."""
        if not peak_speed > 0.0:
            raise ValueError(f"peak_speed must be > 0, got {peak_speed}")
        self._add(goal, t,
                  lambda delta: max(PEAK_FACTOR * float(np.max(np.abs(delta))) / peak_speed,
                                    1e-3))

    def hold(self, t: float, dt: float) -> np.ndarray:
        """Stop the motion for ``dt`` [s] from ``t``: the command (returned, within the
        bounds) stays what it is at ``t``, and every sub-movement under way resumes after
        ``dt`` where it stopped (its clock shifted; a protective stop of the arm,
        guide_sim.sim.plants.arm_hold)."""
        q = self.command(t)
        if t < self._end:
            active = self._t0 + self._dur > t
            self._t0 = np.where(active, self._t0 + dt, self._t0)
            self._start += dt
            self._end += dt
        return q

    def _add(self, goal: np.ndarray, t: float, duration_of) -> None:
        goal = _clip(np.asarray(goal, dtype=float), self._lo, self._hi)
        if bool((goal == self._goal).all()):  # np.array_equal: same shape, same values
            return
        ends = self._t0 + self._dur
        ended = ends <= t
        if ended.any():  # fold the finished sub-movements into the base
            self._base = self._base + self._delta[ended].sum(axis=0)
            self._t0, self._dur = self._t0[~ended], self._dur[~ended]
            self._delta = self._delta[~ended]
            ends = ends[~ended]
        delta = goal - self._goal
        t, duration = float(t), float(duration_of(delta))
        self._t0 = np.concatenate((self._t0, (t,)))
        self._dur = np.concatenate((self._dur, (duration,)))
        self._delta = np.concatenate((self._delta, delta[None]))
        self._goal, self._start = goal, t
        end = t + duration
        if len(ends):  # as np.max over every end: a NaN anywhere stays NaN
            last = float(ends.max())
            end = end if end > last or end != end else last
        self._end = end

"""Whether a physics simulation stayed valid: MuJoCo warnings, resets, non-finite state.

MuJoCo answers a bad state (NaN, inf or a value beyond 1e10 in qpos, qvel or qacc) by warning
and *resetting* the data to the model's initial state, then carries on; a full contact or
constraint buffer, bad controls or bad inertia are warnings too. Any of them means what follows
is no longer the trial that was asked for, so a plant checks every control period and raises
:class:`PhysicsDivergedError`, which the closed loop records as an invalid trial.
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np


class PhysicsDivergedError(Exception):
    """The simulation became unstable at ``sim_time`` [s]; ``reason`` says how."""

    def __init__(self, reason: str, sim_time: float) -> None:
        super().__init__(f"{reason} (at t = {sim_time:.3f} s)")
        self.reason, self.sim_time = reason, sim_time


def _warning_text(index: int, info: int) -> str:
    import mujoco

    name = mujoco.mjtWarning(index).name.removeprefix("mjWARN_")
    return f"MuJoCo warning {name}: {' '.join(mujoco.mju_warningText(index, info).split())}"


@numba.njit(numba.int64(numba.float64[:], numba.float64[:], numba.float64[:]), cache=True)
def _first_nonfinite(qpos: np.ndarray, qvel: np.ndarray, qacc: np.ndarray) -> int:
    """0, 1, 2: the first of qpos, qvel, qacc holding a non-finite value; -1: none (as
    ``np.isfinite(a).all()`` on each, without the temporary arrays)."""
    for i, values in enumerate((qpos, qvel, qacc)):
        for v in values:
            if not math.isfinite(v):
                return i
    return -1


class StabilityMonitor:
    """Watches one MjData between calls of :meth:`check` (cost: ~1 us per call: the data's
    arrays are read through views taken once, as MjData never moves its buffers)."""

    def __init__(self, data: Any) -> None:
        self._data = data
        self._counts = data.warning.number
        """A view of the warning counters (reading ``data.warning.number`` costs ~3 us)."""
        self._state = (data.qpos, data.qvel, data.qacc)
        self._warnings = np.array(self._counts, copy=True)
        self._warning_bytes = self._warnings.tobytes()
        self._time = float(data.time)

    def check(self, data: Any) -> None:
        """Raise PhysicsDivergedError if a warning counter grew, time went back (a reset), or the
        state is not finite, since the last call."""
        if data is not self._data:
            raise ValueError("StabilityMonitor.check: not the MjData it watches")
        t0, t = self._time, float(data.time)
        counts = self._counts
        if counts.tobytes() != self._warning_bytes:  # a counter moved: did one grow?
            grew = np.flatnonzero(counts > self._warnings)
            if grew.size:
                i = int(grew[0])
                raise PhysicsDivergedError(_warning_text(i, int(data.warning.lastinfo[i])), t0)
            self._warnings = np.array(counts, copy=True)
            self._warning_bytes = self._warnings.tobytes()
        if t < t0:
            raise PhysicsDivergedError(f"the simulation was reset (time went from {t0:.3f} s back "
                                  f"to {t:.3f} s)", t0)
        bad = _first_nonfinite(*self._state)
        if bad >= 0:
            raise PhysicsDivergedError(f"non-finite {('qpos', 'qvel', 'qacc')[bad]}", t0)
        self._time = t

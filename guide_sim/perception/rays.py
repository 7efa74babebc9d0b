"""Half-lines and angles between directions: the geometry the perception of a gesture reads."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DOWN = np.array([0.0, 0.0, -1.0])


@dataclass(frozen=True)
class Ray:
    """A half-line: ``origin`` (3,) [m] and unit ``direction`` (3,)."""

    origin: np.ndarray
    direction: np.ndarray

    def at(self, t: float) -> np.ndarray:
        return self.origin + t * self.direction


def norm(x: np.ndarray) -> float:
    """``float(np.linalg.norm(x))`` of a vector, without numpy's dispatch (a few us per
    call, every control period of a gesture): what it computes for a float64 vector, the
    square root of the dot product of the vector's contiguous copy with itself (the same
    BLAS call on the same memory, so the same bits); any other input goes through numpy."""
    if type(x) is np.ndarray and x.dtype == _FLOAT64 and x.ndim == 1:
        flat = x.ravel(order="K")
        return math.sqrt(flat.dot(flat))
    return float(np.linalg.norm(x))


_FLOAT64 = np.dtype(np.float64)


def angle(u: np.ndarray, v: np.ndarray) -> float:
    """The angle [rad] between two vectors."""
    nu, nv = norm(u), norm(v)
    if nu < 1e-12 or nv < 1e-12:
        return math.pi
    return math.acos(max(-1.0, min(1.0, float(np.dot(u, v)) / (nu * nv))))

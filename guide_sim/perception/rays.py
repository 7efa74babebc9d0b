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


def angle(u: np.ndarray, v: np.ndarray) -> float:
    """The angle [rad] between two vectors."""
    nu, nv = float(np.linalg.norm(u)), float(np.linalg.norm(v))
    if nu < 1e-12 or nv < 1e-12:
        return math.pi
    return math.acos(max(-1.0, min(1.0, float(np.dot(u, v)) / (nu * nv))))

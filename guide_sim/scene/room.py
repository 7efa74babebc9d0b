"""Room in the hall: the exact clearance of every grid cell centre, and the one
grid-then-exact check of whether points have a given room.

:func:`clearance_grid` is the exact distance (Scene.clearance, board panels included) of each
cell centre of the scene's layout to walls, obstacles and board panels, computed once per
scene and process; the distance is 1-Lipschitz, so the grid decides wherever a point is clear
either way by more than :func:`grid_slack` (half a cell diagonal), and the exact distance
decides the rest. The base guard (guide_sim.sim.plants.base_guard) reads the same grid every control
period; :class:`Room` answers whether points have room (an arm swung out from the base).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from guide_sim.scene.model import Scene

FEW_POINTS = 4
"""Room.enough checks this many points or fewer on floats, more with arrays."""


@functools.lru_cache(maxsize=8)
def clearance_grid(scene: Scene) -> np.ndarray:
    """The exact clearance [m] of each cell centre of the scene's layout to walls, obstacles
    and board panels, flat (read-only; computed once per scene and process: ~10 ms)."""
    grid = np.ascontiguousarray(scene.clearance(scene.layout.flat_centers(), boards=True))
    grid.flags.writeable = False
    return grid


def grid_slack(scene: Scene) -> float:
    """How far [m] the exact clearance may differ from the grid's at its cell's centre: half a
    cell diagonal."""
    return scene.layout.cell * math.sqrt(0.5)


class Room:
    """Whether points have at least a given room [m] to walls, obstacles and board panels
    (the exact distance): the grid where it is sure, the exact distance elsewhere."""

    def __init__(self, scene: Scene) -> None:
        self.scene = scene
        self.layout = scene.layout
        self._grid = clearance_grid(scene)
        self._grid_values = self._grid.tolist()
        self._slack = grid_slack(scene)

    def enough(self, points_xy: np.ndarray, need: float) -> bool:
        """Whether every point (n, 2) [m] has at least ``need`` [m] of room."""
        pts = np.asarray(points_xy, float).reshape(-1, 2)
        if len(pts) <= FEW_POINTS:  # every control period while pointing: no arrays
            cell, grid, xy = self.layout.cell_index, self._grid_values, pts.tolist()
            g = [grid[cell(x, y)] for x, y in xy]
            if any(v + self._slack < need for v in g):
                return False
            unsure = [(x, y) for (x, y), v in zip(xy, g, strict=True) if v - self._slack < need]
            return all(d >= need for d in self.scene.clearance_xy(unsure, boards=True))
        g = self._grid[self.layout.to_cell(pts)]
        if bool((g + self._slack < need).any()):
            return False
        unsure = g - self._slack < need
        if not unsure.any():
            return True
        return bool((self.scene.clearance(pts[unsure], boards=True) >= need).all())

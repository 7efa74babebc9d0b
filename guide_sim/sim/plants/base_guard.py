"""A safety layer under the base's path follower: never drive into a wall, an obstacle or a
board's panel.

Paths are planned on the grid (free cells: centre clearance > ROBOT_RADIUS = 0.35 m), so
between cell centres a path may pass 0.21 m from an obstacle, and the velocity servos lag a
command (time constant mass / kv = 0.16 s; ~0.1 m of drift after a sharp turn at speed): both
bring the 0.30 m base into contact. The guard limits the commanded speed *towards* each wall,
obstacle and board panel within reach to what the base can brake within the remaining gap,
``sqrt(2 a (d - r))``, with ``d`` the exact distance of the base centre (Scene.surroundings_xy)
less the drift the servo lag still adds at the current approach speed, ``r`` the base's
collision radius plus a margin and ``a`` a braking rate below the base's; inside ``r`` it backs
away. When the base already moves towards one faster than that (whatever the command; standing
or moving away it has nothing to brake, and a base resting a hair inside the margin must not be
held where it stands), the command keeps the current speed along it, so that the whole bounded
force of the servos brakes: they push per axis (100 N each), and a command that also turned
would clip an axis, which turns the force and leaves a fraction of it for braking or even
pushes towards the surface. Every one within reach, not only the nearest: running along a thin
partition at speed, the wall across the end of the passage is farther than the partition until
the base can no longer brake for it. The limits are applied one by one from the farthest to the
nearest; where a later one broke an earlier one (the speed kept along a nearer surface carrying
the base into a farther one, in a corner or at a partition's end), the command becomes the
nearest one that keeps them all: its exact projection onto the intersection of the half-planes
``-v . n <= allowed`` (compiled; nothing near a surface, or every limit kept, leaves it as it
was). The panels stand out of the walls at the height of the torso and the resting arms (which
stay within the base's radius), so they are kept at the same distance. The speed along an
obstacle is kept, so the base slides round it. Both plants (MuJoCo and kinematic) filter their
base commands with it.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from guide_sim.common.planar import hypot
from guide_sim.scene import Scene
from guide_sim.scene.room import clearance_grid, grid_slack
from guide_sim.sim.params import DEFAULT_BASE, BaseParams
from planner.layout import grid_index


@numba.njit(cache=True)
def _clear_by_grid(x: float, y: float, vx: float, vy: float, vx_now: float, vy_now: float,
                   radius: float, lag: float, braking: float, grid: np.ndarray, nx: int,
                   ny: int, cell: float, slack: float) -> tuple[bool, float]:
    """(whether the grid shows nothing within braking reach of the base at (x, y), that reach
    [m]): BaseGuard.filter_xy's first test, compiled (the same operations in the same order)."""
    a, b = hypot(vx, vy), hypot(vx_now, vy_now)
    speed = b if b > a else a  # max(a, b)
    reach = radius + speed * lag + speed * speed / (2.0 * braking)
    return grid[grid_index(y / cell, ny) * nx + grid_index(x / cell, nx)] - slack > reach, reach


NO_WALLS = np.zeros((0, 3))
"""No wall, obstacle or panel within the guard's reach: no limit."""

LIMIT_TOLERANCE = 1e-9
"""How far [m/s] a command may exceed an approach limit and still count as keeping it: the
rounding of the limits' own arithmetic, of a command braked or turned to exactly a limit
(the wall guard's and the separation monitor's; scaling a command for 1e-17 m/s would stop
the base dead)."""


@numba.njit(cache=True)
def keeps_limits(vx: float, vy: float, limits: np.ndarray) -> bool:
    """Whether the command (vx, vy) approaches no surface of ``limits`` (rows: unit direction
    away from it, allowed approach speed [m/s]) faster than allowed."""
    for i in range(limits.shape[0]):
        if -(vx * limits[i, 0] + vy * limits[i, 1]) > limits[i, 2] + LIMIT_TOLERANCE:
            return False
    return True


@numba.njit(cache=True)
def project_onto_limits(vx: float, vy: float, limits: np.ndarray) -> tuple[float, float]:
    """The command nearest (vx, vy) that approaches no surface of ``limits`` (rows as
    :func:`keeps_limits`) faster than allowed: the exact projection onto the intersection of the
    half-planes ``v . n >= -allowed``. The nearest point of a convex polygon is the point
    itself, the foot on one edge's line or a corner where two lines cross, whichever keeps
    every limit and is nearest (a few surfaces are within reach: every pair is cheap). Where
    no command keeps them all (backing away from two opposite surfaces at once), (vx, vy)."""
    n = limits.shape[0]
    best, bx, by = math.inf, vx, vy
    for i in range(n):
        nx, ny, b = limits[i, 0], limits[i, 1], -limits[i, 2]
        k = b - (vx * nx + vy * ny)
        ux, uy = vx + k * nx, vy + k * ny  # the foot on line i
        dist = (ux - vx) ** 2 + (uy - vy) ** 2
        if dist < best and keeps_limits(ux, uy, limits):
            best, bx, by = dist, ux, uy
        for j in range(i + 1, n):
            mx, my, c = limits[j, 0], limits[j, 1], -limits[j, 2]
            det = nx * my - ny * mx
            if abs(det) < 1e-9:
                continue  # parallel: the feet cover it
            ux, uy = (b * my - c * ny) / det, (nx * c - mx * b) / det  # lines i and j cross
            dist = (ux - vx) ** 2 + (uy - vy) ** 2
            if dist < best and keeps_limits(ux, uy, limits):
                best, bx, by = dist, ux, uy
    return bx, by


class BaseGuard:
    """Filters planar base velocity commands near walls and obstacles.

    Args:
        base_radius: The base's collision radius [m].
        lag: Time constant [s] of the velocity servos (the actual velocity follows a command
            that much later).
        params: The base's braking rate and the guard's margin and retreat gain.
    """

    def __init__(self, scene: Scene, base_radius: float, lag: float,
                 params: BaseParams = DEFAULT_BASE) -> None:
        self.scene = scene
        self.layout = layout = scene.layout
        self.radius = base_radius + params.guard.margin
        self.lag = lag
        self.braking = params.braking
        self.retreat_gain = params.guard.retreat_gain
        self._grid = clearance_grid(scene)
        """Exact clearance of each cell centre to walls, obstacles and board panels [m]
        (guide_sim.scene.room: the grid the arm's room check reads too)."""
        self._slack = grid_slack(scene)
        self._lookup = (*reversed(layout.shape), layout.cell, self._slack)
        """(nx, ny, cell, slack) of the grid test."""
        self.limits = NO_WALLS
        """The limits of the last filtered command (rows: unit direction away from a surface,
        allowed approach [m/s]; none where nothing was near): the separation monitor keeps
        them when it enforces the people's limits after the guard."""

    def filter(self, xy: np.ndarray, v: np.ndarray, v_now: np.ndarray) -> np.ndarray:
        """The command ``v`` (2,) [m/s] at base position ``xy`` moving at ``v_now``, with its
        approach speed to every wall, obstacle and board panel within braking distance
        limited (unchanged where nothing is that near)."""
        return np.array(self.filter_xy(float(xy[0]), float(xy[1]), float(v[0]), float(v[1]),
                                       float(v_now[0]), float(v_now[1])))

    def filter_xy(self, x: float, y: float, vx: float, vy: float, vx_now: float,
                  vy_now: float) -> tuple[float, float]:
        """:meth:`filter` on floats: the grid's answer in plain Python (every control period),
        the exact distances only near a wall, an obstacle or a panel. The limits are applied
        from the farthest to the nearest, so the nearest holds exactly, then the command is
        projected onto all of them if one applied later broke one before."""
        clear, reach = _clear_by_grid(x, y, vx, vy, vx_now, vy_now, self.radius, self.lag,
                                      self.braking, self._grid, *self._lookup)
        if clear:
            self.limits = NO_WALLS
            return vx, vy  # the grid is exact to half a cell diagonal: nothing is that near
        near = sorted(self.scene.surroundings_xy(x, y, reach, boards=True), reverse=True)
        limits = []
        for d, nx, ny in near:  # (distance, unit direction away from it)
            gap = d - max(-(vx_now * nx + vy_now * ny), 0.0) * self.lag - self.radius
            allowed = (math.sqrt(2.0 * self.braking * gap) if gap >= 0.0
                       else self.retreat_gain * gap)  # negative: back away
            limits.append((nx, ny, allowed))
            approach = -(vx * nx + vy * ny)
            if approach > allowed:
                k = approach - allowed
                vx, vy = vx + k * nx, vy + k * ny
            now = -(vx_now * nx + vy_now * ny)
            if now > allowed and now > 0.0:
                # Already too fast towards it (whether or not the command still is): brake
                # along the normal only. A change of the speed along it too would share the
                # servos' bounded force per axis (100 N each): a clipped axis turns the force,
                # leaves the braking to a fraction of it or even pushes towards the surface.
                t = vx_now * -ny + vy_now * nx  # the current speed along it
                a = vx * nx + vy * ny
                vx, vy = a * nx - t * ny, a * ny + t * nx
        self.limits = np.array(limits, float).reshape(-1, 3)
        for nx, ny, allowed in limits:
            if -(vx * nx + vy * ny) > allowed + LIMIT_TOLERANCE:
                # a later limit (the kept speed along a nearer one, or a push off it) broke an
                # earlier one: the nearest command that keeps them all
                return project_onto_limits(vx, vy, self.limits)
        return vx, vy

"""The planar world the planner sees: an occupancy grid with clearances, avoid areas and goals.

Grids are indexed ``[iy, ix]``; a flat cell index is ``iy * nx + ix``. Cell ``(ix, iy)`` has its
centre at ``((ix + 0.5) * cell, (iy + 0.5) * cell)`` in the hall frame (origin lower-left).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from functools import cached_property

import numba
import numpy as np
from scipy import ndimage

from planner.geometry import Shape

_INT64 = 2.0**63
SEGMENT_SAMPLES = 24
"""Points sampled along a segment by :meth:`Layout.segment_clear` (its ends included)."""
_SEGMENT_T = np.linspace(0.0, 1.0, SEGMENT_SAMPLES)


@numba.njit(cache=True)
def grid_index(c: float, n: int) -> int:
    """``np.clip(np.float64(c).astype(int), 0, n - 1)`` of one coordinate in cells, compiled
    (kernels and per-tick callers look cells up with it): numpy casts NaN, inf and values
    beyond int64 to its smallest int64, which the clip takes to 0."""
    if not -_INT64 <= c < _INT64:
        return 0
    i = int(c)
    return 0 if i < 0 else n - 1 if i > n - 1 else i


SIGHT_EDGE = 1e-6
"""Margin [m] of the sight shortcut (Layout.sight_room): a segment from a cell centre inside
``sight_room`` of it, ending inside the hall by this much, passes every sample of
:func:`segment_clear_xy` (rounding moves a sample by far less)."""


@numba.njit(cache=True)
def segment_clear_xy(ax: float, ay: float, bx: float, by: float, ts: np.ndarray,
                      free: np.ndarray, nx: int, ny: int, cell: float, sx: float,
                      sy: float) -> bool:
    """Layout.segment_clear of one segment, compiled: the points ``a + t (b - a)`` for every
    ``t`` of ``ts`` inside the hall (0, sx) x (0, sy) and on True cells of the flat ``free``
    (numba without fastmath: the same operations, the same bits as the numpy form)."""
    dx, dy = bx - ax, by - ay
    for t in ts:
        x, y = ax + t * dx, ay + t * dy
        if not (x > 0 and y > 0 and x < sx and y < sy):
            return False
        if not free[grid_index(y / cell, ny) * nx + grid_index(x / cell, nx)]:
            return False
    return True


@dataclass(frozen=True)
class Obstacle2D:
    """A physical obstacle as the planner sees it: its footprint and height [m]."""

    shape: Shape
    height: float


@dataclass(frozen=True)
class Layout:
    """Rasterised hall. All masks have shape (ny, nx).

    Attributes:
        cell: Cell size [m].
        size: Hall extents (x, y) [m].
        clearance: Distance [m] from each cell centre to the nearest obstacle or wall (<= 0 inside).
        sight_clearance: Like ``clearance`` but only for obstacles tall enough to block sight.
        avoid: Cells inside an avoid area (inconspicuous affordance space).
        avoid_distance: Distance [m] from each cell centre to the nearest avoid cell (0 inside).
        goal_names: Board names, in a fixed order used by every per-goal array.
        goal_xy: (n_goals, 2) view points [m].
        destination: Index into ``goal_names`` of the guiding destination.
        human_radius, robot_radius: Body radii [m] used to inflate obstacles.
    """

    cell: float
    size: tuple[float, float]
    clearance: np.ndarray
    sight_clearance: np.ndarray
    avoid: np.ndarray
    avoid_distance: np.ndarray
    goal_names: tuple[str, ...]
    goal_xy: np.ndarray
    destination: int
    human_radius: float = 0.25
    robot_radius: float = 0.35
    obstacles: tuple[Obstacle2D, ...] = field(default=(), repr=False)

    @property
    def shape(self) -> tuple[int, int]:
        """Grid shape (ny, nx)."""
        return self.clearance.shape  # type: ignore[return-value]

    @property
    def n_cells(self) -> int:
        return int(self.clearance.size)

    @property
    def free_human(self) -> np.ndarray:
        """Cells where the visitor's body centre fits (obstacles inflated by its radius)."""
        return self.clearance > self.human_radius

    @property
    def free_robot(self) -> np.ndarray:
        """Cells where the robot's base centre fits (obstacles inflated by its radius)."""
        return self.clearance > self.robot_radius

    @property
    def destination_xy(self) -> np.ndarray:
        return self.goal_xy[self.destination]

    def cell_centers(self) -> np.ndarray:
        """(ny, nx, 2) cell centre coordinates [m]."""
        ny, nx = self.shape
        xs = (np.arange(nx) + 0.5) * self.cell
        ys = (np.arange(ny) + 0.5) * self.cell
        gx, gy = np.meshgrid(xs, ys)
        return np.stack([gx, gy], axis=-1)

    def flat_centers(self) -> np.ndarray:
        """(n_cells, 2) cell centre coordinates [m], in flat-index order."""
        return self.cell_centers().reshape(-1, 2)

    def to_cell(self, points_xy: np.ndarray) -> np.ndarray:
        """Flat cell index of (..., 2) points [m], clipped to the grid."""
        ny, nx = self.shape
        p = np.asarray(points_xy, dtype=float)
        # np.minimum(np.maximum(.)) is np.clip on integers, without its Python wrappers
        ix = np.minimum(np.maximum((p[..., 0] / self.cell).astype(int), 0), nx - 1)
        iy = np.minimum(np.maximum((p[..., 1] / self.cell).astype(int), 0), ny - 1)
        return iy * nx + ix

    def cell_index(self, x: float, y: float) -> int:
        """:meth:`to_cell` of one point (x, y) [m] on floats, without arrays (per-tick callers)."""
        ny, nx = self.shape
        return grid_index(y / self.cell, ny) * nx + grid_index(x / self.cell, nx)

    def lookup(self, grid: np.ndarray, points_xy: np.ndarray) -> np.ndarray:
        """Values of a (ny, nx) grid at (..., 2) points (nearest cell)."""
        return grid.reshape(-1)[self.to_cell(points_xy)]

    def inside_hall(self, points_xy: np.ndarray) -> np.ndarray:
        p = np.asarray(points_xy, dtype=float)
        return (p[..., 0] > 0) & (p[..., 1] > 0) & (p[..., 0] < self.size[0]) & (
            p[..., 1] < self.size[1]
        )

    def segment_clear(
        self, a_xy: np.ndarray, b_xy: np.ndarray, grid: np.ndarray, *,
        samples: int = SEGMENT_SAMPLES
    ) -> np.ndarray:
        """Whether every sampled point on segments a->b lies in True cells of ``grid``.

        ``a_xy``, ``b_xy`` broadcast to (..., 2); returns (...,) bool.
        """
        t = np.linspace(0.0, 1.0, samples)[:, None]
        a = np.asarray(a_xy, dtype=float)[..., None, :]
        b = np.asarray(b_xy, dtype=float)[..., None, :]
        pts = a + t * (b - a)
        ok = self.lookup(grid, pts) & self.inside_hall(pts)
        return ok.all(axis=-1)

    def line_of_sight(self, a_xy: np.ndarray, b_xy: np.ndarray) -> np.ndarray:
        """Whether no sight-blocking obstacle lies between a and b."""
        return self.segment_clear(a_xy, b_xy, self.sight_clearance > 0.0)

    @cached_property
    def sight_room(self) -> np.ndarray:
        """Per cell, flat: how far [m] from its centre a segment may reach and be clear of
        sight-blocking obstacles without sampling it: ``sight_clearance`` (an exact signed
        distance, so no obstacle is nearer) less two cells (every sample's cell centre lies
        within that of the sample) and :data:`SIGHT_EDGE`."""
        return np.ascontiguousarray(self.sight_clearance.reshape(-1) - 2.0 * self.cell
                                    - SIGHT_EDGE)

    @cached_property
    def sight_free(self) -> np.ndarray:
        """``sight_clearance > 0`` in flat-index order (built once)."""
        return np.ascontiguousarray((self.sight_clearance > 0.0).reshape(-1))

    def line_of_sight_xy(self, ax: float, ay: float, bx: float, by: float) -> bool:
        """:meth:`line_of_sight` of one segment (ax, ay) -> (bx, by) [m] on floats, without
        arrays (per-tick callers): the same sample points, the same answer."""
        ny, nx = self.shape
        return segment_clear_xy(ax, ay, bx, by, _SEGMENT_T, self.sight_free, nx, ny,
                                 self.cell, self.size[0], self.size[1])


def build_layout(
    *,
    size: tuple[float, float],
    obstacles: tuple[Obstacle2D, ...],
    avoid: tuple[Shape, ...],
    goal_names: tuple[str, ...],
    goal_xy: np.ndarray,
    destination: int,
    cell: float = 0.2,
    human_radius: float = 0.25,
    robot_radius: float = 0.35,
    sight_height: float = 1.3,
) -> Layout:
    """Rasterise hall geometry into a Layout. Walls are the hall boundary."""
    nx, ny = round(size[0] / cell), round(size[1] / cell)
    xs = (np.arange(nx) + 0.5) * cell
    ys = (np.arange(ny) + 0.5) * cell
    centers = np.stack(np.meshgrid(xs, ys), axis=-1)
    wall = np.minimum.reduce(
        [centers[..., 0], centers[..., 1], size[0] - centers[..., 0], size[1] - centers[..., 1]]
    )
    clearance = wall.copy()
    sight = np.full_like(wall, np.inf)
    for ob in obstacles:
        d = ob.shape.signed_distance(centers)
        clearance = np.minimum(clearance, d)
        if ob.height >= sight_height:
            sight = np.minimum(sight, d)
    avoid_mask = np.zeros((ny, nx), dtype=bool)
    for area in avoid:
        avoid_mask |= area.signed_distance(centers) <= 0.0
    avoid_distance = ndimage.distance_transform_edt(~avoid_mask) * cell
    return Layout(
        cell=cell,
        size=(float(size[0]), float(size[1])),
        clearance=clearance,
        sight_clearance=sight,
        avoid=avoid_mask,
        avoid_distance=avoid_distance,
        goal_names=tuple(goal_names),
        goal_xy=np.asarray(goal_xy, dtype=float).reshape(-1, 2),
        destination=int(destination),
        human_radius=human_radius,
        robot_radius=robot_radius,
        obstacles=tuple(obstacles),
    )

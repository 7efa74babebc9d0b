"""Grid shortest paths (8-connected Dijkstra), string-pulling and resampling."""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy import sparse
from scipy.sparse import csgraph

from planner.layout import Layout, segment_clear_xy

_NEIGHBOURS = ((1, 0), (0, 1), (1, 1), (1, -1))  # the other four follow by symmetry


@dataclass(frozen=True)
class DistanceField:
    """Shortest-path distances to one goal and the next hop towards it, per flat cell.

    Attributes:
        dist: (n_cells,) weighted path length [m] to the goal; inf where unreachable.
        next_hop: (n_cells,) the neighbouring cell one step closer to the goal (itself at the
            goal and where unreachable).
    """

    layout: Layout
    dist: np.ndarray
    next_hop: np.ndarray

    def cells_from(self, start_xy: np.ndarray, *, max_cells: int = 10_000) -> np.ndarray:
        """Flat cells of the path from ``start_xy`` to the goal (start included)."""
        x, y = np.asarray(start_xy, dtype=float)
        c = self.layout.cell_index(float(x), float(y))
        cells = [c]
        for _ in range(max_cells):
            n = int(self.next_hop[c])
            if n == c:
                break
            cells.append(n)
            c = n
        return np.array(cells)

    def path_from(self, start_xy: np.ndarray, goal_xy: np.ndarray, clear: np.ndarray
                  ) -> np.ndarray:
        """Smoothed waypoints (n, 2) [m] from start to goal; ``clear`` is the shortcut mask."""
        nx = self.layout.shape[1]
        cells = self.cells_from(start_xy)
        # flat_centers()[cells] without building every cell's centre
        centers = np.stack([(cells % nx + 0.5) * self.layout.cell,
                            (cells // nx + 0.5) * self.layout.cell], axis=1)
        pts = np.vstack([np.asarray(start_xy, float)[None], centers[1:-1],
                         np.asarray(goal_xy, float)[None]])
        return string_pull(self.layout, pts, clear)

    def lookahead(self, hops: int) -> np.ndarray:
        """(n_cells,) the cell reached by following the next hop ``hops`` times."""
        idx = np.arange(self.next_hop.size)
        for _ in range(hops):
            idx = self.next_hop[idx]
        return idx


def grid_graph(layout: Layout, passable: np.ndarray, weight: np.ndarray) -> sparse.csr_matrix:
    """8-connected graph over passable cells; edge cost = length * mean cell weight."""
    ny, nx = layout.shape
    rows, cols, vals = [], [], []
    w = weight.reshape(ny, nx)
    for dx, dy in _NEIGHBOURS:
        ys = slice(max(0, -dy), ny - max(0, dy))
        xs = slice(max(0, -dx), nx - max(0, dx))
        ys2 = slice(ys.start + dy, ys.stop + dy)
        xs2 = slice(xs.start + dx, xs.stop + dx)
        ok = passable[ys, xs] & passable[ys2, xs2]
        if dx and dy:  # no corner cutting
            ok &= passable[ys, xs2] & passable[ys2, xs]
        iy, ix = np.nonzero(ok)
        a = (iy + ys.start) * nx + (ix + xs.start)
        b = (iy + ys2.start) * nx + (ix + xs2.start)
        length = layout.cell * np.hypot(dx, dy)
        cost = length * 0.5 * (w[ys, xs][ok] + w[ys2, xs2][ok])
        rows += [a, b]
        cols += [b, a]
        vals += [cost, cost]
    n = ny * nx
    return sparse.csr_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                             shape=(n, n))


def distance_field(layout: Layout, graph: sparse.csr_matrix, goal_xy: np.ndarray
                   ) -> DistanceField:
    """Dijkstra from the goal cell over ``graph``."""
    goal = int(layout.to_cell(np.asarray(goal_xy, dtype=float)))
    dist, pred = csgraph.dijkstra(graph, directed=False, indices=goal, return_predecessors=True)
    idx = np.arange(dist.size)
    next_hop = np.where(pred >= 0, pred, idx)
    return DistanceField(layout, dist, next_hop)


def string_pull(layout: Layout, points: np.ndarray, clear: np.ndarray) -> np.ndarray:
    """Drop waypoints while the straight segment between kept ones stays in ``clear`` cells.

    Each segment is tested as :meth:`Layout.segment_clear` does (32 samples), compiled: from
    every kept point the farthest clear one is searched from the end, which stops at the first
    clear segment instead of testing them all.
    """
    if len(points) <= 2:
        return points
    ny, nx = layout.shape
    kept = _string_pull(np.ascontiguousarray(points, dtype=float),
                        np.ascontiguousarray(clear, dtype=np.bool_).reshape(-1),
                        np.linspace(0.0, 1.0, 32), float(layout.cell), nx, ny,
                        float(layout.size[0]), float(layout.size[1]))
    return points[kept]


@numba.njit(cache=True)
def _string_pull(points, clear, t, cell, nx, ny, size_x, size_y):  # pragma: no cover
    """Indices of the kept points: from each kept one, the farthest whose segment samples
    ``points[i] + t * (points[j] - points[i])`` all lie inside the hall in ``clear`` cells (the
    next point when none does)."""
    n = points.shape[0]
    kept = [0]
    i = 0
    while i < n - 1:
        ax, ay = points[i, 0], points[i, 1]
        j = n - 1
        while j > i + 1 and not segment_clear_xy(ax, ay, points[j, 0], points[j, 1], t, clear,
                                                 nx, ny, cell, size_x, size_y):
            j -= 1
        kept.append(j)
        i = j
    return np.array(kept)


def resample(points: np.ndarray, spacing: float) -> np.ndarray:
    """Points every ``spacing`` metres along a polyline, ending exactly at its last point."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    total = float(s[-1])
    if total < 1e-9:
        return points[:1].copy()
    n = int(np.ceil(total / spacing - 1e-9))
    q = np.minimum(np.arange(n + 1) * spacing, total)
    x = np.interp(q, s, points[:, 0])
    y = np.interp(q, s, points[:, 1])
    return np.stack([x, y], axis=1)


def truncate(points: np.ndarray, length: float) -> np.ndarray:
    """The first ``length`` metres of a polyline (its points up to there, and the cut point)."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    s = np.concatenate([[0.0], np.cumsum(seg)])
    if s[-1] <= length:
        return points
    k = int(np.searchsorted(s, length, side="right"))  # points[:k] lie within length
    t = (length - s[k - 1]) / max(seg[k - 1], 1e-12)
    return np.vstack([points[:k], points[k - 1] + t * (points[k] - points[k - 1])])

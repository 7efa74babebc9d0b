"""A validated scene: hall, obstacles, boards, avoid areas and the guiding task (data only)."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np

from guide_sim.scene.hall import (
    GRID_CELL,
    HALL,
    HUMAN_RADIUS,
    ROBOT_RADIUS,
    HallGeometry,
    board_center,
)
from planner.geometry import Box, Circle, Polygon, Shape
from planner.layout import Layout, Obstacle2D, build_layout


@dataclass(frozen=True)
class Obstacle:
    """A physical obstacle: a box (size, yaw) or a cylinder (radius), standing ``height`` m."""

    shape: str
    center: tuple[float, float]
    height: float
    size: tuple[float, float] | None = None
    yaw: float = 0.0
    radius: float | None = None

    @property
    def footprint(self) -> Shape:
        if self.shape == "box":
            assert self.size is not None
            return Box(self.center, self.size, self.yaw)
        assert self.radius is not None
        return Circle(self.center, self.radius)


@dataclass(frozen=True)
class Board:
    """An exhibition board on a wall and the view point where a visitor looks at it."""

    name: str
    position: tuple[float, float]
    view_point: tuple[float, float]

    @property
    def facing_yaw(self) -> float:
        """Yaw [rad] of the board's front, which faces its view point."""
        dx = self.view_point[0] - self.position[0]
        dy = self.view_point[1] - self.position[1]
        return math.atan2(dy, dx)

    def panel_center(self, hall: HallGeometry) -> np.ndarray:
        """World position (3,) [m] of the panel's centre in a hall built as ``hall`` (a
        trial's: ``Scene.hall``): what the robot points at."""
        return board_center(self.position, hall)

    def panel_footprint(self, hall: HallGeometry) -> Box:
        """The panel's footprint on the floor plan (it stands out of the wall at arm height,
        ``board_center_z`` +- ``board_height / 2``, not at the height of a base or of feet)."""
        return Box(self.position, (hall.board_thickness, hall.board_width), self.facing_yaw)


@dataclass(frozen=True)
class AvoidArea:
    """An inconspicuous affordance space: walkable, but the visitor should not enter it."""

    label: str
    polygon: tuple[tuple[float, float], ...]

    @property
    def footprint(self) -> Polygon:
        return Polygon(self.polygon)


@dataclass(frozen=True)
class Task:
    destination: str
    human_start: tuple[float, float]
    robot_start: tuple[float, float]
    human_heading: float
    robot_heading: float
    time_limit: float
    arrival_radius: float


@dataclass(frozen=True)
class Scene:
    """A validated scene file."""

    name: str
    description: str
    path: str
    hall_size: tuple[float, float]
    obstacles: tuple[Obstacle, ...]
    boards: tuple[Board, ...]
    avoid: tuple[AvoidArea, ...]
    task: Task
    hall: HallGeometry = HALL
    """How walls and boards are built (the trial configuration's ``world.hall``, applied by
    :meth:`with_hall` when a trial is built); every reader of a board's panel takes it from
    here."""
    bystanders: int = 0
    """How many other visitors the hall holds (the file's ``[bystanders] count``; the
    configuration's ``bystanders.count`` overrides it)."""
    group_size: int = 1
    """How many visitors are guided together (the file's ``[group] size``; the
    configuration's ``group.size`` overrides it)."""

    def with_hall(self, hall: HallGeometry) -> Scene:
        """This scene with its walls and boards built as ``hall`` (itself if they already
        are; the planner's layout, which does not depend on them, is kept)."""
        if hall == self.hall:
            return self
        new = dataclasses.replace(self, hall=hall)
        if "layout" in self.__dict__:
            new.__dict__["layout"] = self.__dict__["layout"]
        return new

    def panel_center(self, board: str) -> np.ndarray:
        """World position (3,) [m] of the centre of ``board``'s panel: what the robot points
        at."""
        return self.board(board).panel_center(self.hall)

    def board(self, name: str) -> Board:
        for b in self.boards:
            if b.name == name:
                return b
        raise KeyError(name)

    @property
    def destination(self) -> Board:
        return self.board(self.task.destination)

    def in_avoid(self, points_xy: np.ndarray) -> np.ndarray:
        """(n,) whether each point lies inside an avoid area (exact polygons, not the grid)."""
        xy = np.asarray(points_xy, float).reshape(-1, 2)
        inside = np.zeros(len(xy), dtype=bool)
        for area in self.avoid:
            inside |= area.footprint.contains(xy)
        return inside

    def clearance(self, points_xy: np.ndarray, *, boards: bool = False) -> np.ndarray:
        """(n,) exact distance [m] from each point to the nearest wall or obstacle footprint
        (< 0 inside one); with ``boards`` to the board panels too. The layout's grid holds the
        same distance at cell centres only (off by up to half a cell diagonal elsewhere).

        A footprint whose bounding disc lies farther than the nearest wall from every point
        cannot be the nearest and is not evaluated (the result is the same, bit for bit: the
        closed loop asks every control period near a wall or an obstacle)."""
        xy = np.asarray(points_xy, float).reshape(-1, 2)
        w, h = self.hall_size
        d = np.minimum.reduce([xy[:, 0], xy[:, 1], w - xy[:, 0], h - xy[:, 1]])
        shapes, centers, radii = self._footprints[boards]
        if not shapes:
            return d
        gap = np.linalg.norm(xy[:, None, :] - centers[None], axis=-1) - radii  # <= distance
        near = (gap <= d[:, None] + 1e-6).any(axis=0)
        for shape, is_near in zip(shapes, near.tolist(), strict=True):
            if is_near:
                d = np.minimum(d, shape.signed_distance(xy))
        return d

    def clearance_xy(self, points: Sequence[tuple[float, float]], *,
                     boards: bool = False) -> list[float]:
        """:meth:`clearance` of a few points (x, y) [m] on floats, the same values bit for bit
        (the base guard's stencil, every control period near a wall: numpy's calls cost more
        than the sums). Boxes and discs only; other footprints, or a non-finite point, go
        through :meth:`clearance`."""
        exact = self._float_footprints[boards]
        if exact is None or not all(math.isfinite(c) for p in points for c in p):
            return self.clearance(np.array(points, float).reshape(-1, 2), boards=boards).tolist()
        w, h = self.hall_size
        out = []
        for x, y in points:
            d = min(x, y, w - x, h - y)
            for cx, cy, bound, box in exact:
                dx, dy = x - cx, y - cy
                r = math.sqrt(dx * dx + dy * dy)
                if r - bound > d + 1e-6:
                    continue  # its bounding disc is farther than what is nearest already
                d = min(d, r - bound if box is None else box_distance_xy(dx, dy, box)[0])
            out.append(d)
        return out

    def surroundings_xy(self, x: float, y: float, reach: float, *,
                        boards: bool = False) -> list[tuple[float, float, float]]:
        """Every wall and obstacle footprint (with ``boards`` the board panels too) nearer
        than ``reach`` [m] to the point (x, y), each as (distance [m], unit direction away
        from it): the exact distance :meth:`clearance_xy` takes the minimum of, and its
        gradient. A base guard needs them all, not only the nearest: beside a thin partition
        the wall ahead is not the nearest until it is too late to brake for it."""
        w, h = self.hall_size
        out = [(d, nx, ny) for d, nx, ny in ((x, 1.0, 0.0), (y, 0.0, 1.0), (w - x, -1.0, 0.0),
                                             (h - y, 0.0, -1.0)) if d < reach]
        exact = self._float_footprints[boards]
        if exact is None:
            raise ValueError("surroundings_xy takes boxes and discs only")
        for cx, cy, bound, box in exact:
            dx, dy = x - cx, y - cy
            r = math.sqrt(dx * dx + dy * dy)
            if r - bound >= reach:
                continue
            if box is None:  # a disc: its distance is r - bound, its gradient radial
                if r > 0.0:
                    out.append((r - bound, dx / r, dy / r))
                continue
            d, lx, ly, qx, qy, ox, oy, outside = box_distance_xy(dx, dy, box)
            if d >= reach:
                continue
            c, s = box[0], box[1]
            if outside > 0.0:
                gx, gy = math.copysign(ox, lx) / outside, math.copysign(oy, ly) / outside
            elif qx >= qy:
                gx, gy = math.copysign(1.0, lx), 0.0
            else:
                gx, gy = 0.0, math.copysign(1.0, ly)
            out.append((d, c * gx - s * gy, s * gx + c * gy))
        return out

    @cached_property
    def _float_footprints(self) -> dict[bool, list[tuple[float, float, float,
                                                          tuple[float, ...] | None]]
                                        | None]:
        """:meth:`clearance_xy`'s footprints: (centre x, y, bound, box terms) with the box's
        cos, sin (numpy's), half sizes, or None for a disc (the bound is its radius); None
        where a footprint is neither."""
        out: dict = {}
        for boards, (shapes, centers, radii) in self._footprints.items():
            rows: list | None = []
            for shape, (cx, cy), r in zip(shapes, centers.tolist(), radii.tolist(), strict=True):
                if isinstance(shape, Circle):
                    rows.append((cx, cy, float(shape.radius), None))
                elif isinstance(shape, Box):
                    half = (0.5 * np.asarray(shape.size)).tolist()
                    rows.append((cx, cy, r, (float(np.cos(shape.yaw)), float(np.sin(shape.yaw)),
                                             *half)))
                else:
                    rows = None
                    break
            out[boards] = rows
        return out

    @cached_property
    def _footprints(self) -> dict[bool, tuple[list[Shape], np.ndarray, np.ndarray]]:
        """:meth:`clearance`'s footprints (without, with the board panels), their bounding
        discs' centres (n, 2) and radii (n,)."""
        obstacles: list[Shape] = [o.footprint for o in self.obstacles]
        out = {}
        for boards in (False, True):
            shapes = obstacles + ([b.panel_footprint(self.hall) for b in self.boards]
                                  if boards else [])
            discs = [shape.bounds() for shape in shapes]
            out[boards] = (shapes, np.array([c for c, _ in discs], float).reshape(-1, 2),
                           np.array([r for _, r in discs], float))
        return out

    @cached_property
    def layout(self) -> Layout:
        """The planner's view of this scene at the default grid cell."""
        return make_layout(self)


def box_distance_xy(dx: float, dy: float, box: tuple[float, ...]
                    ) -> tuple[float, float, float, float, float, float, float, float]:
    """planner.geometry.Box.signed_distance of the point (dx, dy) [m] from the box's centre,
    term by term on floats (the same values bit for bit), for the box ``(cos yaw, sin yaw,
    half size x, half size y)``; with the terms its gradient needs: (distance, the point in
    the box's frame lx, ly, its excess over the half sizes qx, qy, their positive parts ox,
    oy, the distance outside). The one float form of the box distance (Scene.clearance_xy and
    Scene.surroundings_xy)."""
    c, s, hx, hy = box
    lx, ly = c * dx + s * dy, -s * dx + c * dy  # in the box's frame
    qx, qy = abs(lx) - hx, abs(ly) - hy
    ox, oy = max(qx, 0.0), max(qy, 0.0)
    outside = math.sqrt(ox * ox + oy * oy)
    return outside + min(max(qx, qy), 0.0), lx, ly, qx, qy, ox, oy, outside


def make_layout(scene: Scene, cell: float = GRID_CELL) -> Layout:
    """Scene -> Layout: obstacles and walls, avoid areas, goals = board view points."""
    names = tuple(b.name for b in scene.boards)
    return build_layout(
        size=scene.hall_size,
        obstacles=tuple(Obstacle2D(o.footprint, o.height) for o in scene.obstacles),
        avoid=tuple(a.footprint for a in scene.avoid),
        goal_names=names,
        goal_xy=np.array([b.view_point for b in scene.boards]),
        destination=names.index(scene.task.destination),
        cell=cell,
        human_radius=HUMAN_RADIUS,
        robot_radius=ROBOT_RADIUS,
    )

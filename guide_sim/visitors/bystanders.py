"""Bystanders: the other visitors of the hall, walking from board to board on their own plans.

Each bystander starts at a free spot of the hall, clear of the robot's and the visitor's starts
and of the other bystanders (``bystanders.start_gap``), walks the shortest path (ignoring the
avoid areas, which visitors do not see) to a board drawn at random, looks at it from a spot
near its view point for a dwell time drawn like the independent visitor's
(guide_sim.visitors.population.dwell_time, ``visitor.exhibits.dwell_*``) and walks on to
another board. It walks with navground's HL (guide_sim.visitors.locomotion) at its sampled
speed, the robot's base, the guided visitor and the other bystanders its neighbours, re-planned
every ``bystanders.update_period``. Nothing here knows the guide: a bystander reacts to the
bodies around it.

:func:`start_slots` says where bystanders may start (the same for every trial of a scene and a
configuration, so a count that does not fit is refused before any trial runs);
:class:`Crowd` is the bystanders of one trial, their positions advanced every control period.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from guide_sim.common.errors import GuideSimError
from guide_sim.scene import Scene
from guide_sim.visitors.locomotion import HLSettings, HLWalker, Neighbour, require_navground
from guide_sim.visitors.params import BystanderParams, ExhibitParams, FollowerParams
from guide_sim.visitors.population import dwell_time, truncated_normal
from planner.params import field_range
from planner.paths import DistanceField, distance_field, grid_graph

SLOT_STREAM, CROWD_STREAM = 0xB75, 0xC20
"""Seed-sequence words of the start slots and of a trial's crowd."""
ARRIVED = 0.2
"""A bystander within this [m] of its spot has reached it."""
PATIENCE = 30
"""Updates without getting ``min_progress`` closer to its spot: it looks from where it is."""


def effective_count(scene: Scene, params: BystanderParams) -> int:
    """How many bystanders a trial holds: ``bystanders.count``, or the scene's when -1."""
    return scene.bystanders if params.count < 0 else params.count


def _reachable_cells(scene: Scene) -> np.ndarray:
    """(n_cells,) the cells where a visitor's body fits and from which a board is reachable."""
    layout = scene.layout
    graph = grid_graph(layout, layout.free_human, np.ones(layout.shape))
    reach = np.zeros(layout.n_cells, bool)
    for b in scene.boards:
        reach |= np.isfinite(distance_field(layout, graph, np.array(b.view_point)).dist)
    return reach & layout.free_human.reshape(-1)


def start_slots(scene: Scene, params: BystanderParams) -> np.ndarray:
    """(m, 2) [m] the places bystanders may start: cell centres where a body fits, a board is
    reachable, at least ``start_gap`` from the robot's and the visitor's starts and from each
    other (greedy, in an order drawn from ``bystanders.seed``)."""
    layout = scene.layout
    centers = layout.flat_centers()
    cand = np.flatnonzero(_reachable_cells(scene))
    rng = np.random.default_rng(np.random.SeedSequence([params.seed, SLOT_STREAM]))
    cand = cand[rng.permutation(cand.size)]
    gap = params.start_gap
    pts = centers[cand]
    open_ = np.ones(len(cand), bool)  # still at least ``gap`` from everything taken
    for q in (scene.task.robot_start, scene.task.human_start):
        open_ &= np.hypot(*(pts - np.asarray(q, float)).T) >= gap
    slots: list[int] = []
    for i in range(len(cand)):
        if open_[i]:
            slots.append(i)
            open_ &= np.hypot(*(pts - pts[i]).T) >= gap
    return pts[slots].reshape(-1, 2)


def check_bystanders(scene: Scene, params: BystanderParams) -> int:
    """The trial's count, refused in one line (GuideSimError naming the scene and the count)
    when that many do not fit in the hall; navground required for any."""
    n = effective_count(scene, params)
    if n == 0:
        return 0
    require_navground(f"bystanders.count = {n}")
    slots = start_slots(scene, params)
    if len(slots) < n:
        raise GuideSimError(
            f"{scene.path}: bystanders.count = {n}: only {len(slots)} bystanders fit in scene "
            f"{scene.name!r} clear of the robot, the visitor, the obstacles and each other "
            f"(bystanders.start_gap = {params.start_gap:g} m)")
    return n


class Crowd:
    """The bystanders of one trial.

    Args:
        scene: The hall.
        params: ``bystanders.*`` (their count as :func:`effective_count` says).
        follower: ``visitor.follower.*``: HL's parameters and the walk's top speed.
        exhibits: ``visitor.exhibits.*``: their dwell times.
        personal_distance: The gap [m] they keep from the other bodies
            (``visitor.personal_distance``).
        control_dt: The control period [s].
        seed: The trial seed.

    Attributes:
        xy: (n, 2) their positions [m].
        velocity: (n, 2) their velocities [m/s] over the last control period.
        speed: (n,) their preferred speeds [m/s].
        board: (n,) the board each walks to or looks at (index into ``scene.boards``).
        dwelling: (n,) which look at their board now.
    """

    def __init__(self, scene: Scene, params: BystanderParams, follower: FollowerParams,
                 exhibits: ExhibitParams, personal_distance: float, control_dt: float,
                 seed: int, *, yield_braking: float | None = None,
                 yield_margin: float = 0.0) -> None:
        n = check_bystanders(scene, params)
        self.yield_braking, self.yield_margin = yield_braking, yield_margin
        """Between re-plans a bystander does not walk into the robot's body: its approach to
        the robot's centre is limited to what stops it at ``yield_braking`` [m/s^2] the two
        radii plus ``yield_margin`` [m] from it, its speed along the robot kept (the visitor
        body's rule, ``visitor_body.yield_*``; None: no yield)."""
        self.scene, self.params, self.exhibits, self.dt = scene, params, exhibits, control_dt
        self.min_progress = follower.min_progress
        self.layout = layout = scene.layout
        self.radius = layout.human_radius
        self.rng = rng = np.random.default_rng(np.random.SeedSequence(
            [seed, CROWD_STREAM, params.seed]))
        slots = start_slots(scene, params)
        self.xy = slots[rng.choice(len(slots), size=n, replace=False)] if n else \
            np.zeros((0, 2))
        self.velocity = np.zeros((n, 2))
        rng_speed = field_range(params, "speed")
        assert rng_speed is not None
        self.speed = np.array([truncated_normal(rng, params.speed, params.speed_sd,
                                                rng_speed.low, rng_speed.high)
                               for _ in range(n)])
        self._graph = grid_graph(layout, layout.free_human, np.ones(layout.shape))
        self._view = np.array([b.view_point for b in scene.boards], float)
        self._fields: list[DistanceField] = [distance_field(layout, self._graph, vp)
                                             for vp in self._view]
        self.board = np.full(n, -1)
        self.spot = np.zeros((n, 2))
        self.dwelling = np.zeros(n, bool)
        self._until = np.zeros(n)
        self._paths: list[np.ndarray] = [np.zeros((0, 2)) for _ in range(n)]
        self._best = np.full(n, np.inf)
        self._idle = np.zeros(n, int)
        self._every = max(1, round(params.update_period / control_dt))
        self._tick = 0
        self._walkers = [HLWalker(scene, HLSettings(
            follower.max_speed, follower.horizon, follower.eta, follower.tau,
            follower.safety_margin, personal_distance - follower.safety_margin),
            self.radius, self.xy[i], 0.0) for i in range(n)]
        for i in range(n):
            self._next_board(i)

    @property
    def count(self) -> int:
        return len(self.xy)

    def _next_board(self, i: int) -> None:
        """Draw bystander ``i``'s next board (another than the last reachable one), its spot
        and the path there."""
        c = int(self.layout.to_cell(self.xy[i]))
        boards = [b for b, f in enumerate(self._fields)
                  if b != self.board[i] and np.isfinite(f.dist[c])]
        if not boards:
            boards = [b for b, f in enumerate(self._fields) if np.isfinite(f.dist[c])]
        if not boards:  # pushed somewhere unreachable: it stands
            self._paths[i] = np.zeros((0, 2))
            return
        b = int(self.rng.choice(boards))
        self.board[i] = b
        self.spot[i] = self._spot(b)
        self._paths[i] = self._path(i)
        self._best[i], self._idle[i] = np.inf, 0

    def _spot(self, board: int) -> np.ndarray:
        """A place within ``spot_radius`` of the board's view point where a body fits and the
        view point is in sight (the view point itself after 20 misses)."""
        vp, lay = self._view[board], self.layout
        r = self.params.spot_radius
        for _ in range(20):
            a, d = self.rng.uniform(0.0, 2 * np.pi), r * np.sqrt(self.rng.uniform())
            p = vp + d * np.array([np.cos(a), np.sin(a)])
            if bool(lay.inside_hall(p[None])[0]) and bool(lay.lookup(lay.free_human, p)) and \
                    lay.segment_clear(p, vp, lay.free_human):
                return p
        return vp.copy()

    def _path(self, i: int) -> np.ndarray:
        """The waypoints from bystander ``i`` to its spot (its board's distance field)."""
        b, xy = int(self.board[i]), self.xy[i]
        path = self._fields[b].path_from(xy, self._view[b], self.layout.free_human)[1:]
        if len(path) == 0:
            return self.spot[i][None].copy()
        path[-1] = self.spot[i]
        return path

    def neighbours(self, skip: int | None = None) -> list[Neighbour]:
        """The bystanders as neighbours of a walker (``skip``: not this one)."""
        return [Neighbour(self.xy[j], self.radius, self.velocity[j])
                for j in range(self.count) if j != skip]

    def advance(self, time: float, robot: Neighbour, visitor: Neighbour) -> None:
        """One control period ending at ``time`` [s]: dwell, pick the next board, or walk (HL,
        re-planned every update period, avoiding the robot, the visitor and each other)."""
        update = self._tick % self._every == 0
        self._tick += 1
        for i in np.flatnonzero(self.dwelling & (self._until <= time)):
            self.dwelling[i] = False
            self._next_board(int(i))
        if update:
            for i in np.flatnonzero(~self.dwelling):
                self.velocity[i] = self._plan(int(i), time, robot, visitor)
        self.velocity[self.dwelling] = 0.0
        if self.yield_braking is not None and len(self.xy):
            self._yield_to(robot)
        self.xy += self.velocity * self.dt

    def _yield_to(self, robot: Neighbour) -> None:
        """Limit each bystander's approach to the robot (see ``yield_braking``)."""
        away = self.xy - np.asarray(robot.xy, float)[None]
        dist = np.maximum(np.linalg.norm(away, axis=1), 1e-9)
        n = away / dist[:, None]
        approach = -np.einsum("ij,ij->i", self.velocity, n)
        gap = dist - robot.radius - self.radius - self.yield_margin
        allowed = np.sqrt(2.0 * float(self.yield_braking) * np.maximum(gap, 0.0))
        k = np.where(approach > allowed, approach - allowed, 0.0)
        self.velocity += k[:, None] * n

    def _plan(self, i: int, time: float, robot: Neighbour, visitor: Neighbour) -> np.ndarray:
        """Bystander ``i``'s velocity (2,) [m/s] until the next update (0: it starts to
        dwell)."""
        xy, path = self.xy[i], self._paths[i]
        while len(path) > 1 and float(np.hypot(*(path[0] - xy))) < 0.5:
            path = path[1:]
        self._paths[i] = path
        gap = float(np.hypot(*(self.spot[i] - xy)))
        self._idle[i] = 0 if gap < self._best[i] - self.min_progress else self._idle[i] + 1
        self._best[i] = min(self._best[i], gap)
        if len(path) == 0 or gap < ARRIVED or self._idle[i] >= PATIENCE:
            self.dwelling[i] = True
            self._until[i] = time + dwell_time(self.rng, self.exhibits)
            return np.zeros(2)
        others: Sequence[Neighbour] = [robot, visitor, *self.neighbours(skip=i)]
        last = len(path) == 1
        return self._walkers[i].velocity(xy, others, self.params.update_period,
                                         speed=float(self.speed[i]), point=path[0],
                                         tolerance=ARRIVED if last else 0.5)

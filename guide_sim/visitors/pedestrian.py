"""The independent visitor (``--visitor sfm``): a follower from the pedestrian-following
literature, walking with navground's HL (guide_sim.visitors.locomotion), sharing no code with
the planner's prediction model. Each trial samples one person (guide_sim.visitors.population:
free speed, gap, delay, attention to exhibits; the pointing bias is its perception's).

Every control period it walks (HL, the robot's base a neighbour); once per decision period its
intention layer decides what it walks to, in this order:

1. **An exhibit** that holds it (guide_sim.visitors.exhibits): a board it passes draws it with
   its attention as probability; it walks there, dwells, walks on.
2. **A perceived pointing target**: a pointing gesture it sees sends it where it reads the
   ray to land (guide_sim.perception; a board read there becomes its intended board), and the
   sentence it hears names the board it then intends; a gesture that points wrong sends it
   wrong. Reached, or no closer after a period (blocked), the waypoint is done.
3. **Its leader**: a guiding robot it sees within ``influence_range`` is its leader; it
   pursues the leader's delayed position with speed matching (guide_sim.visitors.following),
   every control period. A leader that has brought it next to a board (within
   ``board_radius``, or stopped within ``stopped_board_radius``) has shown that board, which
   it then walks to.
4. **Looking for a lost leader**: a leader beyond ``influence_range``, or out of sight for
   longer than ``lost_time``, is lost; the visitor walks to where it last saw it, for at most
   ``search_time``, re-acquiring it once it sees it within range again.
5. **Its own plan**: the shortest path to its intended board (sampled uniformly at the start,
   dropped for another at ``switch_rate``), ignoring the avoid areas (it does not see them).

Parameters: ``visitor.follower.*``, ``visitor.exhibits.*`` (guide_sim.visitors.params).
"""

from __future__ import annotations

import math
import re

import numpy as np
from scipy import ndimage

from guide_sim.common.errors import GuideSimError
from guide_sim.perception.percept import Perceiver, Percept
from guide_sim.scene import Scene
from guide_sim.visitors.base import RobotCue
from guide_sim.visitors.exhibits import ExhibitAttraction
from guide_sim.visitors.following import Pursuit
from guide_sim.visitors.locomotion import HLSettings, HLWalker, Neighbour, require_navground
from guide_sim.visitors.params import ExhibitParams, FollowerParams
from guide_sim.visitors.population import sample_individual
from guide_sim.visitors.reactions import reactions_of
from planner.paths import DistanceField, distance_field, grid_graph

__all__ = ["ALONE", "FOLLOWING", "SEARCHING", "IndependentPedestrian",
           "require_navground"]

FOLLOWING = "following"
"""It has a leader in sight and in range and pursues it."""
SEARCHING = "searching"
"""Its leader is lost; it walks to where it last saw it."""
ALONE = "alone"
"""No leader: its own plan."""

INTENTION_STREAM, EXHIBIT_STREAM = 0x5FA, 0xE4B
"""Seed-sequence words of its intended board and switches, and of its exhibit draws."""


class IndependentPedestrian:
    """The ``sfm`` visitor: the intention layer above, navground HL walking to its goals.

    Args:
        scene: The hall (it knows its walls, obstacles and boards, not the avoid areas).
        params: ``visitor.follower.*``.
        exhibits: ``visitor.exhibits.*``.
        body_gap: Gap [m] it keeps from the robot's body (None: its drawn personal distance).
        control_dt: The control period [s] at which it is steered.
        decision_period: The period [s] at which it updates its intention.
        seed: The trial seed (the person sampled, its intended board, its exhibit draws).
        perceiver: Its perception of the robot.

    Attributes:
        individual: The person sampled for this trial.
        mode: FOLLOWING, SEARCHING or ALONE.
        following: The leader's position it pursues at this decision (None: it does not).
        intended: Its intended board (index into ``scene.boards``).
        waypoint: The perceived pointing target it walks to (None: none).
        others: The bystanders it walks round (HL neighbours beside the robot's base).
    """

    def __init__(self, scene: Scene, params: FollowerParams, exhibits: ExhibitParams,
                 body_gap: float | None, control_dt: float, decision_period: float, seed: int,
                 perceiver: Perceiver) -> None:
        self.scene, self.params, self.dt, self.period = scene, params, control_dt, decision_period
        self.perceiver = perceiver
        self.percept: Percept | None = None
        self._watch: RobotCue | None = None
        """The cue of a gesture step whose gesture it has not seen yet (None: none)."""
        layout = scene.layout
        self.layout = layout
        self.individual = ind = sample_individual(params, exhibits, seed)
        _, (iy, ix) = ndimage.distance_transform_edt(~layout.free_human, return_indices=True)
        self._free_cell = (iy * layout.shape[1] + ix).reshape(-1)  # nearest free cell
        self.rng = np.random.default_rng(np.random.SeedSequence([seed, INTENTION_STREAM]))
        self._graph = grid_graph(layout, layout.free_human, np.ones(layout.shape))
        self._boards = np.array([b.view_point for b in scene.boards], float)
        self._fields: list[DistanceField] = [distance_field(layout, self._graph, vp)
                                             for vp in self._boards]
        start = np.asarray(scene.task.human_start, float)
        c0 = int(layout.to_cell(start))
        reachable = [i for i, f in enumerate(self._fields) if np.isfinite(f.dist[c0])]
        if not reachable:
            raise GuideSimError(f"{scene.path}: task.human_start: the independent visitor "
                                "(--visitor sfm) finds no path to any board")
        self._reachable = reachable
        self.intended = int(self.rng.choice(reachable))
        self.attraction = ExhibitAttraction(
            scene, exhibits, ind.attention,
            np.random.default_rng(np.random.SeedSequence([seed, EXHIBIT_STREAM])),
            min_progress=params.min_progress)
        body_gap = ind.personal_distance if body_gap is None else body_gap
        stop = body_gap + layout.robot_radius + layout.human_radius
        self.pursuit = Pursuit(delay=ind.delay, gap=ind.gap, side_offset=ind.side_offset,
                               free_speed=ind.free_speed,
                               stop_distance=stop, speed_gain=params.speed_gain,
                               relaxation=params.relaxation, max_speed=params.max_speed)
        self.walker = HLWalker(scene, HLSettings(
            params.max_speed, params.horizon, params.eta, params.tau, params.safety_margin,
            body_gap - params.safety_margin), layout.human_radius, start,
            float(scene.task.human_heading))
        self.mode = ALONE
        self.others: list[Neighbour] = []
        self.following: np.ndarray | None = None
        self.waypoint: np.ndarray | None = None
        self._waypoint_gap: float | None = None
        self._shown_board = False
        self._pointed_board: int | None = None
        self._sees = False
        self._unseen = 0.0
        self._search_left = 0.0
        self._last_seen: np.ndarray | None = None
        self._leader_prev: np.ndarray | None = None
        self._heading = float(scene.task.human_heading)
        self._walking = True
        self._first = True
        self._clock = 0.0
        self._last_xy = start.copy()
        self._tick_xy: np.ndarray | None = None
        self._speed_now = 0.0
        self._robot_prev: np.ndarray | None = None
        self._path: np.ndarray = np.zeros((0, 2))
        self._plan(start)

    @property
    def sampled(self) -> dict[str, float]:
        """What this trial drew of the person: its individual values and the pointing bias
        (azimuth, elevation [rad]) its perception drew."""
        bias = self.perceiver.observer.bias
        return {**self.individual.as_dict(), "observer_bias_azimuth": float(bias[0]),
                "observer_bias_elevation": float(bias[1])}

    # --- intention, once per decision period ---------------------------------------------------
    def decide(self, visitor_xy: np.ndarray, cue: RobotCue | None) -> np.ndarray:
        """Update the intention from what it perceives of the robot; return the period's
        goal."""
        p = self.params
        xy = np.asarray(visitor_xy, float)
        if not self._first:
            self._clock += self.period
        moved = xy - self._last_xy
        # Walking (or just arrived in the hall): it looks where it goes; standing: around.
        self._walking = self._first or float(np.linalg.norm(moved)) > 0.1
        self._first = False
        if float(np.linalg.norm(moved)) > 0.1:
            self._heading = math.atan2(moved[1], moved[0])
        self._last_xy = xy.copy()
        if len(self._reachable) > 1 and self.rng.random() < 1.0 - math.exp(-p.switch_rate
                                                                              * self.period):
            others = [i for i in self._reachable if i != self.intended]
            self.intended = int(self.rng.choice(others))
        self.following = None
        self._shown_board = False
        self.percept = None
        self._watch = None
        fresh = False
        held = self.attraction.board is not None
        if cue is None:
            self._track_leader(None, leads=False, held=held)
        else:
            self.percept = percept = self.perceiver.perceive(
                cue.bodies, heading=self._heading if self._walking else None,
                utterance=cue.utterance, aim_xyz=cue.aim_xyz)
            reactions = reactions_of(cue.behavior.kind)
            if reactions.independent is not None:
                fresh = reactions.independent(self, xy, np.asarray(cue.position_xy, float),
                                              percept)
                if reactions.watched and percept.pointing is None:
                    self._watch = cue  # a gesture it has not seen yet: watched (reconsider)
            else:
                self._track_leader(percept, leads=False, held=held)
                if self.mode == FOLLOWING and self._last_seen is not None and \
                        self._pointed_board is None:
                    self.following = self._last_seen.copy()  # a leader it follows, still
            if percept.robot_seen:
                self._leader_prev = percept.robot_xy.copy()
        self.attraction.update(self._clock, xy)
        if self.waypoint is not None:
            gap = float(np.linalg.norm(self.waypoint - xy))
            stalled = (not fresh and self._waypoint_gap is not None
                       and gap > self._waypoint_gap - p.min_progress)
            if gap < p.waypoint_tolerance or stalled:
                self.waypoint, gap = None, None
            self._waypoint_gap = gap
        if self.mode == SEARCHING and self._last_seen is not None and self.attraction.board \
                is None and float(np.linalg.norm(self._last_seen - xy)) < p.waypoint_tolerance:
            self.mode = ALONE  # where it last saw its leader, and no leader there
        self._plan(xy)
        return self._path[-1].copy() if len(self._path) else xy

    def _track_leader(self, percept: Percept | None, *, leads: bool, held: bool) -> None:
        """Sight of the robot and the leader's state: a guiding robot seen within range is
        the leader; one beyond range, or unseen for longer than ``lost_time``, is lost and
        looked for (not while an exhibit holds it) for at most ``search_time``."""
        p = self.params
        seen = percept is not None and percept.robot_seen
        self._sees = seen
        if seen:
            self._last_seen = percept.robot_xy.copy()
            self._unseen = 0.0
        else:
            self._unseen += self.period
        in_range = seen and percept.distance <= p.influence_range
        if leads and in_range:
            if self.mode != FOLLOWING:
                self.pursuit.reset(self._speed_now)
            self.mode = FOLLOWING
            self._search_left = p.search_time
        elif self.mode == FOLLOWING and ((seen and not in_range) or self._unseen > p.lost_time):
            self.mode, self._search_left = SEARCHING, p.search_time
        elif self.mode == SEARCHING and not held:
            self._search_left -= self.period
            if self._search_left <= 0.0:
                self.mode = ALONE

    def acquire_leader(self, percept: Percept) -> bool:
        """Take the robot as its leader again (a robot that calls it over), from what it
        perceives: seen within range, followed; seen beyond, walked to (looked for); unseen,
        nothing. An exhibit that holds it lets go, and a waypoint or a board it was pointed at
        gives way. Returns False (no new waypoint), so a reaction can return it."""
        if not percept.robot_seen:
            self._sees = False
            self._unseen += self.period
            return False
        self._sees, self._unseen = True, 0.0
        self._last_seen = percept.robot_xy.copy()
        self.attraction.give_up()
        self.waypoint, self._pointed_board = None, None
        if percept.distance <= self.params.influence_range:
            if self.mode != FOLLOWING:
                self.pursuit.reset(self._speed_now)
            self.mode = FOLLOWING
            self.following = self._last_seen.copy()
        else:
            self.mode = SEARCHING
        self._search_left = self.params.search_time
        return False

    @property
    def watching(self) -> bool:
        """Whether it watches a gesture it has not seen yet (guide_sim.visitors.base.watches)."""
        return self._watch is not None

    def reconsider(self, visitor_xy: np.ndarray, cue: RobotCue, remaining: float
                   ) -> np.ndarray | None:
        """During a gesture step, every control period: a gesture it did not see at its
        decision (no arm raised then) is read once the arm holds it (and the robot is seen),
        and sends it to the
        perceived target as at a decision. Its own steering carries the new plan: returns
        None."""
        if self._watch is None or self.perceiver.arm_motion(cue.bodies) != "held":
            return None
        xy = np.asarray(visitor_xy, float)
        percept = self.perceiver.perceive(cue.bodies,
                                          heading=self._heading if self._walking else None,
                                          utterance=cue.utterance, aim_xyz=cue.aim_xyz)
        if percept.pointing is None:
            return None
        self._watch, self.percept = None, percept
        if self._read_gesture(percept):
            self._waypoint_gap = None
        self._plan(xy)
        return None

    def named_board(self, sentence: str | None) -> int | None:
        """The board a sentence names ("... to board C."), by its index (None: none)."""
        if not sentence:
            return None
        for i, b in enumerate(self.scene.boards):
            if re.search(rf"\bboard {re.escape(b.name)}\b", sentence, re.IGNORECASE):
                return i
        return None

    def walkable(self, point_xy: np.ndarray) -> np.ndarray:
        """``point_xy`` [m], or the centre of the free cell nearest to it where its body does
        not fit (a point read on a wall, in an obstacle's margin)."""
        lay = self.layout
        xy = np.clip(np.asarray(point_xy, float), 1e-6, np.array(self.scene.hall_size) - 1e-6)
        if bool(lay.lookup(lay.free_human, xy)):
            return xy
        return lay.flat_centers()[self._free_cell[int(lay.to_cell(xy))]].copy()

    def _shown(self, xy: np.ndarray, robot: np.ndarray, percept: Percept) -> bool:
        """A pointing robot is still its guide (followed while it drives to its spot), and
        what it shows is read (:meth:`_read_gesture`). Returns whether the waypoint is new."""
        self._track_leader(percept, leads=True, held=self.attraction.board is not None)
        if self.mode == FOLLOWING and self._last_seen is not None and \
                self._pointed_board is None:
            self.following = self._last_seen.copy()
        return self._read_gesture(percept)

    def _read_gesture(self, percept: Percept) -> bool:
        """A sentence heard names the intended board; a pointing gesture seen sends it to the
        perceived target first: a floor point is a waypoint; a board it reads becomes the
        intended one (unless the sentence named another), and it walks there from now on,
        leader or not, until a gesture shows it a way instead. Returns whether the waypoint is
        new."""
        named = self.named_board(percept.heard)
        if named is not None:
            self.intended = named
        if percept.pointing is None:
            return False
        self.following = None
        hit = percept.pointing.perceived
        if hit.board is not None:
            if named is None:
                self.intended = self.scene.boards.index(self.scene.board(hit.board))
            self._pointed_board = self.intended  # shown: it walks there from now on
            self.waypoint = None
            return False
        self._pointed_board = None  # a way shown, not a board
        target = self.walkable(hit.xyz[:2])
        if self.waypoint is None or np.linalg.norm(target - self.waypoint) > \
                self.params.waypoint_tolerance:
            self.waypoint = target
            return True
        return False

    def _led(self, xy: np.ndarray, robot: np.ndarray, percept: Percept) -> bool:
        """A robot driving ahead, seen within range, is its leader, until it has brought the
        visitor next to a board (or stopped near one), which becomes the intended board; a
        board it has already looked at is not one (a robot waiting next to it shows nothing)."""
        p = self.params
        self._track_leader(percept, leads=True, held=self.attraction.board is not None)
        if self.mode != FOLLOWING or self._last_seen is None:
            return False
        if self._pointed_board is not None:  # a board it was pointed at: it goes there
            self.intended, self._shown_board = self._pointed_board, True
            return False
        leader = self._last_seen
        d = np.linalg.norm(self._boards - leader, axis=1)
        stopped = self._leader_prev is not None and float(
            np.linalg.norm(leader - self._leader_prev)) < p.min_progress
        d[list(self.attraction.visited)] = np.inf  # a board it has looked at is not its goal
        if d.min() <= p.board_radius or (stopped and d.min() <= p.stopped_board_radius):
            self.intended = int(np.argmin(d))  # led to a board: this is the one
            self._shown_board = True
        else:
            self.following = leader.copy()
        return False

    def _goal(self) -> tuple[np.ndarray, DistanceField | None]:
        """What it walks to now and, for a board, its precomputed distance field."""
        board = self.attraction.board
        if board is not None:
            return self._boards[board], self._fields[board]
        if self.waypoint is not None:
            return self.waypoint, None
        if self.following is not None:
            return self.following, None
        if self.mode == SEARCHING and self._last_seen is not None:
            return self._last_seen, None
        return self._boards[self.intended], self._fields[self.intended]

    def _plan(self, xy: np.ndarray) -> None:
        """The shortest path (ignoring avoid areas) from ``xy`` to the current goal."""
        goal, field = self._goal()
        goal = np.asarray(goal, float)
        if field is None:
            if self.layout.segment_clear(xy, goal, self.layout.free_human):
                self._path = goal[None].copy()
                return
            field = distance_field(self.layout, self._graph, self.walkable(goal))
        if not np.isfinite(field.dist[int(self.layout.to_cell(xy))]):
            self._path = goal[None].copy()
            return
        self._path = field.path_from(xy, goal, self.layout.free_human)[1:]

    @property
    def pursuing(self) -> bool:
        """It steers at its leader this period (no exhibit, waypoint or shown board first)."""
        return self.following is not None and self.attraction.board is None \
            and self.waypoint is None

    # --- locomotion, every control period -------------------------------------------------------
    def steer(self, sim_time: float, visitor_xy: np.ndarray, robot_xy: np.ndarray
              ) -> tuple[np.ndarray, float] | None:
        """HL's velocity for this control period: at its leader (pursuit and speed
        matching), or along its path at its free speed; standing while it dwells."""
        p, dt = self.params, self.dt
        xy = np.asarray(visitor_xy, float)
        robot = np.asarray(robot_xy, float)
        v_robot = (robot - self._robot_prev) / dt if self._robot_prev is not None \
            else np.zeros(2)
        self._robot_prev = robot.copy()
        if self._tick_xy is not None:
            self._speed_now = float(np.linalg.norm(xy - self._tick_xy)) / dt
        self._tick_xy = xy.copy()
        if self._sees:
            self.pursuit.see(sim_time, robot)
        neighbours = [Neighbour(robot, self.layout.robot_radius, v_robot), *self.others]
        if self.attraction.dwelling:
            return xy, dt
        if self.pursuing and self.pursuit.has_track:
            target, speed = self.pursuit.command(sim_time, xy, dt)
            target = self.walkable(target)  # a place beside the leader may be in a wall
            if not self.layout.segment_clear(xy, target, self.layout.free_human):
                target = self._next_waypoint(xy)
            if target is None:
                return xy, dt
            v = self.walker.velocity(xy, neighbours, dt, speed=speed, direction=target - xy)
            return xy + v * dt, dt
        target = self._next_waypoint(xy)
        if target is None:
            return xy, dt
        last = len(self._path) == 1
        v = self.walker.velocity(xy, neighbours, dt, speed=self.individual.free_speed,
                                 point=target,
                                 tolerance=0.2 if last else p.waypoint_tolerance)
        return xy + v * dt, dt

    def _next_waypoint(self, xy: np.ndarray) -> np.ndarray | None:
        """The next point of its path (passed points dropped; None: no path)."""
        while len(self._path) > 1 and np.linalg.norm(self._path[0] - xy) < \
                self.params.waypoint_tolerance:
            self._path = self._path[1:]
        return self._path[0] if len(self._path) else None

"""The multi-behavior guide: MCTS over (behavior, robot position) with the prediction model.

An action is (behavior, offset on the behavior's sample arc): the arc (Fig. 3) lies around the
visitor's current position, symmetric about visitor -> guiding destination, which we take as
the point about 2.4 m further along the target human path (the straight line to the board
would put the robot inside the very area the visitor must avoid). In a simulation the robot
moves towards the action's arc position at the behavior's speed for one step (it holds its
position if that point is unusable: too close to an obstacle for the behavior, whose
clearance covers a pointing arm's reach; outside the hall; out of the visitor's sight; or so
close to the destination's view point that a visitor keeping its personal distance could not
arrive),
and the visitor's next cell is drawn from the prediction model under that behavior and the
robot position. Costs are the paper's C_final (planner/cost.py); simulations run until the
visitor arrives or the depth limit, where the target-path steps still to go are charged as
time cost (without it, dawdling would look cheap because the penalties fall past the horizon).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from planner import rollouts
from planner.behaviors import LEADING, POINTING, Behavior
from planner.cost import CostParams, GuidingMap, TargetPath, step_cost
from planner.group import GroupModelParams
from planner.guide import Command, Observation, PlanSummary
from planner.layout import Layout
from planner.mcts import SearchStats, best_child, principal_variation, search
from planner.params import Checked, param
from planner.paths import string_pull
from planner.per_layout import per_layout
from planner.prediction import HumanMotionPredictor, PredictionParams, categorical_from
from planner.visitor_model import BeliefParams, FollowerParams, VisitorModelParams


@dataclass(frozen=True)
class MCTSParams(Checked):
    """Search parameters. c is the paper's; the budget and depth are ours (see BENCHMARKS.md).

    Attributes:
        c: Exploration constant of the UCB score (paper: 1).
        iterations: Default iteration budget per decision (a seed fixes the result).
        time_budget: Cap [s] per decision; hitting it is reported in the stats.
        max_depth: Steps of t_per_step simulated (tree + rollout); at most 200, and
            ``batch`` at most 1024, so that a call's arrays stay small (batch x max_depth).
        batch: Leaves simulated per vectorised call.
        display_samples: Simulations averaged for the displayed best sequence.
        visitor_model: What the visitor perceives of the robot (``mcts-adaptive`` only;
            planner/visitor_model.py).
        follower: The follower among the kinds of visitor (``mcts-adaptive`` only).
        belief: The belief over the kind of visitor (``mcts-adaptive`` only).
        group: How its simulations predict a group (``mcts-adaptive`` only).
    """

    c: float = param(1.0, 0.0, 100.0)
    iterations: int = param(300, 1, 100_000)
    time_budget: float = param(1.0, 0.0, 3600.0, low_open=True, unit="s")
    max_depth: int = param(20, 1, 200)
    batch: int = param(32, 1, 1024)
    display_samples: int = param(16, 1, 1000)
    visitor_model: VisitorModelParams = field(default_factory=VisitorModelParams)
    follower: FollowerParams = field(default_factory=FollowerParams)
    belief: BeliefParams = field(default_factory=BeliefParams)
    group: GroupModelParams = field(default_factory=GroupModelParams)


@dataclass(frozen=True)
class Plan:
    """Result of one decision.

    Attributes:
        behavior: First behavior.
        robot_xy: (2,) first robot target (the chosen arc position) [m].
        behaviors: Names along the best sequence.
        robot_path: (d, 2) mean simulated robot positions along the best sequence [m].
        visitor_path: (d, 2) mean predicted visitor positions along it [m].
        expected_cost: Mean C_final of simulations through the first action.
        target: The target human path the costs were measured against.
        stats: Iterations, depth, wall time, whether the time cap was hit.
        p_follower: The belief that the visitor is a follower the search sampled from (None:
            the planner keeps no belief).
    """

    behavior: Behavior
    robot_xy: np.ndarray
    behaviors: tuple[str, ...]
    robot_path: np.ndarray
    visitor_path: np.ndarray
    expected_cost: float
    target: TargetPath
    stats: SearchStats
    p_follower: float | None = None

    def summary(self) -> PlanSummary:
        """The planner-independent summary the closed loop records."""
        return PlanSummary(self.behaviors, self.robot_path, self.visitor_path,
                           self.expected_cost, self.target.points, self.stats.iterations,
                           self.stats.time_capped, self.p_follower)


_NO_TRACE = np.full((1, 1, 2), np.nan)
"""The trace arrays of simulations without a trace (the kernel does not write them)."""


class GuideSearchModel:
    """The SearchModel of one decision: root state, target path, shared predictor and fields."""

    def __init__(self, planner: MCTSPlanner, cells: tuple[int, ...], robot_xy: np.ndarray,
                 target: TargetPath) -> None:
        self.planner = planner
        """The planner whose decision this is (its layout, behaviors, fields and costs)."""
        self.cells = np.array(cells)
        self.robot_xy = np.asarray(robot_xy, float)
        self.target = target
        self.n_offsets = planner.offsets.size
        self.n_actions = len(planner.behaviors) * self.n_offsets
        self.root_targets: tuple[np.ndarray, np.ndarray] | None = None
        """Arc positions (n_actions, 2) of every action at the root and their usability, once
        :meth:`root_actions` has run (the plan's first spot is read from them)."""

    def action_targets(self, cells: np.ndarray, actions: np.ndarray, *, sight: bool = True
                       ) -> tuple[np.ndarray, np.ndarray]:
        """Arc positions (B, 2) of actions (B,) for visitors in cells (B,), and usability.

        ``sight=False`` skips the line-of-sight test (simulations: the root's actions were
        checked with it; deeper steps use free space only, which is cheaper by half).
        """
        p = self.planner
        b, j = np.divmod(actions, self.n_offsets)
        v = p.centers[cells]
        toward = self._toward(cells)
        axis = np.arctan2(toward[:, 1] - v[:, 1], toward[:, 0] - v[:, 0]) + p.offsets[j]
        pos = v + p.radius[b, None] * np.stack([np.cos(axis), np.sin(axis)], axis=1)
        ok = p.layout.inside_hall(pos) & (p.layout.lookup(p.layout.clearance, pos) > p.clear[b])
        ok &= np.linalg.norm(pos - p.layout.destination_xy, axis=-1) >= p.keep_free
        if sight:
            ok &= p.layout.line_of_sight(v, pos)
        return pos, ok

    def root_actions(self) -> list[int]:
        acts = np.arange(self.n_actions)
        self.root_targets = self.action_targets(np.full(self.n_actions, self.cells[-1]), acts)
        usable = acts[self.root_targets[1]]
        if usable.size:
            return [int(a) for a in usable]
        # Nothing usable around the visitor: each behavior's first action, holding position.
        return [int(b * self.n_offsets) for b in range(len(self.planner.behaviors))]

    def _toward(self, cells: np.ndarray) -> np.ndarray:
        c = self.planner.centers
        v, t = c[cells], c[self.planner.guiding.lookahead_cells[cells]]
        same = np.linalg.norm(t - v, axis=-1) < 1e-6
        t = np.where(same[..., None], self.planner.layout.destination_xy, t)
        same = np.linalg.norm(t - v, axis=-1) < 1e-6
        return np.where(same[..., None], v + [1.0, 0.0], t)

    def _terminal_time(self, cells: np.ndarray, depth: np.ndarray) -> np.ndarray:
        """Time cost of the target-path steps still needed past ``depth``."""
        steps = np.ceil(self.planner.guiding.steps_to_go[cells] / self.planner.spacing)
        n_g = self.target.n_g
        extra = np.maximum(depth + steps - n_g, 0) - np.maximum(depth - n_g, 0)
        return self.planner.cost.w_t * self.planner.t_step * extra

    def draws(self, B: int, max_depth: int, rng: np.random.Generator
              ) -> tuple[np.ndarray, np.ndarray]:
        """The randomness of B simulations: rollout behaviors (B, max_depth) and one uniform per
        step for the visitor's draw (B, max_depth)."""
        return (rng.integers(len(self.planner.behaviors), size=(B, max_depth)),
                rng.random((B, max_depth)))

    def simulate(self, paths: np.ndarray, lengths: np.ndarray, max_depth: int,
                 rng: np.random.Generator, *, trace: bool = False
                 ) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Simulations (planner/rollouts.py, compiled): each path's actions, then random
        behaviors at the centre of their arcs, to arrival or the depth limit.

        ``paths`` (B, max_depth) holds each simulation's tree actions in its first
        ``lengths[b]`` entries. With ``trace``, also returns the robot and visitor positions
        (B, max_depth, 2) per step (NaN after arrival).
        """
        B = len(paths)
        behaviors, uniforms = self.draws(B, max_depth, rng)
        paths = np.ascontiguousarray(np.asarray(paths, np.int64)[:, :max_depth])
        cost = np.zeros(B)
        if trace:
            shape = (B, max_depth, 2)
            robot_tr, visitor_tr = np.full(shape, np.nan), np.full(shape, np.nan)
        else:  # not written
            robot_tr = visitor_tr = _NO_TRACE
        rollouts.simulate(paths, np.asarray(lengths, np.int64), behaviors, uniforms,
                          self.cells, self.robot_xy, self.target.points,
                          *self.planner.rollout_model.arrays(), cost, trace, robot_tr, visitor_tr)
        if trace:
            return cost, robot_tr, visitor_tr
        return cost

    def simulate_reference(self, paths: np.ndarray, lengths: np.ndarray,
                           behaviors: np.ndarray, uniforms: np.ndarray) -> np.ndarray:
        """The same simulations in plain numpy, from the same randomness: the reference the
        compiled kernel is tested against."""
        p = self.planner
        B, max_depth = behaviors.shape
        centre = self.n_offsets // 2
        acts = behaviors * self.n_offsets + centre
        for k in range(B):
            acts[k, :lengths[k]] = paths[k, :lengths[k]]
        hist = np.repeat(self.cells[None], B, axis=0)  # (B, l + 1), oldest first
        robot = np.repeat(self.robot_xy[None], B, axis=0)
        cost = np.zeros(B)
        active = np.ones(B, dtype=bool)
        for i in range(max_depth):
            idx = np.flatnonzero(active)
            if not idx.size:
                break
            h = hist[idx]
            a = acts[idx, i]
            b = a // self.n_offsets
            cand, ok = self.action_targets(h[:, -1], a, sight=False)
            cand = np.where(ok[:, None], cand, robot[idx])
            r_new = move_toward(robot[idx], cand, p.speed[b])
            _, _, mix = p.predictor.next_action_mixture(h[:, -1], h[:, 0], h[:, -2], r_new,
                                                        p.xi[b], p.radius[b])
            nxt = p.predictor.transitions.next_cell[h[:, -1],
                                                    categorical_from(mix, uniforms[idx, i])]
            cost[idx] += step_cost(i + 1, p.centers[nxt], p.avoid[nxt], self.target, p.t_step,
                                   p.cost)
            hist[idx] = np.concatenate([h[:, 1:], nxt[:, None]], axis=1)
            robot[idx] = r_new
            arrived = np.linalg.norm(p.centers[nxt] - p.layout.destination_xy, axis=1) <= \
                p.arrival_radius
            active[idx[arrived]] = False
        late = np.flatnonzero(active)
        if late.size:
            cost[late] += self._terminal_time(hist[late, -1], np.full(late.size, max_depth))
        return cost


def destination_keep_free(layout: Layout, arrival_radius: float, body_gap: float
                          ) -> float:
    """Radius [m] around the destination's view point the robot keeps free: standing closer, it
    would keep a visitor who respects its personal distance from arriving (ours)."""
    return arrival_radius + body_gap + layout.robot_radius + layout.human_radius


def move_toward(a: np.ndarray, b: np.ndarray, max_step: np.ndarray | float) -> np.ndarray:
    """Points from a towards b, at most ``max_step`` away from a (broadcasts over (..., 2))."""
    d = np.asarray(b, float) - np.asarray(a, float)
    n = np.sqrt((d * d).sum(axis=-1))
    scale = np.minimum(1.0, np.asarray(max_step, float) / np.maximum(n, 1e-12))
    return np.asarray(a, float) + d * scale[..., None]


class MCTSPlanner:
    """Plans (behavior, robot position) sequences for one layout; also a Guide.

    Args:
        layout: The hall as the planner sees it.
        params: Search parameters.
        prediction: The human motion model the search predicts the visitor with.
        behaviors: The behaviors the search chooses among.
        cost: Weights of the paper's C_final.
        arrival_radius: The visitor within this of the view point has arrived [m].
    """

    rollout_key = "rollouts"
    """The per-layout cache's name of :meth:`_rollout_model` (a planner that builds other
    arrays names them otherwise)."""

    def __init__(
        self,
        layout: Layout,
        params: MCTSParams | None = None,
        prediction: PredictionParams | None = None,
        *,
        behaviors: tuple[Behavior, ...] = (LEADING, POINTING),
        cost: CostParams | None = None,
        arrival_radius: float = 0.8,
        name: str = "mcts",
    ) -> None:
        self.name = name
        self.layout = layout
        self.params = params or MCTSParams()
        self.behaviors = tuple(behaviors)
        self.cost = cost or CostParams()
        self.arrival_radius = float(arrival_radius)
        self.predictor = HumanMotionPredictor(layout, prediction)
        self.keep_free = destination_keep_free(layout, self.arrival_radius,
                                               self.predictor.params.personal_distance)
        self.guiding = GuidingMap.of(layout, self.cost)
        self.centers = layout.flat_centers()
        self.avoid = layout.avoid.reshape(-1)
        self.offsets = self.predictor.params.area.offsets  # arc offsets [rad]
        self.t_step = self.predictor.params.motion.t_per_step
        self.spacing = self.predictor.params.motion.nominal_speed * self.t_step
        behaviors = self.behaviors
        self.radius = np.array([b.sample_radius for b in behaviors])
        self.xi = np.array([b.legibility_gain for b in behaviors])
        self.speed = np.array([b.speed for b in behaviors]) * self.t_step  # max move per step
        self.clear = np.array([max(b.clearance, layout.robot_radius) for b in behaviors])
        self.rollout_model = per_layout(
            layout, (self.rollout_key, self.predictor.params, self.cost, self.behaviors,
                     self.arrival_radius), self._rollout_model)
        self._warm_up()

    def _warm_up(self) -> None:
        """Compile (or load from numba's cache) the search's kernels now, so that no decision's
        time budget pays for it: the simulations, the tree's, the target path's cell lookup and
        string pulling (before the search) and the plan summary's."""
        dest = self.layout.destination_xy
        self.layout.cell_index(float(dest[0]), float(dest[1]))
        cell = int(self.predictor.snap(self.layout.to_cell(dest)))
        model = self.search_model((cell,) * (self.predictor.params.history + 1), dest,
                                  TargetPath(dest[None].copy()))
        root, _ = search(model, rng=np.random.default_rng(0), iterations=2, max_depth=2, batch=2)
        principal_variation(root)
        string_pull(self.layout, np.repeat(dest[None], 3, axis=0), self.layout.free_human)

    def search_model(self, cells: tuple[int, ...], robot_xy: np.ndarray, target: TargetPath
                     ) -> GuideSearchModel:
        """The SearchModel of one decision (a richer planner returns its own)."""
        return GuideSearchModel(self, cells, robot_xy, target)

    def _rollout_model(self) -> rollouts.RolloutModel:
        """The flat arrays the compiled simulations read (built once per layout)."""
        pr, prm, L = self.predictor, self.predictor.params, self.layout
        k = pr.kernel
        with np.errstate(over="ignore", invalid="ignore"):
            E = np.where(np.isfinite(k.advantage_by_cell),
                         np.exp(prm.beta_a * k.advantage_by_cell), 0.0)
        scalars = rollouts.pack_scalars(
            beta_g=prm.beta_g, beta_a=prm.beta_a, cos_half_fan=np.cos(prm.theta_m / 2.0),
            keep_away=k.keep_away, d_social=prm.d_social, k_n=prm.k_n,
            lambda_=prm.lambda_, destination=L.destination,
            arrival_radius=self.arrival_radius, keep_free=self.keep_free,
            t_step=self.t_step, spacing=self.spacing,
            w_d=self.cost.w_d, k_d=self.cost.k_d, w_t=self.cost.w_t,
            w_aff=self.cost.w_aff, C_0=self.cost.C_0, w_disc=self.cost.w_disc,
            personal_zone=self.cost.personal_zone, cell=L.cell, nx=L.shape[1],
            ny=L.shape[0], size_x=L.size[0], size_y=L.size[1])
        clearance = L.clearance.reshape(-1).copy()
        lookahead = self.guiding.lookahead_cells.astype(np.int64)
        destination_xy = np.asarray(L.destination_xy, float).copy()
        radius, clear = self.radius.astype(float), self.clear.astype(float)
        arc = self.offsets.astype(float)
        arc_xy, arc_ok, arrived = rollouts.spot_table(self.centers, clearance, lookahead, arc,
                                                      radius, clear, destination_xy, scalars)
        return rollouts.RolloutModel(
            centers=self.centers, clearance=clearance, lookahead=lookahead,
            avoid=self.avoid.copy(), steps_to_go=self.guiding.steps_to_go.astype(float), V=k.V,
            reachable=k.reachable, E=np.ascontiguousarray(E),
            adv=np.ascontiguousarray(np.where(np.isfinite(k.advantage_by_cell),
                                              k.advantage_by_cell, -1e300)),
            dirs=np.ascontiguousarray(k.directions), offsets=np.ascontiguousarray(k.offsets),
            moving=k.moving.copy(), blocked=pr.transitions.blocked,
            next_cell=pr.transitions.next_cell.astype(np.int64), arc=arc, radius=radius,
            clear=clear, speed=self.speed.astype(float), xi=self.xi.astype(float),
            destination_xy=destination_xy, arc_xy=arc_xy, arc_ok=arc_ok, arrived=arrived,
            scalars=scalars)

    def plan(
        self,
        visitor_history_xy: np.ndarray,
        robot_xy: np.ndarray,
        *,
        iterations: int | None = None,
        time_budget: float | None = None,
        seed: int = 0,
    ) -> Plan:
        """Search from the measured state; anytime within the iteration and time budgets.

        The time budget covers the whole call: the search gets what is left after setting up,
        less a tenth kept for summarising the best sequence.
        """
        start = time.perf_counter()
        budget = time_budget if time_budget is not None else self.params.time_budget
        history = np.asarray(visitor_history_xy, dtype=float).reshape(-1, 2)
        l = self.predictor.params.history
        if len(history) < l + 1:
            history = np.vstack([np.repeat(history[:1], l + 1 - len(history), axis=0), history])
        cells = tuple(int(c) for c in self.predictor.snap(self.layout.to_cell(history[-(l + 1):])))
        target = self.guiding.target_path(history[-1], self.spacing)
        model = self.search_model(cells, robot_xy, target)
        rng = np.random.default_rng(seed)
        root, stats = search(
            model, rng=rng,
            iterations=iterations if iterations is not None else self.params.iterations,
            time_budget=max(0.0, 0.9 * budget - (time.perf_counter() - start)),
            max_depth=self.params.max_depth, c=self.params.c, batch=self.params.batch)
        first = best_child(root)
        if first is None:  # no simulation finished: hold position, lead
            return Plan(self.behaviors[0], np.asarray(robot_xy, float), (),
                        np.zeros((0, 2)), np.zeros((0, 2)), math.nan, target, stats,
                        getattr(model, "p_follower", None))
        seq = tuple(n.action for n in principal_variation(root))
        pos, ok = model.root_targets if model.root_targets is not None else \
            model.action_targets(np.full(model.n_actions, cells[-1]), np.arange(model.n_actions))
        behaviors = self.behaviors
        n_off = model.n_offsets
        n = self.params.display_samples
        _, robot_tr, visitor_tr = model.simulate(np.tile(np.array(seq, np.int64), (n, 1)),
                                                 np.full(n, len(seq)), len(seq), rng,
                                                 trace=True)
        with np.errstate(invalid="ignore"):
            keep = ~np.isnan(visitor_tr[:, :, 0]).all(axis=0)
            robot_path = np.nanmean(robot_tr[:, keep], axis=0)
            visitor_path = np.nanmean(visitor_tr[:, keep], axis=0)
        return Plan(
            behavior=behaviors[first.action // n_off],
            robot_xy=pos[first.action] if ok[first.action] else np.asarray(robot_xy, float),
            behaviors=tuple(behaviors[a // n_off].name for a in seq[:len(robot_path)]),
            robot_path=robot_path,
            visitor_path=visitor_path,
            expected_cost=first.mean_cost,
            target=target,
            stats=stats,
            p_follower=getattr(model, "p_follower", None),
        )

    def command(self, obs: Observation) -> Command:
        """The plan's first behavior and spot, with the way shown along the target path
        (what a gesture points at and says; a kind that does not gesture ignores it)."""
        plan = self.plan(obs.visitor_history_xy, obs.robot_xy, seed=obs.seed)
        point_at, utterance = pointing_cue(self.layout, plan.target, obs.visitor_xy,
                                           robot_xy=plan.robot_xy)
        return Command(plan.behavior, plan.robot_xy, point_at, utterance, plan.summary())


def pointing_cue(layout: Layout, target: TargetPath, visitor_xy: np.ndarray,
                 min_distance: float = 1.5, robot_xy: np.ndarray | None = None
                 ) -> tuple[np.ndarray, str]:
    """What to point at and say: the target path's next turn at least ``min_distance`` from the
    visitor (a detour corner: stable from step to step) and from where the robot will stand
    (no arm can show a point at its own feet), else the destination board."""
    name = layout.goal_names[layout.destination]
    corners = target.corners if target.corners is not None else target.points
    turns = corners[1:-1]
    keep = np.linalg.norm(turns - visitor_xy, axis=1) >= min_distance
    if robot_xy is not None:
        keep &= np.linalg.norm(turns - np.asarray(robot_xy, float), axis=1) >= min_distance
    far = turns[keep]
    if len(far):
        return far[0], f"This way please, around the marked area, to board {name}."
    return layout.destination_xy.copy(), f"Board {name} is right over there."

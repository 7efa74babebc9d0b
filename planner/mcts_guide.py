"""The multi-behavior guide: MCTS over (behavior, robot position) with the prediction model.

Node state = visitor history cells + robot position; an action = (behavior, candidate position
on the behavior's sample arc). Children come from the sample area (Fig. 3) around the node's
visitor, symmetric about visitor -> guiding destination, which we take as the point about
2.4 m further along the target human path (the straight line to the board would put the
robot inside the very area the visitor must avoid). The robot moves towards the candidate at
the behavior's speed for one step; the visitor's next cell is drawn from the prediction model
under that behavior and robot position. Costs are the paper's C_final (planner/cost.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from planner.behaviors import LEADING, POINTING, Behavior
from planner.cost import CostParams, GuidingMap, TargetPath, step_cost
from planner.guide import Command, Observation
from planner.layout import Layout
from planner.mcts import Child, SearchStats, best_child, principal_variation, search
from planner.prediction import HumanMotionPredictor, PredictionParams
from planner.sample_area import arc_positions


@dataclass(frozen=True)
class MCTSParams:
    """Search parameters. c is the paper's; the budget and depth are ours (see BENCHMARKS.md).

    Attributes:
        c: Exploration constant of the UCB score (paper: 1).
        iterations: Default iteration budget per decision (a seed fixes the result).
        time_budget: Cap [s] per decision; hitting it is reported in the stats.
        max_depth: Steps of t_per_step searched (tree + rollout).
        batch: Leaves simulated per batched rollout call.
        arrival_radius: Visitor within this of the view point has arrived [m].
        behaviors: The behaviors the search chooses among.
    """

    c: float = 1.0
    iterations: int = 300
    time_budget: float = 0.25
    max_depth: int = 14
    batch: int = 32
    arrival_radius: float = 0.8
    behaviors: tuple[Behavior, ...] = (LEADING, POINTING)
    cost: CostParams = field(default_factory=CostParams)


@dataclass(frozen=True, slots=True)
class NodeState:
    """Visitor history cells (oldest first, l + 1) and robot position [m]."""

    cells: tuple[int, ...]
    robot_xy: tuple[float, float]


@dataclass(frozen=True)
class Plan:
    """Result of one decision.

    Attributes:
        behavior: First behavior.
        robot_xy: (2,) first robot target (the chosen candidate position) [m].
        behaviors: Names along the best sequence.
        robot_path: (d, 2) robot positions along the best sequence [m].
        visitor_path: (d, 2) predicted visitor positions along it [m].
        expected_cost: Mean C_final of simulations through the first action.
        target: The target human path the costs were measured against.
        stats: Iterations, depth, wall time, whether the time cap was hit.
    """

    behavior: Behavior
    robot_xy: np.ndarray
    behaviors: tuple[str, ...]
    robot_path: np.ndarray
    visitor_path: np.ndarray
    expected_cost: float
    target: TargetPath
    stats: SearchStats


class GuideSearchModel:
    """The SearchModel of one decision: fixed target path, shared predictor and fields."""

    def __init__(self, planner: MCTSPlanner, target: TargetPath) -> None:
        self.p = planner
        self.target = target

    def _toward(self, cells: np.ndarray) -> np.ndarray:
        c = self.p.centers
        v, t = c[cells], c[self.p.guiding.lookahead_cells[cells]]
        same = np.linalg.norm(t - v, axis=-1) < 1e-6
        t = np.where(same[..., None], self.p.layout.destination_xy, t)
        same = np.linalg.norm(t - v, axis=-1) < 1e-6
        return np.where(same[..., None], v + [1.0, 0.0], t)

    def _arrived(self, cells: np.ndarray) -> np.ndarray:
        d = np.linalg.norm(self.p.centers[cells] - self.p.layout.destination_xy, axis=-1)
        return d <= self.p.params.arrival_radius

    def _step_cost(self, i: np.ndarray, cells: np.ndarray) -> np.ndarray:
        return step_cost(i, self.p.centers[cells], self.p.avoid[cells], self.target,
                         self.p.t_step, self.p.params.cost)

    def leaf_cost(self, state: NodeState, depth: int) -> float:
        return float(self._terminal_time(np.array([state.cells[-1]]), depth)[0])

    def _terminal_time(self, cells: np.ndarray, depth: int | np.ndarray) -> np.ndarray:
        """Time cost of the steps still needed past ``depth`` (rollouts stop at max depth)."""
        steps = np.ceil(self.p.guiding.steps_to_go[cells] / self.p.spacing)
        n_g = self.target.n_g
        extra = np.maximum(depth + steps - n_g, 0) - np.maximum(np.asarray(depth) - n_g, 0)
        return self.p.params.cost.w_t * self.p.t_step * extra

    def expand(self, state: NodeState, depth: int, rng: np.random.Generator) -> list[Child]:
        p = self.p
        cur = state.cells[-1]
        v = p.centers[cur]
        toward = self._toward(np.array([cur]))[0]
        robot = np.asarray(state.robot_xy)
        # All behaviors' arcs at once: (n_behaviors * n_offsets, 2).
        pos = (arc_positions(v, toward, 1.0, p.offsets)[None] - v) * p.radius[:, None, None] + v
        pos = pos.reshape(-1, 2)
        ok = p.layout.inside_hall(pos) & p.layout.lookup(p.layout.free_robot, pos)
        ok &= p.layout.line_of_sight(np.broadcast_to(v, pos.shape), pos)
        ok = ok.reshape(len(p.params.behaviors), -1)
        b_idx, o_idx = np.nonzero(ok)
        cands = pos.reshape(ok.shape + (2,))[b_idx, o_idx]
        missing = np.flatnonzero(~ok.any(axis=1))  # no usable position: hold the current one
        if missing.size:
            b_idx = np.concatenate([b_idx, missing])
            cands = np.vstack([cands, np.repeat(robot[None], missing.size, axis=0)])
        reached = move_toward(robot, cands, p.speed[b_idx])
        n = b_idx.size
        l = p.predictor.params.history
        nxt = p.predictor.step(rng, np.full(n, cur), np.full(n, state.cells[-1 - l]),
                               np.full(n, state.cells[-2]), reached, p.xi[b_idx],
                               p.radius[b_idx])
        costs = self._step_cost(np.full(n, depth + 1), nxt)
        arrived = self._arrived(nxt)
        names = [b.name for b in p.params.behaviors]
        head = state.cells[1:]
        return [
            Child((names[b_idx[k]], (float(cands[k, 0]), float(cands[k, 1]))),
                  NodeState(head + (int(nxt[k]),),
                            (float(reached[k, 0]), float(reached[k, 1]))),
                  float(costs[k]), bool(arrived[k]))
            for k in range(n)
        ]

    def rollout(self, states: list[NodeState], depths: np.ndarray, max_depth: int,
                rng: np.random.Generator) -> np.ndarray:
        """Random rollouts: random behavior and arc position each step, visitor sampled."""
        p = self.p
        B = len(states)
        hist = np.array([s.cells for s in states])  # (B, l + 1)
        robot = np.array([s.robot_xy for s in states], dtype=float)
        depth = depths.astype(int).copy()
        cost = np.zeros(B)
        active = depth < max_depth
        nb = len(p.params.behaviors)
        radius, xi, speed = p.radius, p.xi, p.speed
        while active.any():
            idx = np.flatnonzero(active)
            h = hist[idx]
            cur = h[:, -1]
            v = p.centers[cur]
            toward = self._toward(cur)
            b = rng.integers(nb, size=idx.size)
            j = rng.integers(p.offsets.size, size=idx.size)
            axis = np.arctan2(toward[:, 1] - v[:, 1], toward[:, 0] - v[:, 0]) + p.offsets[j]
            cand = v + radius[b, None] * np.stack([np.cos(axis), np.sin(axis)], axis=1)
            ok = p.layout.inside_hall(cand) & p.layout.lookup(p.layout.free_robot, cand)
            cand = np.where(ok[:, None], cand, robot[idx])
            r_new = move_toward(robot[idx], cand, speed[b])
            nxt = p.predictor.step(rng, cur, h[:, 0], h[:, -2], r_new, xi[b], radius[b])
            d = depth[idx] + 1
            cost[idx] += self._step_cost(d, nxt)
            hist[idx] = np.concatenate([h[:, 1:], nxt[:, None]], axis=1)
            robot[idx] = r_new
            depth[idx] = d
            arrived = self._arrived(nxt)
            still = ~arrived & (d < max_depth)
            stop = idx[~arrived & ~still]
            if stop.size:
                cost[stop] += self._terminal_time(hist[stop, -1], depth[stop])
            active[idx] = still
        return cost


def move_toward(a: np.ndarray, b: np.ndarray, max_step: np.ndarray | float) -> np.ndarray:
    """Points from a towards b, at most ``max_step`` away from a (broadcasts over (..., 2))."""
    d = np.asarray(b, float) - np.asarray(a, float)
    n = np.sqrt((d * d).sum(axis=-1))
    scale = np.minimum(1.0, np.asarray(max_step, float) / np.maximum(n, 1e-12))
    return np.asarray(a, float) + d * scale[..., None]


class MCTSPlanner:
    """Plans (behavior, robot position) sequences for one layout; also a Guide."""

    def __init__(
        self,
        layout: Layout,
        params: MCTSParams | None = None,
        prediction: PredictionParams | None = None,
        *,
        name: str = "mcts",
    ) -> None:
        self.name = name
        self.layout = layout
        self.params = params or MCTSParams()
        self.predictor = HumanMotionPredictor(layout, prediction)
        self.guiding = GuidingMap(layout, self.params.cost)
        self.centers = layout.flat_centers()
        self.avoid = layout.avoid.reshape(-1)
        self.offsets = self.predictor.params.area.offsets
        self.t_step = self.predictor.params.motion.t_per_step
        self.spacing = self.predictor.params.motion.nominal_speed * self.t_step
        behaviors = self.params.behaviors
        self.radius = np.array([b.sample_radius for b in behaviors])
        self.xi = np.array([b.legibility_gain for b in behaviors])
        self.speed = np.array([b.speed for b in behaviors]) * self.t_step  # max move per step

    def plan(
        self,
        visitor_history_xy: np.ndarray,
        robot_xy: np.ndarray,
        *,
        iterations: int | None = None,
        time_budget: float | None = None,
        seed: int = 0,
    ) -> Plan:
        """Search from the measured state; anytime within the iteration and time budgets."""
        history = np.asarray(visitor_history_xy, dtype=float).reshape(-1, 2)
        l = self.predictor.params.history
        if len(history) < l + 1:
            history = np.vstack([np.repeat(history[:1], l + 1 - len(history), axis=0), history])
        cells = tuple(int(c) for c in self.layout.to_cell(history[-(l + 1):]))
        target = self.guiding.target_path(history[-1], self.spacing)
        model = GuideSearchModel(self, target)
        root_state = NodeState(cells, (float(robot_xy[0]), float(robot_xy[1])))
        root, stats = search(
            model, root_state, rng=np.random.default_rng(seed),
            iterations=iterations if iterations is not None else self.params.iterations,
            time_budget=time_budget if time_budget is not None else self.params.time_budget,
            max_depth=self.params.max_depth, c=self.params.c, batch=self.params.batch)
        first = best_child(root)
        seq = principal_variation(root)
        if first is None:  # no simulation finished: hold position, lead
            return Plan(self.params.behaviors[0], np.asarray(robot_xy, float), (),
                        np.zeros((0, 2)), np.zeros((0, 2)), math.nan, target, stats)
        by_name = {b.name: b for b in self.params.behaviors}
        return Plan(
            behavior=by_name[first.action[0]],
            robot_xy=np.array(first.action[1]),
            behaviors=tuple(n.action[0] for n in seq),
            robot_path=np.array([n.state.robot_xy for n in seq]),
            visitor_path=self.centers[[n.state.cells[-1] for n in seq]],
            expected_cost=first.mean_cost,
            target=target,
            stats=stats,
        )

    def command(self, obs: Observation) -> Command:
        plan = self.plan(obs.visitor_history_xy, obs.robot_xy, seed=obs.seed)
        point_at = utterance = None
        if plan.behavior.gestures:
            point_at, utterance = pointing_cue(self.layout, plan.target, obs.visitor_xy)
        return Command(plan.behavior, plan.robot_xy, point_at, utterance, plan)


def pointing_cue(layout: Layout, target: TargetPath, visitor_xy: np.ndarray,
                 min_distance: float = 2.0) -> tuple[np.ndarray, str]:
    """What to point at and say: the first target-path point beyond ``min_distance`` that
    the straight line from the visitor does not reach without crossing an avoid area
    (a detour corner), else the destination."""
    name = layout.goal_names[layout.destination]
    dest = layout.destination_xy
    pts = target.points
    far = pts[np.linalg.norm(pts - visitor_xy, axis=1) >= min_distance]
    if len(far) and not layout.segment_clear(visitor_xy, dest, ~layout.avoid):
        # Point at the furthest point still reachable in a straight avoid-free line.
        clear = layout.segment_clear(np.broadcast_to(visitor_xy, far.shape), far, ~layout.avoid)
        k = int(np.flatnonzero(clear)[-1]) if clear.any() else 0
        return far[k], f"This way please, around the marked area, to board {name}."
    return dest, f"Board {name} is right over there."

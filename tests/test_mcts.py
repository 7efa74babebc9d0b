"""MCTS on toy models with known answers, and the guide planner's contract."""

from __future__ import annotations

import time
from collections import defaultdict

import numpy as np
import pytest

from planner.behaviors import LEADING, POINTING
from planner.mcts import search
from planner.mcts_guide import MCTSPlanner
from planner.sample_area import SampleAreaParams, arc_offsets, candidate_positions


class ToyModel:
    """Cost of a simulation = sum of per-action costs along the path, random after it."""

    def __init__(self, action_costs, depth_noise=0.0):
        self.costs = np.asarray(action_costs, float)
        self.n_actions = len(action_costs)
        self.noise = depth_noise
        self.log: list[tuple[tuple[int, ...], float]] = []

    def root_actions(self):
        return list(range(self.n_actions))

    def simulate(self, paths, lengths, max_depth, rng):
        out = []
        for row, n in zip(paths, lengths, strict=True):
            path = [int(a) for a in row[:n]]
            acts = path + list(rng.integers(self.n_actions, size=max_depth - n))
            c = float(self.costs[acts].sum() + self.noise * rng.standard_normal())
            self.log.append((tuple(path), c))
            out.append(c)
        return np.array(out)


def test_unvisited_children_first():
    model = ToyModel([3.0, 1.0, 2.0])
    root, _stats = search(model, rng=np.random.default_rng(0), iterations=3, max_depth=3,
                         batch=1)
    assert [ch.n for ch in root.children] == [1, 1, 1]
    # Same with a batch: virtual visits spread one batch over distinct children.
    root, _ = search(model, rng=np.random.default_rng(0), iterations=3, max_depth=3, batch=3)
    assert [ch.n for ch in root.children] == [1, 1, 1]


def test_backed_up_values_are_means_of_simulation_costs():
    model = ToyModel([3.0, 1.0, 2.0], depth_noise=0.5)
    root, stats = search(model, rng=np.random.default_rng(1), iterations=200, max_depth=4,
                         batch=8)
    by_prefix: dict[tuple[int, ...], list[float]] = defaultdict(list)
    for path, c in model.log:
        for k in range(len(path) + 1):
            by_prefix[path[:k]].append(c)
    stack = [root]
    checked = 0
    while stack:
        node = stack.pop()
        if node.n:
            assert node.mean_cost == pytest.approx(np.mean(by_prefix[node.path()]))
            assert node.n == len(by_prefix[node.path()])
            checked += 1
        stack.extend(node.children or [])
    assert checked > 10 and root.n == stats.iterations == 200


def test_finds_the_known_best_first_action():
    model = ToyModel([3.0, 1.0, 2.0, 2.5], depth_noise=2.0)
    root, _ = search(model, rng=np.random.default_rng(2), iterations=400, max_depth=5, batch=8)
    best = max(root.children, key=lambda ch: ch.n)
    assert best.action == 1


def test_candidate_set_symmetric_count_and_usable(scenes):
    layout = scenes["scene1"].layout
    area = SampleAreaParams()
    offsets = arc_offsets(area.theta_s, area.dtheta)
    # theta_s = pi/3 total, dtheta = pi/10: offsets 0, +-pi/10 (2 pi/10 > pi/6).
    assert len(offsets) == 3 and np.allclose(offsets, [-np.pi / 10, 0.0, np.pi / 10])
    assert len(arc_offsets(np.pi, np.pi / 10)) == 11
    visitor = np.array([3.0, 9.5])  # beside the round display case at (4.5, 9.5)
    toward = np.array([6.0, 9.5])
    pos, ok = candidate_positions(layout, visitor, toward, 1.5, offsets)
    d = pos - visitor
    assert np.allclose(np.sort(d[:, 1]), np.sort(-d[:, 1]))  # mirror images about the axis
    assert np.allclose(np.linalg.norm(d, axis=1), 1.5)
    assert not ok[1], "the straight-ahead candidate is inside the display case"
    for p in pos[ok]:
        assert layout.lookup(layout.free_robot, p) and layout.line_of_sight(visitor, p)
    # Behind a tall partition: no line of sight, so no candidate.
    scene3 = scenes["scene3"].layout
    _hidden, ok3 = candidate_positions(scene3, np.array([3.5, 11.0]), np.array([6.0, 11.0]),
                                      2.0, offsets)
    assert not ok3.any()


@pytest.fixture(scope="module")
def planner(scene1):
    return MCTSPlanner(scene1.layout)


def test_plan_is_deterministic_for_a_seed(planner, scene1):
    h = np.array([scene1.task.human_start] * 3)
    a = planner.plan(h, np.array(scene1.task.robot_start), iterations=128, seed=7)
    b = planner.plan(h, np.array(scene1.task.robot_start), iterations=128, seed=7)
    assert a.behavior == b.behavior and np.array_equal(a.robot_xy, b.robot_xy)
    assert a.behaviors == b.behaviors and np.array_equal(a.visitor_path, b.visitor_path)
    assert a.expected_cost == b.expected_cost and a.stats.iterations == 128
    assert a.behavior in (LEADING, POINTING)


def test_plan_is_anytime(planner, scene1):
    h = np.array([scene1.task.human_start] * 3)
    t = time.perf_counter()
    plan = planner.plan(h, np.array(scene1.task.robot_start), iterations=10**6,
                        time_budget=0.05, seed=0)
    elapsed = time.perf_counter() - t
    # The budget, not the iteration count, ended the search; the wall clock only bounds it
    # loosely (a loaded machine stretches one iteration, never a million of them).
    assert plan.stats.time_capped and 0 < plan.stats.iterations < 10**6
    assert elapsed < 0.05 + 0.5


def test_first_action_is_on_the_sample_arc(planner, scene1):
    h = np.array([scene1.task.human_start] * 3)
    plan = planner.plan(h, np.array(scene1.task.robot_start), iterations=64, seed=0)
    gap = np.linalg.norm(plan.robot_xy - h[-1])
    # The arc is centred on the visitor's grid cell: within half a cell diagonal of h[-1].
    assert gap == pytest.approx(plan.behavior.sample_radius, abs=0.15)


def test_search_actions_respect_clearance_and_sight(planner, scenes):
    """The positions the search uses: a pointing spot needs an arm's reach of clearance, and
    no root action stands in an obstacle or out of the visitor's sight."""
    from planner.mcts_guide import GuideSearchModel

    layout = planner.layout
    visitor = np.array([3.0, 9.5])  # beside the round display case at (4.5, 9.5)
    cells = tuple(int(c) for c in layout.to_cell(np.array([visitor] * 3)))
    model = GuideSearchModel(planner, cells, visitor + [0.0, -1.0],
                             planner.guiding.target_path(visitor, planner.spacing))
    acts = np.arange(model.n_actions)
    pos, ok = model.action_targets(np.full(acts.size, cells[-1]), acts)
    b = acts // model.n_offsets
    clearance = layout.lookup(layout.clearance, pos)
    assert np.all(clearance[ok] > planner.clear[b[ok]])
    # The arm's-reach rule bites here: spots a base would fit on are refused for pointing.
    assert (~ok & (clearance > layout.robot_radius)).any()
    assert np.all(planner.clear[b] >= layout.robot_radius)
    assert layout.line_of_sight(np.broadcast_to(planner.centers[cells[-1]], pos.shape),
                                pos)[ok].all()
    assert set(model.root_actions()) == set(acts[ok].tolist())

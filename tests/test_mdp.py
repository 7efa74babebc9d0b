"""Value iteration against a brute-force Bellman solution; shape of V*."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planner.geometry import Box
from planner.layout import Obstacle2D, build_layout
from planner.mdp import MotionModel, make_actions, make_transitions, rewards, solve_goals


@pytest.fixture(scope="module")
def small():
    layout = build_layout(
        size=(3.0, 2.4), obstacles=(Obstacle2D(Box((1.5, 1.0), (0.2, 1.0)), 1.0),), avoid=(),
        goal_names=("G",), goal_xy=np.array([[2.5, 1.2]]), destination=0, cell=0.2,
        human_radius=0.1)
    model = MotionModel(speeds=(0.0, 0.2, 0.4), n_headings=8)
    return layout, model


def brute_force_values(layout, model, goal):
    """Plain Python Bellman iteration, cell by cell and action by action, to convergence."""
    actions = make_actions(model, layout.cell)
    tr = make_transitions(layout, model, actions)
    R = rewards(tr, model, goal)
    free = layout.free_human.reshape(-1)
    n, m = tr.next_cell.shape
    V = [0.0] * n
    for _ in range(2000):
        delta = 0.0
        new = list(V)
        for s in range(n):
            if not free[s] or goal[s]:
                continue
            best = max(R[s, a] + model.gamma * V[tr.next_cell[s, a]] for a in range(m))
            delta = max(delta, abs(best - V[s]))
            new[s] = best
        V = new
        if delta < 1e-13:
            break
    return np.array(V)


@pytest.mark.parametrize("gamma", [0.9, 1.0])
def test_value_iteration_matches_brute_force(small, gamma):
    layout, model = small
    model = replace(model, gamma=gamma)
    gv = solve_goals(layout, model)
    ref = brute_force_values(layout, model, gv.goal_mask[0])
    free = layout.free_human.reshape(-1)
    assert np.max(np.abs(gv.V[0][free] - ref[free])) < 1e-6


def test_value_zero_at_goal_negative_elsewhere_and_rises_along_greedy_path(small):
    layout, model = small
    gv = solve_goals(layout, model)
    V, Q, goal = gv.V[0], gv.Q[0], gv.goal_mask[0]
    free = layout.free_human.reshape(-1)
    assert np.all(V[goal] == 0.0)
    assert np.all(V[free & ~goal] < 0.0)
    actions = make_actions(model, layout.cell)
    tr = make_transitions(layout, model, actions)
    s = int(layout.to_cell(np.array([0.3, 0.3])))
    for _ in range(50):
        if goal[s]:
            break
        nxt = tr.next_cell[s, int(np.argmax(Q[s]))]
        assert V[nxt] > V[s]
        s = nxt
    assert goal[s], "the greedy policy reaches the goal (around the wall)"


def test_standing_is_never_optimal_off_goal(small):
    layout, model = small
    gv = solve_goals(layout, model)
    actions = make_actions(model, layout.cell)
    free = layout.free_human.reshape(-1) & ~gv.goal_mask[0]
    greedy = gv.Q[0][free].argmax(axis=1)
    assert not actions.standing[greedy].any()


def test_scene_values_converge_in_path_length_sweeps(scene1):
    gv = solve_goals(scene1.layout, MotionModel())
    # Longest optimal path in a 16 x 12 m hall at 1.2 m/step is well under 40 steps.
    assert all(n < 40 for n in gv.sweeps)
    free = scene1.layout.free_human.reshape(-1)
    assert np.isfinite(gv.V[:, free]).all()

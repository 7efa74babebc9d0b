"""The paper's cost terms (eq. 1-10) on hand-computed cases, and the target human path."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from planner.cost import (
    CostParams,
    GuidingMap,
    TargetPath,
    affordance_cost,
    distance_cost,
    final_cost,
    step_cost,
    time_cost,
)

TARGET = TargetPath(np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]))  # n_g = 2
REAL = np.array([[0.0, 1.0], [1.0, 1.0], [2.0, 0.0], [3.0, 0.0]])


def test_distance_cost_time_aligned_then_final_point():
    # i=1: |(0,1)-(1,0)|, i=2: |(1,1)-(2,0)|, i=3: at the end point, i=4: 1 m past it
    assert distance_cost(REAL, TARGET) == pytest.approx(2 * np.sqrt(2) + 0.0 + 1.0)


def test_time_cost_counts_steps_beyond_n_g():
    assert time_cost(4, TARGET.n_g, 1.0) == 2.0
    assert time_cost(2, TARGET.n_g, 1.0) == 0.0
    assert time_cost(5, TARGET.n_g, 0.5) == 1.5


def test_affordance_cost_counts_positions_in_avoid_areas():
    assert affordance_cost(np.array([True, False, True]), 10.0) == 20.0


def test_final_cost_weighting():
    p = CostParams()
    assert final_cost(100.0, 2.0, 20.0, p) == pytest.approx(1.0 + 2.0 + 20.0)
    p2 = CostParams(w_d=2.0, w_t=0.5, w_aff=0.1)
    assert final_cost(100.0, 2.0, 20.0, p2) == pytest.approx(2.0 + 1.0 + 2.0)


def test_step_costs_sum_to_final_cost():
    p = CostParams()
    in_avoid = np.array([False, True, False, True])
    steps = np.arange(1, len(REAL) + 1)
    per_step = step_cost(steps, REAL, in_avoid, TARGET, 1.0, p).sum()
    whole = final_cost(distance_cost(REAL, TARGET), time_cost(len(REAL), TARGET.n_g, 1.0),
                       affordance_cost(in_avoid, p.C_0), p)
    assert per_step == pytest.approx(whole)


@pytest.mark.parametrize("name", ["scene1", "scene2", "scene3"])
def test_target_path_avoids_areas_and_obstacles_at_walking_pace(scenes, name):
    scene = scenes[name]
    layout = scene.layout
    guiding = GuidingMap(layout)
    path = guiding.target_path(np.array(scene.task.human_start), 1.2)
    pts = path.points
    assert np.allclose(pts[0], scene.task.human_start)
    assert np.allclose(pts[-1], scene.destination.view_point)
    steps = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    # Equal arc length per step; a chord across a corner of the polyline is a little shorter.
    assert np.all(steps <= 1.2 + 1e-9) and np.all(steps[:-1] > 1.0)
    # The smoothed polyline the points lie on, densely sampled, stays clear of obstacles and
    # avoid areas.
    corners = guiding.human_field.path_from(pts[0], pts[-1], layout.free_human & ~layout.avoid)
    dense = np.concatenate([a + np.linspace(0, 1, 20)[:, None] * (b - a)
                            for a, b in itertools.pairwise(corners)] + [pts])
    assert layout.lookup(layout.free_human, dense).all()
    assert not layout.lookup(layout.avoid, dense).any()
    # ... while the straight line from the start does cross an avoid area (the point of it).
    line = np.linspace(pts[0], pts[-1], 200)
    assert layout.lookup(layout.avoid, line).any()


def test_guide_cost_of_a_walk_is_the_sum_of_its_steps(scene1):
    """The trial's realised cost (eq. 1-10 on the real walk) equals the sum of per-step
    rewards the environment hands out, and a walk through the wet floor pays C_0 per step."""
    from guide_sim.config.trial_config import DEFAULT_CONFIG
    from guide_sim.summary.guide_cost import GuideCost

    gc = GuideCost(scene1, DEFAULT_CONFIG)
    straight = np.linspace(scene1.task.human_start, scene1.destination.view_point, 12)[1:]
    terms = gc.terms(straight)
    assert sum(gc.step(i + 1, xy) for i, xy in enumerate(straight)) == pytest.approx(terms.final)
    inside = int(scene1.in_avoid(straight).sum())
    assert inside > 0 and terms.affordance == pytest.approx(DEFAULT_CONFIG.cost.C_0 * inside)
    detour = gc.target.points[1:]
    assert gc.terms(detour).affordance == 0.0 and gc.terms(detour).final < terms.final

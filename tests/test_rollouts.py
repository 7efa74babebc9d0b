"""The compiled simulations equal their numpy reference (prediction model, robot, cost)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from planner import rollouts
from planner.mcts_guide import GuideSearchModel, MCTSPlanner
from planner.prediction import PredictionParams


def _model(planner, visitor_xy, robot_xy):
    h = np.array([visitor_xy - [0.6, 0.0], visitor_xy - [0.3, 0.0], visitor_xy])
    cells = tuple(int(c) for c in planner.predictor.snap(planner.layout.to_cell(h)))
    return GuideSearchModel(planner, cells, np.asarray(robot_xy, float),
                            planner.guiding.target_path(visitor_xy, planner.spacing))


@pytest.mark.parametrize("scene_name", ["scene1", "scene2", "scene3"])
def test_compiled_simulations_equal_the_numpy_reference(scenes, scene_name):
    scene = scenes[scene_name]
    planner = MCTSPlanner(scene.layout, arrival_radius=scene.task.arrival_radius)
    start = np.asarray(scene.task.human_start, float)
    model = _model(planner, start, scene.task.robot_start)
    rng = np.random.default_rng(3)
    B, D = 64, planner.params.max_depth
    lengths = rng.integers(0, 5, B)
    paths = np.full((B, D), -1)
    for b in range(B):
        paths[b, :lengths[b]] = rng.integers(model.n_actions, size=lengths[b])
    behaviors, uniforms = model.draws(B, D, np.random.default_rng(4))
    cost = np.zeros(B)
    dummy = np.full((1, 1, 2), np.nan)
    rollouts.simulate(paths, lengths, behaviors, uniforms, model.cells, model.robot_xy,
                      model.target.points, *planner.rollout_model.arrays(), cost, False, dummy,
                      dummy)
    ref = model.simulate_reference(paths, lengths, behaviors.copy(), uniforms)
    np.testing.assert_allclose(cost, ref, rtol=0, atol=1e-9)
    assert np.unique(np.round(cost, 6)).size > B // 2, "simulations differ from each other"


@pytest.mark.parametrize("lambda_", [1.0, 0.4])
def test_compiled_mixture_equals_the_prediction_model(scene1, lambda_):
    """The per-step distribution, including the anisotropic social force (lambda < 1)."""
    planner = MCTSPlanner(scene1.layout, prediction=replace(PredictionParams(), lambda_=lambda_))
    pr, rm = planner.predictor, planner.rollout_model
    rng = np.random.default_rng(0)
    free = np.flatnonzero(scene1.layout.free_human.reshape(-1))
    out = np.empty(pr.actions.n)
    kind = np.empty(pr.actions.n, np.int64)
    pg, fan_w = np.empty(rm.V.shape[0]), np.empty(pr.actions.n)
    for _ in range(200):
        cur, past, prev = (int(c) for c in rng.choice(free, 3))
        robot = planner.centers[cur] + rng.uniform(-3, 3, 2)
        b = int(rng.integers(len(planner.behaviors)))
        _, _, mix = pr.next_action_mixture(np.array([cur]), np.array([past]), np.array([prev]),
                                           robot[None], planner.xi[b:b + 1],
                                           planner.radius[b:b + 1])
        f_iso = rollouts.isotropic_sum(rm.arc, planner.radius[b], rm.scalars)
        rollouts.mixture(cur, past, prev, robot[0], robot[1], planner.xi[b], planner.radius[b],
                         f_iso, rm.centers, rm.V, rm.reachable, rm.E, rm.adv, rm.dirs,
                         rm.offsets, rm.moving, rm.blocked, rm.arc, rm.destination_xy, rm.scalars,
                         kind, pg, fan_w, out)
        np.testing.assert_allclose(out, mix[0], rtol=0, atol=1e-12)
        assert out.sum() == pytest.approx(1.0)


def test_traced_simulation_stops_at_arrival(scene1):
    planner = MCTSPlanner(scene1.layout)
    near = np.asarray(scene1.destination.view_point, float) - [1.5, 0.0]
    model = _model(planner, near, near + [0.0, 2.0])
    cost, robot, visitor = model.simulate(np.full((8, 20), -1), np.zeros(8, np.int64), 20,
                                          np.random.default_rng(0), trace=True)
    steps = (~np.isnan(visitor[:, :, 0])).sum(axis=1)
    assert (steps < 20).sum() >= 6, "most simulations arrive from 1.5 m"
    for b in np.flatnonzero(steps < 20):
        k = steps[b]
        last = visitor[b, k - 1]
        assert np.linalg.norm(last - scene1.destination.view_point) <= planner.arrival_radius
        assert np.isnan(visitor[b, k:]).all() and np.isnan(robot[b, k:]).all()
    assert np.all(cost > 0)


def test_a_layouts_cache_is_forgotten_once_even_when_a_build_nests_another() -> None:
    """A build that memoises another entry of the same layout registers one finalizer; the
    layout's collection forgets both entries, and a forget that finds them gone is quiet
    (at exit it printed a KeyError)."""
    import gc

    from planner import per_layout as pl

    class _Layout:
        pass

    def fill(lay: _Layout) -> int:
        return pl.per_layout(lay, "outer", lambda: pl.per_layout(lay, "inner", lambda: 1))

    layout = _Layout()
    assert fill(layout) == 1 and sum(k[0] == id(layout) for k in pl._CACHE) == 2
    lid = id(layout)
    del layout
    gc.collect()
    assert not any(k[0] == lid for k in pl._CACHE) and lid not in pl._WATCHED
    pl._forget(lid)  # again: nothing left, no error

"""The searching guides' base paths (guide_sim/trial/execution.py): round people by the
separation monitor's protective distance, out of an obstacle's margin from the nearest free
cell, unchanged where the plain path keeps clear; and the guide that stood 77 s pinched
between its visitor and an obstacle's corner now arrives."""

from __future__ import annotations

import math

import numpy as np
import pytest

from guide_sim.common.planar import segment_distance
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.scene import load_scene
from guide_sim.trial.execution import ExecutionContext, passes_clear, round_people
from guide_sim.trial.loop import run_trial

KEEP = 1.0


@pytest.fixture(scope="module")
def context() -> ExecutionContext:
    return ExecutionContext(load_scene("scene1"), DEFAULT_CONFIG)


def _nearest(start: np.ndarray, path: np.ndarray, person: np.ndarray) -> float:
    pts = np.vstack([start[None], path])
    return min(segment_distance(float(person[0]), float(person[1]), *a, *b)
               for a, b in zip(pts[:-1].tolist(), pts[1:].tolist(), strict=True))


def _open_spot(context: ExecutionContext) -> np.ndarray:
    """A point of scene1 with at least 2 m free all round (the test's straight drives)."""
    L = context.layout
    centers = L.flat_centers()
    open_ = L.clearance.reshape(-1) > 2.5
    return centers[np.flatnonzero(open_)[0]].copy()


def test_passes_clear_judges_by_the_nearest_approach() -> None:
    start, path = np.zeros(2), np.array([[4.0, 0.0]])
    assert not passes_clear(start, path, np.array([[2.0, 0.5]]), KEEP)  # 0.5 m from the way
    assert passes_clear(start, path, np.array([[2.0, 1.5]]), KEEP)
    # nearer than KEEP now, and the way leads away: no nearer than it is
    assert passes_clear(start, path, np.array([[-0.6, 0.0]]), KEEP)
    assert not passes_clear(start, np.array([[-0.5, 0.0]]), np.array([[-0.6, 0.0]]), KEEP)


def test_a_path_past_a_person_goes_round_them(context) -> None:
    start = _open_spot(context)
    target = start + [2.0, 0.0]
    person = start + [1.0, 0.2]
    plain = context.base_waypoints(start, target)
    assert _nearest(start, plain, person) < 0.3  # straight past the person
    around = context.base_waypoints(start, target, person[None], KEEP)
    assert np.allclose(around[-1], target)
    # round the person, at the protective distance less a grid cell's half-diagonal
    assert _nearest(start, around, person) > KEEP - context.layout.cell
    assert len(around) > 1


def test_a_clear_path_is_left_as_it_is(context) -> None:
    start = _open_spot(context)
    target = start + [2.0, 0.0]
    far = (start + [1.0, 3.0])[None]
    np.testing.assert_array_equal(context.base_waypoints(start, target, far, KEEP),
                                  context.base_waypoints(start, target))


def test_no_way_round_keeps_the_plain_path(context) -> None:
    start = _open_spot(context)
    target = start + [2.0, 0.0]
    at_target = (target + [0.3, 0.0])[None]  # the target itself inside the person's disc
    assert round_people(context.guiding, start, target, at_target, KEEP) is None
    np.testing.assert_array_equal(context.base_waypoints(start, target, at_target, KEEP),
                                  context.base_waypoints(start, target))


def test_a_base_in_an_obstacles_margin_sets_out_from_the_nearest_free_cell() -> None:
    """Where the base stands outside the free cells the plain path is the straight line into
    the margin; round the people it sets out from a free cell within reach."""
    ctx = ExecutionContext(load_scene("generated:15"), DEFAULT_CONFIG)
    L = ctx.layout
    robot, visitor, target = np.array([7.84, 3.83]), np.array([7.74, 3.0]), np.array([10.55, 3.83])
    assert not L.lookup(L.free_robot, robot)
    np.testing.assert_array_equal(ctx.base_waypoints(robot, target), target[None])
    path = ctx.base_waypoints(robot, target, visitor[None], KEEP)
    assert len(path) > 1 and np.allclose(path[-1], target)
    assert bool(L.lookup(L.free_robot, path[0]))
    assert np.linalg.norm(path[0] - robot) <= 0.6 + L.cell
    assert _nearest(robot, path, visitor) >= math.hypot(*(robot - visitor)) - L.cell


@pytest.mark.physics
def test_the_guide_pinched_between_its_follower_and_a_corner_arrives() -> None:
    """generated:15, mcts-adaptive, the follower, seed 2: before the people-aware path the
    robot stood 77.7 s at an obstacle's corner 0.83 m from its visitor (every target past
    the visitor; the wall guard and the monitor together allowed no motion towards it)."""
    s = run_trial(load_scene("generated:15"), "mcts-adaptive", 2, visitor="sfm").summary
    assert s.longest_standstill_s < 20.0
    assert s.success
    assert s.collisions["robot_into_visitor"] == 0


def test_a_base_ringed_by_people_keeps_the_plain_path(context) -> None:
    """No passable cell within reach of the start (people all round it): no way round, the
    plain path stands (the monitor still keeps the base off them)."""
    start = _open_spot(context)
    target = start + [2.0, 0.0]
    angles = np.linspace(0.0, 2.0 * np.pi, 8, endpoint=False)
    ring = start + 0.7 * np.stack([np.cos(angles), np.sin(angles)], axis=1)
    assert context.guiding.robot_path_within(
        start, target, context.layout.free_robot & (context.layout.clearance < 0)) is None
    assert round_people(context.guiding, start, target, ring, KEEP) is None
    np.testing.assert_array_equal(context.base_waypoints(start, target, ring, KEEP),
                                  context.base_waypoints(start, target))

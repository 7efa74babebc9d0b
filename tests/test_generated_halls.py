"""Generated halls (guide_sim.scene.generator) and the robot-obstacle contacts found on them:
the base guard brakes for every wall and obstacle within reach, not only the nearest, and
keeps off the board panels; the visitor's body yields to the robot instead of shoving it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from guide_sim.scene.generator import generate_hall, generated_scene
from guide_sim.sim.base_guard import BaseGuard
from guide_sim.sim.visitor_tracking import yield_to
from guide_sim.trial.loop import run_trial

SEEDS = range(20)


def _extent(o) -> tuple[float, float]:
    sx, sy = o.footprint.size
    return min(sx, sy), max(sx, sy)


def test_the_same_seed_gives_the_same_hall_and_another_seed_another():
    assert generate_hall(3) == generate_hall(3)
    assert len({generate_hall(s) for s in SEEDS}) == len(SEEDS)


@pytest.mark.parametrize("seed", SEEDS)
def test_a_generated_hall_is_valid_with_thin_partitions_and_a_long_wall_at_arm_height(seed):
    scene = generated_scene(seed)  # loaded and placement-checked like any scene file
    boxes = [_extent(o) + (o.height,) for o in scene.obstacles if hasattr(o.footprint, "size")]
    thin = [b for b in boxes if b[0] <= 0.4 and 2.0 <= b[1] <= 3.6]
    assert thin  # the row of partitions across the hall (and maybe a passage pair)
    assert any(b[1] >= 5.0 and 1.0 <= b[2] <= 1.5 for b in boxes)  # the long low wall
    start = np.array(scene.task.human_start)
    assert math.dist(start, scene.destination.view_point) >= 6.0


def test_the_guard_brakes_for_the_wall_ahead_while_a_partition_is_nearer(scenes):
    """Running along a thin partition at full speed, the wall across the end of the passage is
    farther than the partition: a guard that looks at the nearest one only lets the base run
    on until it can no longer stop (the contacts found on generated halls)."""
    scene = scenes["scene1"]  # the partition at x 11.85-12.15, y 8.4-10.8
    guard = BaseGuard(scene, base_radius=0.30, lag=0.16)
    xy = np.array([12.6, 10.5])  # 0.45 m beside it, the north wall 1.5 m ahead
    near = scene.surroundings_xy(float(xy[0]), float(xy[1]), 2.0)
    ahead = [d for d, _, ny in near if ny < -0.99]
    nearest = min(d for d, *_ in near)
    assert ahead and nearest == pytest.approx(0.45) and nearest < ahead[0]
    v = np.array([0.0, 1.5])
    limited = guard.filter(xy, v, v)
    gap = ahead[0] - 1.5 * guard.lag - guard.radius
    assert limited[1] == pytest.approx(math.sqrt(2.0 * guard.braking * gap), abs=1e-9)
    assert limited[1] < 1.5
    assert limited[0] == 0.0
    away = np.array([0.0, -1.5])  # along the partition, away from the wall: untouched
    assert np.array_equal(guard.filter(xy, away, away), away)


def test_a_base_already_too_fast_towards_a_wall_brakes_along_its_normal(scenes):
    """With the servos' force bounded per axis, a command that also turned along the wall
    would spend most of it on the turn and brake at a fraction of the rate."""
    guard = BaseGuard(scenes["scene1"], base_radius=0.30, lag=0.16)
    xy = np.array([0.45, 6.0])  # 0.45 m from the west wall
    v_now = np.array([-0.8, -0.3])  # towards it faster than it may be this near
    v = guard.filter(xy, np.array([-0.2, -1.2]), v_now)  # still towards it, and turning
    assert v[1] == pytest.approx(-0.3)  # the speed along the wall is the current one
    assert v[0] > 0.0
    calm = guard.filter(xy, np.array([-0.8, -1.2]), np.array([0.0, -0.3]))
    assert calm[1] == pytest.approx(-1.2)  # not too fast yet: the turn is kept
    assert -calm[0] == pytest.approx(math.sqrt(2.0 * guard.braking * (0.45 - guard.radius)))


def test_the_guard_keeps_the_body_off_a_board_panel(scenes):
    scene = scenes["scene1"]
    guard = BaseGuard(scene, base_radius=0.30, lag=0.16)
    c = scene.board("C")  # on the east wall, its panel 0.13-0.17 m out of it
    xy = np.array([scene.hall_size[0] - 0.45, c.position[1]])
    into = np.array([1.0, 0.0])
    assert guard.filter(xy, into, np.zeros(2))[0] < 0.0  # inside the margin of the panel
    beside = np.array([scene.hall_size[0] - 0.45, c.position[1] + 2.0])  # only the wall
    assert guard.filter(beside, into, np.zeros(2))[0] > 0.0


def test_the_visitor_body_yields_to_the_robot_and_walks_round_it():
    reach, lag, braking = 0.64, 0.12, 2.0
    # walking at the robot 0.7 m away at 1.2 m/s: slowed to what stops it in time
    vx, vy = yield_to(0.7, 0.0, -1.2, 0.3, -1.2, 0.0, 0.0, 0.0, reach, lag, braking)
    gap = 0.7 - reach - 1.2 * lag
    assert -vx == pytest.approx(math.sqrt(2 * braking * gap) if gap > 0 else 0.0)
    assert vy == 0.3  # the speed along the robot is kept
    assert yield_to(0.7, 0.0, 1.2, 0.0, 1.2, 0.0, 0.0, 0.0, reach, lag, braking) == (1.2, 0.0)
    assert yield_to(3.0, 0.0, -1.2, 0.0, -1.2, 0.0, 0.0, 0.0, reach, lag, braking) == (-1.2, 0.0)


@pytest.mark.parametrize(("hall", "planner", "visitor", "seed"), [
    (5, "mcts-leading", "sfm", 0),  # the base ran along a partition into the long wall ahead
    (3, "mcts", "model", 1),  # the same at the end of a passage
    (3, "apf", "model", 0),  # the visitor's body shoved the robot into a partition
    (19, "mcts-leading", "model", 1),  # a turn at a corner took the servos' force from braking
])
@pytest.mark.physics
def test_trials_that_touched_a_generated_hall_touch_nothing(hall, planner, visitor, seed):
    if visitor == "sfm":
        pytest.importorskip("navground")
    s = run_trial(generated_scene(hall), planner, seed, visitor=visitor).summary
    assert s.valid, s.invalid_reason
    assert s.collisions["robot_obstacle"] == 0, s.collisions


@pytest.mark.hostile
@pytest.mark.parametrize("seed", [-1, 2**32, 2.5, True, "7"])
def test_a_seed_that_is_no_seed_is_refused_naming_it(seed):
    """Both generators refuse a seed numpy would (or would silently round) with one line
    naming the seed and what a seed is."""
    from guide_sim.common.errors import GuideSimError
    from guide_sim.scene.halls import generate

    for make, prefix in ((generate_hall, "generate_hall"), (generate, "generated")):
        with pytest.raises(GuideSimError) as e:
            make(seed)
        assert str(e.value).startswith(f"{prefix}:{seed!r}:"), e.value
        assert "whole number 0 to 4294967295" in str(e.value)

"""Generated halls (guide_sim.scene.generator) and the robot-obstacle contacts found on them:
the base guard brakes for every wall and obstacle within reach, not only the nearest, and
keeps off the board panels; the visitor's body yields to the robot instead of shoving it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from guide_sim.scene.generator import generate_hall, generated_scene
from guide_sim.sim.plants.base_guard import BaseGuard, project_onto_limits
from guide_sim.sim.plants.base_limits import base_limits
from guide_sim.sim.plants.visitor_tracking import yield_to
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


def test_the_nearest_command_that_keeps_every_limit_is_an_exact_projection():
    # rows: unit direction away from the surface, allowed approach speed
    corner = np.array([[1.0, 0.0, 0.2], [0.0, 1.0, 0.1]])  # two walls at a right angle
    assert project_onto_limits(-1.0, -1.0, corner) == pytest.approx((-0.2, -0.1), abs=1e-12)
    # one edge:
    assert project_onto_limits(-1.0, 0.5, corner) == pytest.approx((-0.2, 0.5), abs=1e-12)
    c = math.sqrt(0.5)
    wedge = np.array([[1.0, 0.0, 0.0], [-c, c, 0.0]])  # a 45-degree wedge at the origin
    x, y = project_onto_limits(0.3, -1.0, wedge)
    assert (x, y) == pytest.approx((0.0, 0.0), abs=1e-12)  # its tip
    x, y = project_onto_limits(-1.0, 1.0, wedge)
    assert (x, y) == pytest.approx((0.0, 1.0), abs=1e-12)
    boxed = np.array([[1.0, 0.0, -0.1], [-1.0, 0.0, -0.1]])  # back away from both at once
    assert project_onto_limits(0.4, 0.3, boxed) == (0.4, 0.3)  # no command does: left as it was


def _limits(guard, xy, v_now):
    out = []
    for d, nx, ny in guard.scene.surroundings_xy(*xy, 3.0, boards=True):
        gap = d - max(-(v_now[0] * nx + v_now[1] * ny), 0.0) * guard.lag - guard.radius
        out.append(((nx, ny), math.sqrt(2.0 * guard.braking * gap) if gap >= 0.0
                    else guard.retreat_gain * gap))
    return out


def test_braking_for_one_wall_keeps_the_limit_of_the_other_in_a_corner(scenes):
    """Braking for the west wall along its normal keeps the current speed along it: towards
    the south wall, faster than the south wall's own limit (applied first, being farther)."""
    guard = BaseGuard(scenes["scene1"], base_radius=0.30, lag=0.16)
    xy, v_now = (0.40, 1.0), (-0.3, -1.3)
    limits = _limits(guard, xy, v_now)
    assert len(limits) == 2 and all(allowed < 1.3 for _, allowed in limits)
    vx, vy = guard.filter_xy(*xy, *v_now, *v_now)
    for (nx, ny), allowed in limits:
        assert -(vx * nx + vy * ny) <= allowed + 1e-9


def _closed_loop(scene, xy, v_now, command, seconds=1.0, dt=0.02, substeps=10):
    """The nearest the base centre comes to a wall or an obstacle [m] when the guard filters
    a steady command every control period and the servos follow it with their force bounded
    per axis (the kinematic plant's servo model, the shipped robot's limits)."""
    lim = base_limits()
    guard = BaseGuard(scene, 0.30, lim.lag)
    (x, y), v, low, h = xy, list(v_now), math.inf, dt / substeps
    for _ in range(round(seconds / dt)):
        c = guard.filter_xy(x, y, *command, *v)
        for _ in range(substeps):
            for i in range(2):
                v[i] += min(max(lim.kv * (c[i] - v[i]), -lim.max_force), lim.max_force) \
                    / lim.mass * h
            x, y = x + v[0] * h, y + v[1] * h
            low = min([low] + [d for d, _, _ in scene.surroundings_xy(x, y, 1.0)])
    return low


@pytest.mark.parametrize("xy, v", [((0.40, 1.0), (-0.3, -1.3)), ((0.5, 1.3), (-0.5, -1.5))])
def test_a_base_running_into_a_corner_stops_off_both_walls(scenes, xy, v):
    assert _closed_loop(scenes["scene1"], xy, v, v) > 0.30  # the base's radius


def test_a_base_turning_along_a_disc_while_too_fast_towards_it_stays_off_it(scenes):
    """Approaching scene1's disc (0.4 m, at (3.5, 2.5)) at 0.9 m/s from the south-west while
    the command turns along it at 1.5 m/s: both axes' servos clip, and unless the guard keeps
    the current speed along it their force turns towards the disc."""
    u = math.sqrt(0.5)
    xy = (3.5 - 1.05 * u, 2.5 - 1.05 * u)
    assert _closed_loop(scenes["scene1"], xy, (0.9 * u, 0.9 * u), (-1.5 * u, 1.5 * u)) > 0.30


def test_a_base_resting_a_hair_inside_the_margin_may_still_move_along_the_wall(scenes):
    """Standing still, the base has nothing to brake: the speed along the wall is the
    command's, not the current zero (scene2, seed 0, 8 bystanders stood here 27 s)."""
    guard = BaseGuard(scenes["scene1"], base_radius=0.30, lag=0.16)
    vx, vy = guard.filter_xy(guard.radius - 1e-4, 6.0, -0.74, 0.91, 0.0, 0.0)
    assert vy == 0.91 and vx > 0.0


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

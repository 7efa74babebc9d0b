"""The arm's protective stop (guide_sim.sim.plants.arm_hold): an arm that would swing into a
person holds where it is, and goes on once its way is clear."""

from __future__ import annotations

import numpy as np
import pytest

from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.scene import load_scene
from guide_sim.sim.arm.point_at import PointAt
from guide_sim.sim.motion import MinimumJerk
from guide_sim.sim.plants.arm_hold import swings_into
from guide_sim.trial.loop import run_trial

FAR = np.array([30.0, 30.0])


def test_a_held_profile_keeps_its_command_and_resumes_where_it_stopped() -> None:
    m = MinimumJerk(np.zeros(2))
    m.move(np.array([1.0, -1.0]), 0.0, 1.0)
    before = m.command(0.4)
    held = m.hold(0.4, 0.2)
    assert np.array_equal(held, before)
    assert np.allclose(m.command(0.6), before)  # the clock stopped for 0.2 s
    assert np.allclose(m.command(0.8), _unheld(0.6))
    assert m.end == pytest.approx(1.2)
    assert not m.arrived(1.1) and m.arrived(1.2)
    assert np.allclose(m.command(1.2), [1.0, -1.0])


def _unheld(t: float) -> np.ndarray:
    """The unheld movement of the test above at ``t``."""
    m = MinimumJerk(np.zeros(2))
    m.move(np.array([1.0, -1.0]), 0.0, 1.0)
    return m.command(t)


def test_holding_a_finished_profile_changes_nothing() -> None:
    m = MinimumJerk(np.zeros(1))
    m.move(np.ones(1), 0.0, 0.5)
    assert np.array_equal(m.hold(1.0, 0.2), np.ones(1))
    assert m.arrived(1.0) and m.end == pytest.approx(0.5)


def _way(now: np.ndarray, shift: np.ndarray, n: int = 4) -> tuple[np.ndarray, np.ndarray]:
    """An arm polyline moving from ``now`` by ``shift`` in ``n`` equal steps of 0.1 s: its
    poses (n, 3, 2) and their times (n,)."""
    f = np.arange(1, n + 1) / n
    return now[None] + f[:, None, None] * shift, 0.1 * np.arange(1, n + 1)


NOW = np.array([[0.0, 0.0], [0.3, 0.0], [0.6, 0.0]])


def test_an_arm_swings_into_a_person_only_coming_nearer_inside_the_separation() -> None:
    standing = np.array([[0.6, 0.8, 0.0, 0.0]])
    towards, t = _way(NOW, np.array([0.0, 0.2]))
    away, _ = _way(NOW, np.array([0.0, -0.2]))
    assert swings_into(NOW, towards, t, standing, 0.7, 0.0)      # 0.8 -> 0.6 m, inside 0.7
    assert not swings_into(NOW, away, t, standing, 0.7, 0.0)     # moving away
    assert not swings_into(NOW, towards, t, standing, 0.5, 0.0)  # nearer, but still outside
    assert not swings_into(NOW, towards, t, standing, 0.7, 0.25)  # within the tolerance
    assert not swings_into(NOW, towards, t, np.zeros((0, 4)), 0.7, 0.0)


def test_an_arm_that_dips_towards_a_person_on_its_way_off_them_holds() -> None:
    """The closest approach over the whole way counts, not where it ends."""
    dip = np.array([NOW + [0.0, 0.15], NOW + [0.0, 0.1], NOW, NOW - [0.0, 0.3]])
    t = 0.1 * np.arange(1, 5)
    assert swings_into(NOW, dip, t, np.array([[0.6, 0.8, 0.0, 0.0]]), 0.7, 0.0)


def test_an_arm_comes_away_from_a_person_walking_into_it() -> None:
    """A person walking at the arm from above at 1 m/s reaches the held arm; the arm coming
    away (down, 0.4 m in 0.4 s) keeps farther from them, so it moves."""
    walking_in = np.array([[0.6, 0.8, 0.0, -1.5]])
    down, t = _way(NOW, np.array([0.0, -0.4]))
    assert not swings_into(NOW, down, t, walking_in, 0.7, 0.0)
    up, _ = _way(NOW, np.array([0.0, 0.2]))
    assert swings_into(NOW, up, t, walking_in, 0.7, 0.0)


def _lowering(person_at, leaves_after: int | None = None):
    """Point the right arm up to the robot's right (its joint-space way down swings out in
    front of the robot), then lower it with a person standing at ``person_at`` (walking off
    after ``leaves_after`` control periods); the plant and the arm's polylines."""
    from guide_sim.sim.plants.mujoco_plant import MujocoPlant

    plant = MujocoPlant(load_scene("scene1"), bystanders=1)
    x, y, yaw = plant.robot_pose()
    plant.gesture("right", PointAt(np.array([x + 2.5 * np.cos(yaw - 1.6),
                                             y + 2.5 * np.sin(yaw - 1.6), 1.8])))
    for _ in range(60):
        plant.place_bystanders(FAR[None], np.zeros((1, 2)))
        plant.advance()
    plant.rest_arms()
    lines = []
    for k in range(80):
        here = FAR if leaves_after is not None and k >= leaves_after else person_at
        plant.place_bystanders(np.asarray(here, float)[None], np.zeros((1, 2)))
        plant.advance()
        arm = next(a for a in plant.posed_bodies().arms if a.side == "right")
        lines.append(np.array([arm.shoulder_xyz[:2], arm.elbow_xyz[:2], arm.fingertip_xyz[:2]]))
    return plant, lines


def _gap(line: np.ndarray, person: np.ndarray) -> float:
    from guide_sim.sim.plants.arm_hold import _nearest

    return float(_nearest(line, float(person[0]), float(person[1])))


@pytest.mark.physics
def test_an_arm_coming_down_holds_before_it_swings_into_a_person() -> None:
    """The unheld way down passes 0.6 m from a person standing in front of the robot's right
    (inside the arm's separation, 0.71 m); held, the arm stays outside it, and comes down to
    rest once the person has walked off."""
    person = np.array([3.4, 4.2])
    free, free_lines = _lowering(FAR)
    assert min(_gap(line, person) for line in free_lines) < free.separation.gap_arm - 0.05
    plant, lines = _lowering(person, leaves_after=40)
    assert min(_gap(line, person) for line in lines[:40]) >= plant.separation.gap_arm - 0.02
    assert plant._arm_hold.holds >= 30
    assert plant.arm_arrived("right")
    assert np.allclose(lines[-1], free_lines[-1], atol=0.01)


@pytest.mark.physics
def test_a_hand_coming_down_from_a_pointing_does_not_touch_a_group_member() -> None:
    """The closed loop in which a hand lowered from a pointing touched a member walking by
    (scene2, five visitors, seed 28: one robot-into-member onset before the arm's protective
    stop)."""
    config = DEFAULT_CONFIG.with_overrides({"group.size": 5})
    result = run_trial(load_scene("scene2"), "mcts-adaptive", 28, config=config)
    assert result.summary.collisions["robot_into_member"] == 0


@pytest.mark.physics
def test_an_arm_comes_down_before_a_visitor_crossing_its_way_walks_into_it() -> None:
    """The closed loop in which an arm held up after a pointing stopped (scene1, mcts, the
    model visitor, seed 45) was walked into by the visitor crossing the robot's front: with
    the arm's whole way down weighed against holding it, it comes down instead."""
    result = run_trial(load_scene("scene1"), "mcts", 45, visitor="model")
    assert result.summary.collisions["robot_human"] == 0


@pytest.mark.physics
def test_a_pointing_arm_carried_across_a_passer_by_comes_down() -> None:
    """The closed loop in which the turning base carried a pointing arm, whose aim was clear,
    through the visitor's way (scene2, mcts-adaptive, the model visitor, seed 7: eight
    contacts): the arm as posed counts in the executor's check, so it comes down."""
    result = run_trial(load_scene("scene2"), "mcts-adaptive", 7, visitor="model")
    assert result.summary.collisions["robot_human"] == 0


@pytest.mark.physics
def test_the_base_stops_turning_a_raised_arm_into_a_follower() -> None:
    """The closed loop in which the base, turning to a new heading while the arm came down
    from a pointing, carried the arm into the follower walking up (scene2, mcts-beckoning,
    the follower, seed 42: 15 contacts, 6 counted against the robot): the turn waits while
    it would, and the arm comes down."""
    pytest.importorskip("navground")
    result = run_trial(load_scene("scene2"), "mcts-beckoning", 42, visitor="sfm")
    assert result.summary.collisions["robot_human"] == 0

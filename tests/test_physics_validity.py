"""Physics trials that go wrong say so, and the robot keeps off walls, obstacles and boards.

An unstable simulation (a MuJoCo warning, a reset, a non-finite state) stops the trial, which
is recorded invalid with the reason, never as a success; MuJoCo writes no log file into the
current directory. The robot's base guard and the arm's room keep robot-obstacle contacts at
zero.
"""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pytest

from guide_sim.scene.room import Room
from guide_sim.sim.plants.base_guard import BaseGuard
from guide_sim.sim.plants.mujoco_plant import MujocoPlant
from guide_sim.sim.plants.stability import PhysicsDivergedError, StabilityMonitor
from guide_sim.trial.loop import TrialHooks, run_trial
from tests.conftest import SCENE_NAMES


def _with_task(scene, **task):
    return dataclasses.replace(scene, task=dataclasses.replace(scene.task, **task))


@pytest.mark.physics
def test_huge_heading_is_an_invalid_trial_not_a_success(scene1, tmp_path, monkeypatch):
    """A heading of 1e10 rad (refused by the loader, possible from Python) makes MuJoCo reset
    the state; before, the trial ran on from the reset and was reported SUCCESS."""
    monkeypatch.chdir(tmp_path)
    r = run_trial(_with_task(scene1, robot_heading=1e10), "apf", 0)
    s = r.summary
    assert not s.valid and not s.success and s.arrival_time is None
    assert "BADQPOS" in s.invalid_reason
    assert s.sim_time < 5.0 and s.duration <= s.sim_time + 1e-9
    assert "INVALID" in s.one_line() and "SUCCESS" not in s.one_line()
    d = json.loads(s.to_json())
    assert d["valid"] is False and "BADQPOS" in d["invalid_reason"]
    assert np.isfinite(r.trajectory.robot_xy).all()
    assert list(tmp_path.iterdir()) == []  # no MUJOCO_LOG.TXT


@pytest.mark.filterwarnings("ignore:invalid value encountered in cast")  # one tick of NaN
@pytest.mark.parametrize("field", ["qpos", "qvel"])
@pytest.mark.physics
def test_injected_nan_stops_the_trial(scene1, tmp_path, monkeypatch, field):
    monkeypatch.chdir(tmp_path)
    plant = MujocoPlant(_with_task(scene1, time_limit=8.0))

    def poison(p: MujocoPlant) -> None:
        if p.sim_time >= 2.0:
            getattr(p.data, field)[0] = np.nan

    r = run_trial(plant.scene, "apf", 0, plant=plant, hooks=TrialHooks(on_tick=poison))
    s = r.summary
    assert not s.valid and not s.success
    assert "physics diverged" in s.invalid_reason and field.upper() in s.invalid_reason
    assert 2.0 <= s.sim_time < 2.1
    assert np.isfinite(r.trajectory.robot_xy).all() and r.trajectory.t[-1] < 2.1
    assert list(tmp_path.iterdir()) == []


def test_monitor_catches_reset_and_nonfinite_state(scene1):
    plant = MujocoPlant(scene1)
    monitor = StabilityMonitor(plant.data)
    plant.data.time = 5.0
    monitor.check(plant.data)
    plant.data.time = 0.0  # what a reset does
    with pytest.raises(PhysicsDivergedError, match="reset"):
        monitor.check(plant.data)
    monitor = StabilityMonitor(plant.data)
    plant.data.qacc[0] = np.inf
    with pytest.raises(PhysicsDivergedError, match="non-finite qacc"):
        monitor.check(plant.data)


@pytest.mark.physics
def test_valid_trial_is_marked_valid(scene1):
    s = run_trial(_with_task(scene1, time_limit=3.0), "apf", 0).summary
    assert s.valid and s.invalid_reason is None
    assert "INVALID" not in s.one_line()


def test_arm_room_counts_the_board_panels(scenes):
    """Board C's panel stands 0.17 m out of the east wall at arm height: 1.05 m from the wall
    is room on the grid but not for a pointing arm (1 m) in front of the panel."""
    scene = scenes["scene1"]
    room = Room(scene)
    c = scene.board("C")
    in_front = np.array([scene.hall_size[0] - 1.05, c.position[1]])
    assert scene.layout.lookup(scene.layout.clearance, in_front) > 1.0
    assert not room.enough(in_front, 1.0)
    beside = np.array([scene.hall_size[0] - 1.05, c.position[1] + 2.0])  # wall, no panel
    assert room.enough(beside, 1.0)
    assert room.enough(np.array([8.0, 6.0]), 1.0)


def test_base_guard_brakes_towards_a_wall_and_keeps_sliding(scene1):
    guard = BaseGuard(scene1, base_radius=0.30, lag=0.16)
    xy = np.array([0.40, 6.0])  # 0.40 m from the west wall
    into, along = np.array([-1.5, 0.0]), np.array([0.0, 1.5])
    v = guard.filter(xy, into + along, np.zeros(2))
    assert v[1] == pytest.approx(1.5)  # the speed along the wall is kept
    assert -v[0] == pytest.approx(math.sqrt(2 * 1.0 * (0.40 - 0.33)), abs=1e-3)
    assert np.array_equal(guard.filter(np.array([8.0, 6.0]), into, np.zeros(2)), into)
    backing = guard.filter(np.array([0.31, 6.0]), np.zeros(2), np.zeros(2))
    assert backing[0] > 0.0  # inside the margin it backs away


@pytest.mark.parametrize("name", SCENE_NAMES)
@pytest.mark.physics
def test_physics_mcts_trials_touch_no_obstacle(scenes, name):
    """Seeds that touched an obstacle or a board before the fix (the pointing hand on the
    destination's panel, the base on a partition after a turn at speed) touch nothing now."""
    seeds = {"scene1": (13, 20), "scene2": (8, 46), "scene3": (1, 13)}[name]
    for seed in seeds:
        s = run_trial(scenes[name], "mcts", seed).summary
        assert s.valid, s.invalid_reason
        assert s.collisions["robot_obstacle"] == 0, (name, seed, s.collisions)

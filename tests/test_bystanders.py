"""Bystanders: their count (scene and configuration, hostile values), a crowd that moves
deterministically, bodies that block sight, a robot that does not drive into them, and the
who-moved-into-whom split of their contacts."""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.perception.bodies import ideal_bodies
from guide_sim.perception.percept import Perceiver
from guide_sim.scene import SCENES_DIR, load_scene
from guide_sim.sim.plants.kinematic_plant import KinematicPlant
from guide_sim.summary.crowd_metrics import crowd_metrics
from guide_sim.summary.results import WALL_CLOCK_FIELDS
from guide_sim.visitors.bystanders import effective_count, start_slots
from tests.hostile import assert_refused, run_cli

pytest.importorskip("navground")

GOOD = (SCENES_DIR / "scene1.toml").read_text()
CLOCKLESS = {name: None for name in WALL_CLOCK_FIELDS}


def crowd_config(n: int, **more: object):
    return DEFAULT_CONFIG.with_overrides({"bystanders.count": n, **more})


def scene_with(tmp_path: Path, table: str) -> Path:
    """scene1 with ``table`` added: a table at the end, a top-level key at the start."""
    p = tmp_path / "crowded.toml"
    p.write_text(GOOD + "\n" + table + "\n" if table.startswith("[") else table + "\n" + GOOD)
    return p


@pytest.mark.parametrize("table, needle", [
    ("[bystanders]\ncount = 33", "bystanders.count"),
    ("[bystanders]\ncount = -1", "bystanders.count"),
    ("[bystanders]\ncount = 2.5", "expected a whole number"),
    ("[bystanders]\ncount = \"4\"", "expected a whole number"),
    ("[bystanders]\ncount = true", "expected a whole number"),
    ("[bystanders]\ncrowd = 4", "unknown key"),
    ("bystanders = 4", "expected a table"),
])
def test_scene_bystander_count_refused(tmp_path, table, needle) -> None:
    path = scene_with(tmp_path, table)
    code, _, err = run_cli(["run", str(path), "--kinematic"])
    assert_refused(code, err, str(path), needle)


@pytest.mark.parametrize("value", ["-2", "33", "2.5", "many", ""])
def test_set_bystander_count_refused(tmp_path, value) -> None:
    out = tmp_path / "s.json"
    code, _, err = run_cli(["run", "scene1", "--kinematic", "--set",
                            f"bystanders.count={value}", "--summary", str(out)])
    assert_refused(code, err, "bystanders.count")
    assert not out.exists()


def test_count_that_does_not_fit_names_scene_and_count(tmp_path) -> None:
    """More bystanders than the hall holds clear of everyone: one line, exit 2, nothing
    written (a run and a study)."""
    out = tmp_path / "s.json"
    code, _, err = run_cli(["run", "scene1", "--kinematic", "--set", "bystanders.count=30",
                            "--set", "bystanders.start_gap=3", "--summary", str(out)])
    assert_refused(code, err, "scene1", "bystanders.count = 30")
    assert not out.exists()
    study = tmp_path / "study"
    code, _, err = run_cli(["experiment", "--scenes", "scene1", "--planners", "apf",
                            "--trials", "1", "--kinematic", "--out", str(study), "--set",
                            "bystanders.count=4,30", "--set", "bystanders.start_gap=3"])
    assert_refused(code, err, "scene1", "bystanders.count = 30")
    assert not study.exists()


def test_scene_count_and_configuration_override(tmp_path) -> None:
    scene = load_scene(scene_with(tmp_path, "[bystanders]\ncount = 3"))
    assert scene.bystanders == 3
    assert effective_count(scene, DEFAULT_CONFIG.bystanders) == 3
    assert effective_count(scene, crowd_config(0).bystanders) == 0
    assert effective_count(scene, crowd_config(5).bystanders) == 5
    assert effective_count(load_scene("scene1"), DEFAULT_CONFIG.bystanders) == 0


def test_start_slots_clear_of_everyone(scene1) -> None:
    params = crowd_config(8).bystanders
    slots = start_slots(scene1, params)
    assert len(slots) >= 8
    others = np.vstack([slots, [scene1.task.robot_start, scene1.task.human_start]])
    d = np.linalg.norm(others[:, None] - others[None], axis=2) + np.eye(len(others)) * 99
    assert d.min() >= params.start_gap - 1e-9
    assert scene1.layout.lookup(scene1.layout.free_human, slots).all()


def _kinematic_trial(seed: int, n: int, **more: object):
    from guide_sim.trial.loop import run_trial

    return run_trial(load_scene("scene1"), "apf", seed, kinematic=True,
                     config=crowd_config(n, **more))


def test_bystanders_move_deterministically() -> None:
    a, b = _kinematic_trial(3, 4), _kinematic_trial(3, 4)
    c = _kinematic_trial(3, 4, **{"bystanders.seed": 1})
    assert a.trajectory.bystanders_xy is not None
    assert a.trajectory.bystanders_xy.shape[1:] == (4, 2)
    assert np.array_equal(a.trajectory.bystanders_xy, b.trajectory.bystanders_xy)
    assert replace(a.summary, **CLOCKLESS) == replace(b.summary, **CLOCKLESS)
    walked = np.linalg.norm(np.diff(a.trajectory.bystanders_xy, axis=0), axis=2).sum(axis=0)
    assert (walked > 1.0).all(), walked  # they walk
    assert not np.array_equal(a.trajectory.bystanders_xy[0], c.trajectory.bystanders_xy[0])
    assert a.summary.bystanders == 4 and a.summary.min_bystander_distance is not None


def test_no_bystanders_leaves_the_summary_without_them() -> None:
    r = _kinematic_trial(0, 0)
    assert r.trajectory.bystanders_xy is None
    s = r.summary
    assert s.bystanders == 0 and s.min_bystander_distance is None
    assert s.bystander_intrusions is None and "robot_bystander" not in s.collisions


def test_bystander_blocks_sight(scene1) -> None:
    perceiver = Perceiver(scene1, DEFAULT_CONFIG.perception, 1.6, 0)
    visitor, robot = np.array([3.0, 3.0]), np.array([6.0, 3.0])
    clear = ideal_bodies(0.0, robot, visitor)
    between = ideal_bodies(0.0, robot, visitor, bystanders_xy=np.array([[4.5, 3.1]]))
    aside = ideal_bodies(0.0, robot, visitor, bystanders_xy=np.array([[4.5, 3.6]]))
    assert scene1.layout.line_of_sight(visitor, robot)
    assert perceiver.perceive(clear, heading=None).robot_seen
    assert not perceiver.perceive(between, heading=None).robot_seen
    assert not perceiver.perceive(between, heading=None).line_of_sight
    assert perceiver.perceive(aside, heading=None).robot_seen


def _drive_past(plant, bystander: np.ndarray, goal: np.ndarray, seconds: float) -> np.ndarray:
    """Drive the robot at a bystander standing on its straight path; (n,) the centre
    distances at every control period."""
    gaps = []
    for _ in range(round(seconds / plant.control_dt)):
        plant.drive(goal[None], 1.0)
        plant.place_bystanders(bystander[None], np.zeros((1, 2)))
        plant.advance()
        gaps.append(float(np.linalg.norm(plant.robot_xy() - bystander)))
    return np.array(gaps)


def test_robot_goes_round_a_standing_bystander_kinematic() -> None:
    start, goal, bystander = np.array([2.0, 6.0]), np.array([9.0, 6.0]), np.array([5.0, 6.0])
    plant = KinematicPlant(start, np.array([1.0, 1.0]), base=DEFAULT_CONFIG.base)
    gaps = _drive_past(plant, bystander, goal, 15.0)
    assert gaps.min() >= plant.separation.gap0 - 0.02, gaps.min()
    assert np.linalg.norm(plant.robot_xy() - goal) < 0.1  # and it got past


@pytest.mark.physics
def test_robot_does_not_drive_into_a_standing_bystander_physics(scene1) -> None:
    from guide_sim.sim.plants.mujoco_plant import MujocoPlant

    plant = MujocoPlant(scene1, bystanders=1)
    start = plant.robot_xy()
    bystander = start + np.array([2.5, 0.0])
    goal = start + np.array([5.0, 0.0])
    gaps = _drive_past(plant, bystander, goal, 12.0)
    assert plant.bystander_contacts().tolist() == [0]
    assert plant.collisions()["robot_bystander"] == 0
    assert gaps.min() > 0.6, gaps.min()
    assert np.allclose(plant.bystanders_xy(), bystander[None])


def test_contacts_split_by_who_moved(scene1) -> None:
    """A robot driving into a standing bystander moved into it; a bystander walking into a
    standing robot moved into the robot (kinematic overlaps)."""
    dt, n = 0.02, 100
    t = np.arange(n)
    robot_in = np.c_[2.0 + 0.02 * t, np.full(n, 5.0)]
    still = np.tile([[4.0, 5.0]], (n, 1))
    m = crowd_metrics(scene1, robot_in, still[:, None], dt, DEFAULT_CONFIG.metrics,
                      robot_start=robot_in[0], bystanders_start=still[:1],
                      contact_samples=None)
    assert m.collisions == {"robot_bystander": 1, "robot_into_bystander": 1,
                            "bystander_into_robot": 0}
    assert m.bystander_intrusions == 1
    assert m.min_bystander_distance == pytest.approx(0.02, abs=0.03)
    robot_still = np.tile([[2.0, 5.0]], (n, 1))
    walker = np.c_[4.0 - 0.02 * t, np.full(n, 5.0)]
    m = crowd_metrics(scene1, robot_still, walker[:, None], dt, DEFAULT_CONFIG.metrics,
                      robot_start=robot_still[0], bystanders_start=walker[:1],
                      contact_samples=None)
    assert m.collisions == {"robot_bystander": 1, "robot_into_bystander": 0,
                            "bystander_into_robot": 1}
    assert m.bystander_intrusions == 0


@pytest.mark.physics
def test_bystanders_in_the_recording(tmp_path) -> None:
    """A scene's own [bystanders] count, in physics: their bodies under world/bystanders/,
    posed every tick."""
    from guide_sim.recording.reader import read_recording
    from guide_sim.recording.trial_log import record_trial

    text = GOOD.replace("time_limit = 90.0", "time_limit = 3.0")
    assert text != GOOD
    path = tmp_path / "busy.toml"
    path.write_text(text + "\n[bystanders]\ncount = 2\n")
    rrd = tmp_path / "t.rrd"
    result = record_trial(load_scene(path), "apf", 0, rrd)
    assert result.summary.bystanders == 2
    rec = read_recording(rrd)
    for i in range(2):
        ent = f"world/bystanders/{i}"
        assert ent in rec.entities
        assert rec.rows[ent]["sim_time"] == round(3.0 / 0.02)


def test_the_arm_stays_down_while_a_bystander_is_in_its_way(scene1) -> None:
    """A pointing step with a bystander in the arm's way (on the line from the robot to the
    aim, within the arm's length) keeps the arm at rest; once the bystander has walked off,
    the arm points."""
    from guide_sim.trial.kinds import BehaviorExecutor
    from planner.guide import Command

    config = DEFAULT_CONFIG
    pointing = config.behaviors["pointing"]
    start = np.array(scene1.task.robot_start, float)
    plant = KinematicPlant(start, np.array(scene1.task.human_start), base=config.base)
    executor = BehaviorExecutor(scene1, config)
    cmd = Command(pointing, start.copy(), np.array(scene1.destination.view_point), "board C")
    aim = executor.context.gesture_target(cmd.point_at_xy)[:2]
    towards = (aim - start) / np.linalg.norm(aim - start)
    near = start + 0.8 * towards  # where the stretched arm reaches
    plant.place_bystanders(near[None], np.zeros((1, 2)))
    execution = executor.start(plant, cmd)
    assert execution.arm and plant.gesturing_arm is None
    executor.tick(plant)
    assert plant.gesturing_arm is None
    far = start + np.array([0.0, pointing.clearance + scene1.layout.human_radius + 0.5])
    plant.place_bystanders(far[None], np.zeros((1, 2)))
    executor.tick(plant)
    assert plant.gesturing_arm is not None
    executor.start(plant, cmd)  # no bystander in the way: the gesture starts with the step
    assert plant.gesturing_arm is not None

"""The social-navigation metrics, contacts, the walk's cost and the summary's provenance,
each against a hand computation on a trajectory built for it."""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

import numpy as np
import pytest

from guide_sim.common.provenance import bytes_sha256, file_sha256, source_files, source_hash
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.scene import Scene, load_scene
from guide_sim.sim.plants.kinematic_plant import KinematicPlant
from guide_sim.summary.guide_cost import GuideCost
from guide_sim.summary.metrics import (
    compute_metrics,
    jerk_magnitudes,
    onsets,
    overlap_collisions,
    period_end_positions,
    shortest_path_length,
    time_to_collision,
    trial_collisions,
    walk_cost,
    who_moved,
)
from guide_sim.summary.results import Trajectory
from guide_sim.trial.loop import run_trial

DT = 0.02
EMPTY_HALL = """
name = "empty"
[hall]
size = [12.0, 8.0]
{obstacles}
[[boards]]
name = "A"
position = [11.9, 4.0]
view_point = [11.0, 4.0]
[[boards]]
name = "B"
position = [6.0, 7.9]
view_point = [6.0, 7.0]
[task]
destination = "A"
human_start = [1.0, 4.0]
robot_start = [2.0, 2.0]
time_limit = 60.0
arrival_radius = 0.8
"""
WALL = """[[obstacles]]
shape = "box"
center = [6.0, 3.0]
size = [0.4, 6.0]
height = 1.0
"""


def _scene(tmp_path: Path, obstacles: str = "") -> Scene:
    path = tmp_path / "empty.toml"
    path.write_text(EMPTY_HALL.format(obstacles=obstacles))
    return load_scene(path)


@pytest.fixture(scope="module")
def empty(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    return _scene(tmp_path_factory.mktemp("empty"))


def _traj(visitor: np.ndarray, robot: np.ndarray, behavior: str = "leading") -> Trajectory:
    n = len(visitor)
    return Trajectory(DT * np.arange(1, n + 1), np.asarray(visitor, float),
                      np.asarray(robot, float), (behavior,) * n)


def _line(a, b, n: int) -> np.ndarray:
    """n samples from a (exclusive, the start) to b (inclusive)."""
    s = np.arange(1, n + 1)[:, None] / n
    return np.asarray(a, float) + s * (np.asarray(b, float) - np.asarray(a, float))


def test_time_to_collision_of_discs_at_constant_velocity() -> None:
    p = np.array([[5.0, 0.0], [5.0, 0.0], [5.0, 0.0], [0.3, 0.0], [5.0, 2.0]])
    v = np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 0.0], [-1.0, 0.0]])
    t = time_to_collision(p, v, 0.6)
    assert t[0] == pytest.approx(4.4)  # closes 5 m at 1 m/s until 0.6 m apart
    assert t[1] == np.inf and t[2] == np.inf  # moving apart, passing sideways far away
    assert t[3] == 0.0  # already overlapping
    assert t[4] == np.inf  # passes 2 m to the side
    # against brute force: the first sampled time the gap drops to 0.6 m
    rng = np.random.default_rng(0)
    p, v = rng.uniform(-4, 4, (200, 2)), rng.uniform(-2, 2, (200, 2))
    t = time_to_collision(p, v, 0.6)
    ts = np.linspace(0, 20, 200_001)
    for i in range(0, 200, 7):
        gap = np.linalg.norm(p[i] + ts[:, None] * v[i], axis=1)
        hit = np.flatnonzero(gap <= 0.6)
        expected = ts[hit[0]] if hit.size else np.inf
        assert t[i] == pytest.approx(expected, abs=2e-4) or (t[i] > 20 and expected == np.inf)


def test_jerk_of_a_cubic_path_is_its_third_derivative() -> None:
    t = DT * np.arange(0, 60)
    xy = np.stack([0.5 * t**3, np.zeros_like(t)], axis=1)  # x''' = 3
    jerk = jerk_magnitudes(xy[1:], xy[0], DT)
    assert jerk == pytest.approx(np.full(57, 3.0), rel=1e-6)
    assert jerk_magnitudes(xy[1:3], xy[0], DT).size == 0


def test_shortest_path_goes_around_a_wall_and_stops_at_the_arrival_disc(tmp_path: Path) -> None:
    open_hall = _scene(tmp_path)
    start = np.array(open_hall.task.human_start)
    straight = np.linalg.norm(np.array(open_hall.destination.view_point) - start) - 0.8
    assert shortest_path_length(open_hall, start) == pytest.approx(straight, rel=0.01)
    walled = _scene(tmp_path, WALL)  # a wall from the floor to y = 6 at x = 6
    # around the wall's top end at (6, 6) with the visitor's 0.25 m body clearance
    corner = np.array([6.0, 6.0 + 0.25])
    detour = (np.linalg.norm(corner - start)
              + np.linalg.norm(np.array([11.0, 4.0]) - corner) - 0.8)
    assert shortest_path_length(walled, start) == pytest.approx(detour, rel=0.03)


def test_path_efficiency_mean_distance_social_ratio_and_stalled_time(empty: Scene) -> None:
    start, goal = np.array([1.0, 4.0]), np.array([11.0, 4.0])
    n = 500
    visitor = _line(start, goal, n)  # straight at 1 m/s to the view point
    robot = np.tile([2.0, 2.0], (n, 1))
    robot[n // 2:] = visitor[n // 2:] + [0.0, 4.0]  # half still, then 4 m beside the visitor
    m = compute_metrics(empty, _traj(visitor, robot), DT, start=(start, np.array([2.0, 2.0])))
    arrived_at = int(np.argmax(np.linalg.norm(visitor - goal, axis=1) <= 0.8))
    assert m.arrival_time == pytest.approx(DT * (arrived_at + 1))
    # the whole walk was straight: shortest (to the disc) over walked (to the view point)
    assert m.path_efficiency == pytest.approx(9.2 / 10.0, rel=0.01)
    gap = np.linalg.norm(visitor - robot, axis=1)
    assert m.mean_distance == pytest.approx(gap.mean())
    assert m.social_space_ratio == pytest.approx((gap < 3.6).mean())
    assert 0 < m.social_space_ratio < 1
    # still for the first half (the sample where it jumps to the visitor's side moves)
    assert m.stalled_time == pytest.approx(DT * (n // 2))
    assert m.robot_jerk["max"] > 0 and m.robot_jerk["mean"] <= m.robot_jerk["max"]
    # a walk twice as long halves the efficiency; without arrival it is undefined
    there_and_back = np.vstack([_line(start, [6.0, 4.0], 250), _line([6.0, 4.0], start, 250),
                                visitor])
    robot2 = np.tile([2.0, 2.0], (len(there_and_back), 1))
    m2 = compute_metrics(empty, _traj(there_and_back, robot2), DT,
                         start=(start, np.array([2.0, 2.0])))
    assert m2.path_efficiency == pytest.approx(9.2 / 20.0, rel=0.01)
    m3 = compute_metrics(empty, _traj(visitor[:200], robot[:200]), DT)
    assert m3.arrival_time is None and m3.path_efficiency is None


def test_who_moved_into_whom_by_velocities_along_the_line() -> None:
    visitor = np.tile([5.0, 0.0], (10, 1))
    robot = _line([3.0, 0.0], [4.5, 0.0], 10)  # robot drives at the standing visitor
    traj = _traj(visitor, robot)
    start = (np.array([5.0, 0.0]), np.array([3.0, 0.0]))
    assert who_moved(traj, [9], DT, start) == {"robot_into_visitor": 1, "visitor_into_robot": 0}
    traj = _traj(robot[::-1] + [2.0, 0.0], visitor - [1.0, 0.0])  # visitor walks at it
    start = (np.array([6.5, 0.0]), np.array([4.0, 0.0]))
    assert who_moved(traj, [9], DT, start) == {"robot_into_visitor": 0, "visitor_into_robot": 1}
    # both approach: the faster one moved into the other
    v = _line([5.0, 0.0], [4.9, 0.0], 10)
    r = _line([3.0, 0.0], [3.5, 0.0], 10)
    assert who_moved(_traj(v, r), [9, 9], DT, (np.array([5.0, 0.0]), np.array([3.0, 0.0]))
                     ) == {"robot_into_visitor": 2, "visitor_into_robot": 0}


def test_kinematic_contacts_are_body_overlap_onsets(tmp_path: Path) -> None:
    walled = _scene(tmp_path, WALL)
    # the robot touches the wall (its face at x = 5.8) twice; the visitor walks into it once
    x = np.concatenate([np.linspace(5.0, 5.6, 20), np.linspace(5.6, 5.0, 20),
                        np.linspace(5.0, 5.6, 20)])
    robot = np.stack([x, np.full_like(x, 3.0)], axis=1)
    visitor = np.tile([2.0, 3.0], (60, 1))
    visitor[30:] = _line([2.0, 3.0], [5.2, 3.0], 30)
    found = overlap_collisions(walled, _traj(visitor, robot))
    assert found["robot_obstacle"].size == 2
    assert found["robot_human"].size == 1
    counts = trial_collisions(walled, _traj(visitor, robot), DT, None, [],
                              (visitor[0], robot[0]))
    assert counts == {"robot_obstacle": 2, "robot_human": 1, "robot_into_visitor": 0,
                      "visitor_into_robot": 1}
    assert onsets(np.array([True, True, False, True])).tolist() == [0, 3]


@pytest.mark.physics
def test_physics_contact_onsets_are_classified(scene1: Scene, monkeypatch) -> None:
    """A visitor's body walked into the standing robot in MuJoCo: the plant counts one onset
    and the velocities there say the visitor moved. The body yields to the robot
    (guide_sim.sim.plants.visitor_tracking.yield_to): one that does not is made here, and the
    yielding one touches nothing."""
    from guide_sim.sim.plants.mujoco_plant import MujocoPlant

    def walk_at_it(plant: MujocoPlant) -> int:
        robot = plant.robot_xy()
        away = plant.visitor_xy() - robot
        plant.command_visitor(robot + away / np.linalg.norm(away) * 0.2, 0.8)
        for _ in range(150):
            plant.advance()
        return plant.collisions()["robot_human"]

    assert walk_at_it(MujocoPlant(scene1)) == 0
    plant = MujocoPlant(scene1)
    tracker = plant.tracker  # the tracker's command without yielding to the robot
    monkeypatch.setattr(tracker, "yielding_velocity_xy",
                        lambda now, bx, by, *rest: tracker.velocity_xy(now, bx, by))
    robot = plant.robot_xy()
    start = (plant.visitor_xy(), robot)
    target = robot + (plant.visitor_xy() - robot) / np.linalg.norm(plant.visitor_xy() - robot) * 0.2
    plant.command_visitor(target, 0.8)
    vis, rob, samples, seen = [], [], [], 0
    for i in range(150):
        plant.advance()
        vis.append(plant.visitor_xy())
        rob.append(plant.robot_xy())
        if plant.collisions()["robot_human"] > seen:
            samples.append(i)
            seen = plant.collisions()["robot_human"]
    assert seen >= 1
    traj = _traj(np.array(vis), np.array(rob))
    counts = trial_collisions(scene1, traj, plant.control_dt, plant.collisions(), samples, start)
    assert counts["robot_human"] == seen
    assert counts["visitor_into_robot"] >= 1
    assert counts["robot_into_visitor"] + counts["visitor_into_robot"] == seen


class _TouchyPlant(KinematicPlant):
    """A kinematic plant that reports contacts like a physics one (onsets of overlap)."""

    def __init__(self, *args, **kwargs) -> None:
        super().__init__(*args, **kwargs)
        self.n, self.touching = 0, False

    def advance(self) -> None:
        super().advance()
        now = float(np.linalg.norm(self.visitor_xy() - self.robot_xy())) < 0.6
        self.n += int(now and not self.touching)
        self.touching = now

    def collisions(self) -> dict[str, int] | None:
        return {"robot_obstacle": 0, "robot_human": self.n}


def test_the_loop_classifies_the_plants_contact_onsets(scenes: dict[str, Scene]) -> None:
    scene = scenes["scene2"]
    for seed in range(20):  # apf in scene2: the visitor walks into the waiting robot (seed 9)
        plant = _TouchyPlant(np.array(scene.task.robot_start), np.array(scene.task.human_start),
                             scene=scene)  # the loop's kinematic plant (its wall guard)
        s = run_trial(scene, "apf", seed, plant=plant).summary
        if plant.n:
            break
    assert plant.n >= 1
    c = s.collisions
    assert c["robot_human"] == plant.n
    assert c["robot_into_visitor"] + c["visitor_into_robot"] == plant.n
    kin = run_trial(scene, "apf", seed, kinematic=True).summary.collisions
    assert kin["robot_human"] == plant.n  # the same overlaps, counted from the trajectory
    assert kin["visitor_into_robot"] == c["visitor_into_robot"]


def test_guide_cost_is_the_papers_cost_of_the_period_end_positions(scene1: Scene) -> None:
    result = run_trial(scene1, "apf", 2, kinematic=True)
    traj, s = result.trajectory, result.summary
    ends = period_end_positions(traj, 50)
    assert len(ends) == s.decisions  # one position per decision period
    assert np.array_equal(ends[0], traj.visitor_xy[49])
    assert np.array_equal(ends[-1], traj.visitor_xy[-1])
    terms = GuideCost(scene1, DEFAULT_CONFIG).terms(ends)
    assert s.guide_cost == {"distance": terms.distance, "time": terms.time,
                            "affordance": terms.affordance, "final": terms.final}
    assert walk_cost(scene1, DEFAULT_CONFIG, traj, 50) == s.guide_cost
    assert terms.affordance == pytest.approx(
        DEFAULT_CONFIG.cost.C_0 * scene1.in_avoid(ends).sum())


def test_summary_records_provenance_and_the_whole_configuration(scene1: Scene) -> None:
    s = run_trial(scene1, "apf", 0, kinematic=True).summary.to_dict()
    assert s["config"] == DEFAULT_CONFIG.to_dict()
    assert s["config_digest"] == DEFAULT_CONFIG.digest()
    assert s["scene_hash"] == hashlib.sha256(Path(scene1.path).read_bytes()).hexdigest()[:16]
    assert s["source_hash"] == source_hash() and len(s["source_hash"]) == 16
    assert s["code_version"]
    json.loads(json.dumps(s, allow_nan=False))  # every value finite JSON
    names = [n for n, _ in source_files()]
    assert {"guide_sim/trial/loop.py", "planner/mcts.py",
            "guide_sim/data/models/robot.xml"} <= set(names)
    assert not any("__pycache__" in n for n in names)
    assert bytes_sha256(b"abc") == hashlib.sha256(b"abc").hexdigest()[:16]
    assert file_sha256("/no/such/file") is None


def test_source_hash_changes_with_any_source_file(tmp_path: Path, monkeypatch) -> None:
    from guide_sim.common import provenance

    files = source_files()[:3]
    copies = []
    for name, path in files:
        c = tmp_path / name
        c.parent.mkdir(parents=True, exist_ok=True)
        c.write_bytes(path.read_bytes())
        copies.append((name, c))
    monkeypatch.setattr(provenance, "source_files", lambda: copies)
    provenance.source_hash.cache_clear()
    try:
        before = provenance.source_hash()
        provenance.source_hash.cache_clear()
        copies[1][1].write_bytes(copies[1][1].read_bytes() + b"\n# edited\n")
        assert provenance.source_hash() != before
    finally:
        provenance.source_hash.cache_clear()

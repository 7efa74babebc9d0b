"""Speed and separation monitoring (guide_sim/sim/plants/separation.py): the speed towards a
person is what stops before S_p, inside S_p the robot only moves away, every limit holds
together, the
base's braking measured in physics is within the monitor's model; people who come close (a
visitor that walks straight at the robot, one that stops dead in its path, bystanders crossing
in front, a 1.4 m corridor with bystanders) touch the robot only while it stands; the arm does
not swing into a person; the kinematic plant keeps the MJCF's limits and its walls; bad
separation keys are refused."""

from __future__ import annotations

import math

import numpy as np
import pytest

from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.perception.percept import Perceiver
from guide_sim.scene import load_scene
from guide_sim.sim.arm.point_at import PointAt
from guide_sim.sim.params import DEFAULT_SEPARATION
from guide_sim.sim.plants.base_limits import base_limits
from guide_sim.sim.plants.kinematic_plant import KinematicPlant
from guide_sim.sim.plants.separation import SeparationMonitor, arm_clear, min_separation
from guide_sim.summary.metrics import overlap_collisions
from guide_sim.trial import visitors as visitor_registry
from guide_sim.trial.loop import run_trial
from tests.hostile import REPO, assert_refused, run_cli

A, T_R, RADII = 1.0, 0.18, 0.6


def _monitor() -> SeparationMonitor:
    return SeparationMonitor(DEFAULT_SEPARATION, braking=A, reaction=T_R, radii=RADII)


def _allowed(m: SeparationMonitor, robot, v_now, person) -> tuple[np.ndarray, float]:
    """The unit vector to the person and the speed towards it the monitor allows (from the
    docstring's S_p, in numpy)."""
    d = person[:2] - robot
    dist = float(np.linalg.norm(d))
    n = d / dist
    u_h = max(-float(person[2:] @ n), 0.0)
    g = dist - m.gap0 - max(float(v_now @ n), 0.0) * m.reaction
    return n, (0.0 if g < 0.0 else math.sqrt(u_h * u_h + 2.0 * m.braking * g) - u_h)


def test_the_protective_separation_is_the_standards_sum() -> None:
    m, p = _monitor(), DEFAULT_SEPARATION
    assert m.gap0 == pytest.approx(RADII + p.intrusion + p.person_uncertainty
                                   + p.robot_uncertainty + p.person_speed * T_R)
    # a standing person 2 m ahead, the robot commanded at it at 1.5 m/s from standstill
    person = np.array([[2.0, 0.0, 0.0, 0.0]])
    vx, vy = m.limit(0.0, 0.0, 0.0, 1.5, 0.0, 0.0, 0.0, person)
    assert vx == pytest.approx(math.sqrt(2.0 * A * (2.0 - m.gap0)))
    assert abs(vy) == pytest.approx(1.5 - vx)  # what was taken off goes round the person
    # the person walks at the robot at 1 m/s: the robot may approach slower
    walker = np.array([[2.0, 0.0, -1.0, 0.0]])
    vx2, _ = m.limit(0.0, 0.0, 0.0, 1.5, 0.0, 0.0, 0.0, walker)
    assert vx2 == pytest.approx(math.sqrt(1.0 + 2.0 * A * (2.0 - m.gap0)) - 1.0)
    assert m.protective_stops == 0


def test_inside_the_protective_separation_the_robot_only_moves_away() -> None:
    m = _monitor()
    close = np.array([[m.gap0 - 0.1, 0.0, 0.0, 0.0]])
    vx, _ = m.limit(1.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, close)
    assert vx <= 1e-12 and m.protective_stops == 1 and m.stop_times == [1.0]
    m.limit(1.02, 0.0, 0.0, 0.5, 0.1, 0.0, 0.0, close)
    assert m.protective_stops == 1  # the same stop
    assert m.limit(1.04, 0.0, 0.0, -0.5, 0.2, 0.0, 0.0, close) == (-0.5, 0.2)  # away: kept
    m.limit(1.06, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, close)
    assert m.protective_stops == 2 and m.stop_times == [1.0, 1.06]


def test_every_limit_holds_together() -> None:
    """Random crowds and commands: after limit, enforce, no person is approached faster than
    the monitor allows (a turn round one person never drives into another)."""
    m = _monitor()
    rng = np.random.default_rng(3)
    for _ in range(2000):
        k = int(rng.integers(1, 9))
        people = np.c_[rng.uniform(-2.5, 2.5, (k, 2)), rng.normal(0.0, 0.8, (k, 2))]
        v, v_now = rng.normal(0.0, 1.0, 2), rng.normal(0.0, 0.8, 2)
        out = np.array(m.enforce(0.0, 0.0, *m.limit(0.0, 0.0, 0.0, *v, *v_now, people),
                                 *v_now, people))
        for person in people:
            n, allowed = _allowed(m, np.zeros(2), v_now, person)
            assert out @ n <= allowed + 1e-9


def _servo_force(cmd: np.ndarray, v_now: np.ndarray) -> np.ndarray:
    """The base servos' force [N] for a world command: top speed and force clipped per axis
    (docs/robot-model.md), the plants' model, in numpy."""
    lim = base_limits()
    cmd = np.clip(cmd, -lim.max_speed, lim.max_speed)
    return np.clip(lim.kv * (cmd - v_now), -lim.max_force, lim.max_force)


def test_a_base_already_too_fast_towards_a_person_brakes_before_it_turns() -> None:
    """The case of a robot driving into a visitor (generated hall 27, seed 1, mcts-adaptive):
    the base passes a visitor at 0.75 m/s who walks across its way and stops; the guide's
    command is turned round the person (its speed across the line to them raised to 1.8 m/s).
    The servos push per axis: the clipped axis turned the force, none of it braked, and the
    base kept approaching at 0.55 m/s into the visitor. Braking along the line only (keeping
    the current speed across it) leaves the servos' force to the braking."""
    lim = base_limits()
    m = SeparationMonitor(DEFAULT_SEPARATION, braking=min(1.0, lim.max_accel),
                          reaction=0.02 + lim.lag, radii=RADII, top_speed=lim.max_speed)
    robot, v_now, cmd = np.zeros(2), np.array([-0.70, 0.06]), np.array([-1.18, 0.92])
    person = np.array([*(robot + 1.1 * np.array([-0.84, -0.55])), 0.28, 1.23])
    n, allowed = _allowed(m, robot, v_now, person)
    assert v_now @ n > allowed + 0.2  # already too fast towards them
    out = np.array(m.enforce(0.0, 0.0, *m.limit(0.0, 0.0, 0.0, *cmd, *v_now, person[None]),
                             *v_now, person[None]))
    assert out @ n <= allowed + 1e-9
    tangent = np.array([-n[1], n[0]])
    assert out @ tangent == pytest.approx(v_now @ tangent)  # no turn while it brakes
    braking = -(_servo_force(out, v_now) @ n) / lim.mass
    assert braking >= m.braking
    # commanded to stop, it stops: the speed across the line is not kept
    stop = m.enforce(0.0, 0.0, *m.limit(0.0, 0.0, 0.0, 0.0, 0.0, *v_now, person[None]),
                     *v_now, person[None])
    assert stop == (0.0, 0.0)


def test_between_a_person_and_a_wall_the_base_slides_instead_of_standing() -> None:
    """A person inside S_p to the north, a wall the guard keeps to the south: the command the
    guard passed on (mostly east, a little towards the person) becomes the nearest one that
    keeps both (east along them), not a dead stop (the scaling of the last round held a
    guide 0.84 m from its visitor for 75 s); where no command keeps both, it stops."""
    m = _monitor()
    person = np.array([[0.0, 0.9, 0.0, 0.0]])
    wall = np.array([[0.0, 1.0, 0.0]])  # away from it: +y; no approach allowed
    vx, vy = m.enforce(0.0, 0.0, 0.5, 0.06, 0.0, 0.0, person, walls=wall)
    assert (vx, vy) == pytest.approx((0.5, 0.0), abs=1e-9)
    farther = np.array([[0.0, 1.0, 0.3]])  # the wall farther: approach it at 0.3 m/s
    assert m.enforce(0.0, 0.0, 0.5, -0.2, 0.0, 0.0, person, walls=farther) == \
        (0.5, -0.2)  # it keeps both limits: unchanged
    retreat = np.array([[0.0, 1.0, -0.1]])  # inside the wall's margin: back away at 0.1 m/s
    assert m.enforce(0.0, 0.0, 0.5, 0.06, 0.0, 0.0, person, walls=retreat) == \
        pytest.approx((0.0, 0.0))


def test_a_turned_command_stays_within_the_servos_top_speed() -> None:
    """A command turned round a person keeps within the top speed per axis by scaling (the
    servos' ctrlrange would clip one axis alone and turn it back towards the person)."""
    lim = base_limits()
    m = SeparationMonitor(DEFAULT_SEPARATION, braking=1.0, reaction=0.18, radii=RADII,
                          top_speed=lim.max_speed)
    rng = np.random.default_rng(5)
    turned = 0
    for _ in range(2000):
        person = np.r_[rng.uniform(-3.0, 3.0, 2), rng.normal(0.0, 0.5, 2)]
        cmd = rng.uniform(-lim.max_speed, lim.max_speed, 2)
        v_now = rng.normal(0.0, 0.3, 2)
        out = np.array(m.enforce(0.0, 0.0, *m.limit(0.0, 0.0, 0.0, *cmd, *v_now,
                                                    person[None]), *v_now, person[None]))
        assert np.abs(out).max() <= lim.max_speed + 1e-12
        n, allowed = _allowed(m, np.zeros(2), v_now, person)
        assert np.clip(out, -lim.max_speed, lim.max_speed) @ n <= allowed + 1e-9
        turned += np.abs(out - cmd).max() > 1e-6
    assert turned > 100


@pytest.mark.physics
def test_a_robot_passing_a_visitor_who_stops_in_its_way_does_not_touch_them() -> None:
    """The closed loop of the case above, in physics: no robot-into-visitor contact."""
    result = run_trial(load_scene("generated:27"), "mcts-adaptive", 1)
    assert result.summary.collisions["robot_into_visitor"] == 0
    assert result.summary.min_separation_m > 0.0


@pytest.mark.physics
def test_the_base_brakes_within_the_monitors_model(scene1) -> None:
    """Measured on the MJCF: the base at speed, commanded to stop, stops within
    v T_r + v^2 / (2 a), the monitor's S_r + S_s (T_r the control period and the servo lag, a
    at most the servos' force over the robot's mass)."""
    from guide_sim.sim.plants.mujoco_plant import MujocoPlant

    plant = MujocoPlant(scene1)
    start = plant.robot_xy().copy()
    plant.drive(start[None] + np.array([[12.0, 0.0]]), 1.2)
    for _ in range(150):
        plant.advance()
    v0 = float(np.hypot(*plant.data.qvel[plant.robot.base_qpos_adr[:2]]))
    assert v0 == pytest.approx(1.2, abs=0.02)
    at = plant.robot_xy().copy()
    plant.drive(np.zeros((0, 2)), 0.0)
    for _ in range(150):
        plant.advance()
    travelled = float(np.linalg.norm(plant.robot_xy() - at))
    m = plant.separation
    assert m.braking <= base_limits().max_accel
    assert travelled <= v0 * m.reaction + v0 * v0 / (2.0 * m.braking)


def test_minimum_separation_of_a_trajectory() -> None:
    robot = np.array([[0.0, 0.0], [1.0, 0.0]])
    people = np.array([[[3.0, 0.0], [0.0, 5.0]], [[1.5, 0.0], [1.0, 5.0]]])
    assert min_separation(robot, people, RADII) == pytest.approx(0.5 - RADII)
    assert min_separation(np.zeros((0, 2)), np.zeros((0, 1, 2)), RADII) is None


def test_an_arm_stretched_towards_a_person_is_not_clear() -> None:
    shoulder, aim = np.array([0.0, 0.22]), np.array([5.0, 0.22])
    assert not arm_clear(shoulder, 0.69, aim, np.array([[0.8, 0.3]]), 0.35)
    assert arm_clear(shoulder, 0.69, aim, np.array([[1.3, 0.3]]), 0.35)  # beyond its reach
    assert arm_clear(shoulder, 0.69, aim, np.array([[0.4, -1.0]]), 0.35)  # beside it
    # 1.3 m ahead on the arm's line: clear standing, not while closing at 0.6 m/s (the person
    # walking at it, or the base driving at the person: their relative velocity) for the
    # 0.62 s the arm takes to come down
    ahead = np.array([[1.3, 0.22, 0.0, 0.0]])
    assert arm_clear(shoulder, 0.69, aim, ahead, 0.35, 0.62)
    assert not arm_clear(shoulder, 0.69, aim, ahead + [0, 0, -0.6, 0], 0.35, 0.62)
    assert arm_clear(shoulder, 0.69, aim, ahead + [0, 0, 0.6, 0], 0.35, 0.62)  # receding


def test_a_gesture_does_not_start_towards_the_visitor(scene1) -> None:
    """The visitor standing where the pointing arm would swing: the step is the pointing step
    the guide chose (its utterance, its aim), the arm stays down; once the visitor has
    stepped aside, the arm points."""
    from guide_sim.trial.kinds import BehaviorExecutor
    from planner.guide import Command

    config = DEFAULT_CONFIG
    start = np.array(scene1.task.robot_start, float)
    executor = BehaviorExecutor(scene1, config)
    cmd = Command(config.behaviors["pointing"], start.copy(),
                  np.array(scene1.destination.view_point), "board C")
    aim = executor.context.gesture_target(cmd.point_at_xy)[:2]
    towards = (aim - start) / np.linalg.norm(aim - start)
    plant = KinematicPlant(start, start + 0.9 * towards, base=config.base)
    execution = executor.start(plant, cmd)
    assert execution.arm and execution.utterance == "board C" and plant.gesturing_arm is None
    plant._visitor = start - 2.0 * towards  # it stepped behind the robot
    executor.tick(plant)
    assert plant.gesturing_arm is not None


# --- the kinematic plant keeps the MJCF's limits and its walls ----------------------------------

def test_the_kinematic_base_keeps_the_mjcf_speed_and_acceleration() -> None:
    lim = base_limits()
    assert (lim.max_speed, lim.mass) == (1.5, pytest.approx(63.9))
    plant = KinematicPlant(np.array([1.0, 1.0]), np.array([-20.0, -20.0]))
    plant.drive(np.array([[30.0, 30.0]]), 3.0)  # faster than the MJCF's base
    xy, v = [plant.robot_xy()], []
    for _ in range(200):
        plant.advance()
        xy.append(plant.robot_xy())
    v = np.diff(np.array(xy), axis=0) / plant.control_dt
    assert np.abs(v).max() <= lim.max_speed + 1e-9
    a = np.diff(v, axis=0) / plant.control_dt
    assert np.abs(a).max() <= lim.max_accel + 1e-6
    assert np.abs(v[-1]).min() == pytest.approx(lim.max_speed, abs=1e-3)  # and reaches it


def test_the_kinematic_robot_reads_another_robot_file() -> None:
    long_arms = base_limits(str(REPO / "tests" / "data" / "robot_long_arms.xml"))
    assert long_arms.mass == pytest.approx(68.3)
    assert long_arms.max_accel < base_limits().max_accel


PARTITIONS = """name = "partitions"
[hall]
size = [14.0, 8.0]
[[obstacles]]
shape = "box"
center = [5.0, 3.0]
size = [0.06, 6.0]
height = 2.0
[[obstacles]]
shape = "box"
center = [9.0, 5.0]
size = [0.06, 6.0]
height = 2.0
[[boards]]
name = "A"
position = [13.85, 4.0]
view_point = [12.8, 4.0]
[[boards]]
name = "B"
position = [7.0, 7.85]
view_point = [7.0, 6.8]
[task]
destination = "A"
human_start = [1.2, 4.0]
robot_start = [2.0, 3.0]
"""


def test_the_kinematic_base_never_passes_a_thin_partition(tmp_path) -> None:
    path = tmp_path / "partitions.toml"
    path.write_text(PARTITIONS)
    scene = load_scene(path)
    plant = KinematicPlant(np.array([2.0, 3.0]), np.array([1.0, 7.5]), scene=scene)
    plant.drive(np.array([[8.0, 3.0]]), 1.5)  # straight through the partition at x = 5
    xy = []
    for _ in range(400):
        plant.advance()
        xy.append(plant.robot_xy())
    assert max(p[0] for p in xy) < 5.0 - 0.03 - scene.layout.robot_radius
    traj = type("T", (), {"robot_xy": np.array(xy), "visitor_xy": np.full((len(xy), 2), 1.0)})
    assert overlap_collisions(scene, traj)["robot_obstacle"].size == 0
    for planner in ("mcts", "mcts-beckoning"):
        for seed in range(3):
            s = run_trial(scene, planner, seed, kinematic=True).summary
            assert s.collisions["robot_obstacle"] == 0, (planner, seed)


# --- people who come close ---------------------------------------------------------------------

class _Charger:
    """A test visitor that walks straight at the robot at 1.4 m/s (``stop_after`` decisions,
    then it stops dead where it is: in the robot's path)."""

    sampled = None

    def __init__(self, scene, config, seed, *, at_heading: bool = False,
                 stop_after: int | None = None) -> None:
        self.perceiver = Perceiver(scene, config.perception, 1.6, seed)
        self.period = config.decision_period
        self.at_heading, self.stop_after, self.decisions = at_heading, stop_after, 0

    def decide(self, visitor_xy, cue):
        self.decisions += 1
        if cue is None or (self.stop_after is not None and self.decisions > self.stop_after):
            return np.asarray(visitor_xy, float).copy()
        goal = cue.position_xy if self.at_heading else cue.bodies.robot_xy
        d = np.asarray(goal, float) - visitor_xy
        return visitor_xy + d / max(float(np.linalg.norm(d)), 1e-9) * 1.4 * self.period

    def steer(self, sim_time, visitor_xy, robot_xy):
        return None


@pytest.fixture
def close_visitors():
    visitors = visitor_registry.VISITORS
    visitors.register("charger", _Charger)
    visitors.register("stopper",
                      lambda s, c, seed: _Charger(s, c, seed, at_heading=True, stop_after=3))
    yield
    visitors.unregister("charger")
    visitors.unregister("stopper")


def _touch_only_standing(s) -> None:
    c = s.collisions
    assert c["robot_into_visitor"] == 0, c
    assert c.get("robot_into_bystander", 0) == 0, c


@pytest.mark.parametrize("visitor", ["charger", "stopper"])
@pytest.mark.parametrize("planner", ["mcts", "apf"])
def test_a_visitor_that_comes_close_touches_only_a_standing_robot_kinematic(
        close_visitors, scene1, visitor, planner) -> None:
    for seed in range(3):
        s = run_trial(scene1, planner, seed, visitor=visitor, kinematic=True).summary
        _touch_only_standing(s)
        assert s.min_separation_m is not None


@pytest.mark.parametrize("visitor", ["charger", "stopper"])
@pytest.mark.physics
def test_a_visitor_that_comes_close_touches_only_a_standing_robot_physics(
        close_visitors, scene1, visitor) -> None:
    s = run_trial(scene1, "mcts", 0, visitor=visitor).summary
    _touch_only_standing(s)


def test_bystanders_crossing_in_front_kinematic(scene1) -> None:
    """Four bystanders walk across the robot's straight drive at 1.5 m/s: it never moves into
    one (every overlap happens with the robot slower towards them than they are to it)."""
    plant = KinematicPlant(np.array([2.0, 6.0]), np.array([1.0, 1.0]), scene=scene1)
    plant.drive(np.array([[13.0, 6.0]]), 1.5)
    xs = np.array([4.0, 5.5, 7.0, 8.5])
    robot, crowd = [], []
    for k in range(500):
        t = k * plant.control_dt
        y = 9.0 - 1.5 * (t - (xs - 4.0) / 1.5)  # one after another, from above
        xy = np.c_[xs, y]
        plant.place_bystanders(xy, np.tile([0.0, -1.5], (4, 1)))
        plant.advance()
        robot.append(plant.robot_xy())
        crowd.append(xy)
    from guide_sim.summary.crowd_metrics import crowd_metrics

    m = crowd_metrics(scene1, np.array(robot), np.array(crowd), plant.control_dt,
                      DEFAULT_CONFIG.metrics, robot_start=np.array([2.0, 6.0]),
                      bystanders_start=np.array(crowd[0]), contact_samples=None)
    assert m.collisions["robot_into_bystander"] == 0, m.collisions


CROWD = ["bystanders.count=16", "bystanders.update_period=0.32", "bystanders.speed=1.5"]
"""The fastest crowd the configuration accepts: at 1.5 m/s a bystander may re-plan no less
often than every 0.32 s (the pair check of bystanders.speed and update_period); SW04's
update period of 1 s is refused (tests/test_config.py)."""


@pytest.mark.parametrize("kinematic", [True, False])
@pytest.mark.physics
def test_a_fast_crowd_never_has_the_robot_move_into_anyone(scene1, kinematic) -> None:
    """The hostile case SW04 at the longest update period still accepted: 16 bystanders at
    1.5 m/s. Between re-plans a bystander yields to the robot's body as the visitor's does,
    so none walks into it either."""
    pytest.importorskip("navground")
    config = DEFAULT_CONFIG.with_overrides(CROWD)
    for seed in range(2 if kinematic else 1):
        s = run_trial(scene1, "mcts", seed, config=config, kinematic=kinematic).summary
        _touch_only_standing(s)
        assert s.collisions["bystander_into_robot"] == 0, s.collisions
        assert s.min_bystander_distance > 0.6


CORRIDOR = """name = "corridor"
description = "a 1.4 m corridor between two long display walls"
[hall]
size = [16.0, 7.0]
[[obstacles]]
shape = "box"
center = [8.0, 1.4]
size = [9.0, 2.8]
height = 2.0
[[obstacles]]
shape = "box"
center = [8.0, 5.6]
size = [9.0, 2.8]
height = 2.0
[[boards]]
name = "A"
position = [15.85, 3.5]
view_point = [14.7, 3.5]
[[boards]]
name = "B"
position = [2.0, 6.85]
view_point = [2.0, 6.0]
[task]
destination = "A"
human_start = [0.8, 3.5]
robot_start = [1.8, 3.5]
"""


@pytest.mark.parametrize("kinematic", [True, False])
@pytest.mark.physics
def test_a_corridor_with_bystanders(tmp_path, kinematic) -> None:
    pytest.importorskip("navground")
    path = tmp_path / "corridor.toml"
    path.write_text(CORRIDOR)
    scene = load_scene(path)
    config = DEFAULT_CONFIG.with_overrides(["bystanders.count=4"])
    for planner in ("mcts", "apf"):
        _touch_only_standing(run_trial(scene, planner, 0, config=config,
                                       kinematic=kinematic).summary)


# --- bad input -----------------------------------------------------------------------------------

@pytest.mark.parametrize("key, value, accepted", [
    ("separation.person_speed", "0", "(0, 10] m/s"),
    ("separation.person_speed", "10.5", "(0, 10] m/s"),
    ("separation.person_speed", "-1.6", "(0, 10] m/s"),
    ("separation.intrusion", "-0.05", "[0, 1] m"),
    ("separation.person_uncertainty", "-1", "[0, 1] m"),
    ("separation.robot_uncertainty", "1.5", "[0, 1] m"),
    ("separation.arm_margin", "-0.1", "[0, 1] m"),
    ("separation.person_speed", "nan", "(0, 10] m/s"),
])
def test_separation_keys_out_of_range_are_refused(tmp_path, key, value, accepted) -> None:
    out = tmp_path / "s.json"
    code, _, err = run_cli(["run", "scene1", "--kinematic", "--set", f"{key}={value}",
                            "--summary", str(out)])
    assert_refused(code, err, key, accepted)
    assert not out.exists()



def test_a_raised_arm_is_kept_off_a_person(scene1) -> None:
    """The base drives at a standing person with its arm pointing at them: the monitor keeps
    the arm's segment (not only the base disc) out of the person's protective separation."""
    start = np.array([3.0, 6.0])
    person = start + np.array([2.5, 0.0])
    plant = KinematicPlant(start, np.array([1.0, 1.0]), scene=scene1)
    plant.gesture("left", PointAt(np.array([*(person + [3.0, 0.0]), 1.2])))
    plant.drive(np.array([person + [2.0, 0.0]]), 1.0)
    tips = []
    for _ in range(300):
        plant.place_bystanders(person[None], np.zeros((1, 2)))
        plant.advance()
        tips.append(min(float(np.linalg.norm(a.fingertip_xyz[:2] - person))
                        for a in plant.posed_bodies().arms))
    gap = min(tips)
    assert gap >= plant.separation.gap_arm - 0.02, gap
    assert plant.separation.protective_stops >= 1


def test_an_arm_posed_across_a_persons_way_is_not_clear() -> None:
    """The arm as it is posed now counts as well as its line to the aim: a pointing arm the
    turning base still carries across a passer-by's way stops (scene2, mcts-adaptive, the
    model visitor, seed 7: the visitor walked through an arm whose aim was clear, eight
    contacts)."""
    shoulder, aim = np.array([0.0, 0.2]), np.array([2.0, 2.2])  # aim to the north-east
    across = np.array([[0.0, 0.2], [0.3, -0.1], [0.6, -0.4]])    # the arm still south-east
    walker = np.array([[0.5, -0.7, 0.0, 0.0]])
    assert arm_clear(shoulder, 0.85, aim, walker, 0.35)
    assert not arm_clear(shoulder, 0.85, aim, walker, 0.35, posed=across)
    walking_in = np.array([[0.5, -1.3, 0.0, 1.5]])  # 0.9 m off, 1.5 m/s towards it
    assert arm_clear(shoulder, 0.85, aim, walking_in, 0.35, posed=across)
    assert not arm_clear(shoulder, 0.85, aim, walking_in, 0.35, lead_time=0.62, posed=across)

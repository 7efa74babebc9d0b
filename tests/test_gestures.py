"""Pointing (mink IK) and gaze: accuracy by forward kinematics and in physics."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from guide_sim.scene import load_scene
from guide_sim.sim import names, world
from guide_sim.sim.arm.gestures import (
    GestureSolver,
    gaze_error_deg,
    joint_limit_margin_deg,
    pointing_error_deg,
    robot_self_contacts,
)
from guide_sim.sim.arm.point_at import PointAt
from guide_sim.sim.gesture_trial import GestureRunner, run_gesture
from guide_sim.sim.motion import MinimumJerk
from guide_sim.sim.plants.mujoco_plant import MujocoPlant
from guide_sim.sim.robot import RobotHandle


@pytest.fixture(scope="session")
def scene():
    return load_scene("scene1")


@pytest.fixture(scope="session")
def model(scene):
    return world.build_model(scene)


@pytest.fixture(scope="session")
def solver(model):
    return GestureSolver(model)


@pytest.fixture(scope="session")
def home(model):
    return world.make_data(model).qpos.copy()


def _targets(q_home: np.ndarray, robot: RobotHandle, n: int, seed: int) -> np.ndarray:
    """Random points in the robot's front hemisphere, 2-15 m from the base, 0.3-3 m high."""
    rng = np.random.default_rng(seed)
    x, y, yaw = (float(v) for v in q_home[robot.base_qpos_adr])
    az = yaw + rng.uniform(-0.49 * math.pi, 0.49 * math.pi, n)
    r = rng.uniform(2.0, 15.0, n)
    return np.c_[x + r * np.cos(az), y + r * np.sin(az), rng.uniform(0.3, 3.0, n)]


def _side_of(q_home: np.ndarray, robot: RobotHandle, p: np.ndarray) -> float:
    """y of a point in the base frame (independent of the solver's own helper)."""
    x, y, yaw = (float(v) for v in q_home[robot.base_qpos_adr])
    return -math.sin(yaw) * (p[0] - x) + math.cos(yaw) * (p[1] - y)


def test_rest_pose_does_not_point_at_targets(model, solver, home) -> None:
    """Sanity of the error measure: the hanging arm points down, far from any target."""
    d = mujoco.MjData(model)
    d.qpos[:] = home
    mujoco.mj_kinematics(model, d)
    p = np.array([home[0] + 5.0, home[1], 1.2])
    assert pointing_error_deg(model, d, "left", p) > 60.0
    assert solver.rest_pose("left") == pytest.approx(
        home[solver.robot.arm_qpos_adr("left")])


def test_pointing_by_ik_alone_for_hundreds_of_targets(model, solver, home) -> None:
    robot = solver.robot
    d = mujoco.MjData(model)
    q = home.copy()
    targets = _targets(home, robot, 300, seed=1)
    worst, sides = 0.0, {"left": 0, "right": 0}
    for p in targets:
        g = solver.solve_pointing(q, p)
        # the target's side of the robot gets the arm
        y_base = _side_of(home, robot, p)
        assert g.arm == ("left" if y_base > 0 else "right")
        sides[g.arm] += 1
        # independent forward kinematics of the returned joint targets
        d.qpos[:] = home
        d.qpos[robot.arm_qpos_adr(g.arm)] = g.q_arm
        mujoco.mj_kinematics(model, d)
        err = pointing_error_deg(model, d, g.arm, p)
        assert err == pytest.approx(g.ik_error_deg, abs=1e-6)
        worst = max(worst, err)
        # the fingertip is on the target's side of the body and in front of the shoulder plane
        tip, axis = robot.hand_axis(d, g.arm)
        assert _side_of(home, robot, tip) * y_base > 0
        assert axis @ (p - tip) > 0.99 * np.linalg.norm(p - tip)
        # joint limits with margin; a natural bent elbow
        assert joint_limit_margin_deg(model, d.qpos, g.arm) >= 3.0
        assert math.radians(10) < g.q_arm[3] < math.radians(100)
        # no self-contact of robot geoms in the pointing pose
        mujoco.mj_forward(model, d)
        assert robot_self_contacts(model, d) == []
    assert worst <= 3.0
    assert min(sides.values()) > 100  # both arms exercised


def test_pointing_left_uses_left_arm_and_mirrors_right(model, solver, home) -> None:
    x, y = home[solver.robot.base_qpos_adr[:2]]  # scene1 robot heading is 0: left is +y
    left = solver.solve_pointing(home, np.array([x + 4.0, y + 3.0, 1.5]))
    right = solver.solve_pointing(home, np.array([x + 4.0, y - 3.0, 1.5]))
    assert left.arm == "left" and right.arm == "right"
    # mirror-image targets -> the same joint values (the arms are mirror images)
    assert left.q_arm == pytest.approx(right.q_arm, abs=math.radians(0.5))
    # forcing the wrong arm still points (it is a choice, not a limitation) ...
    forced = solver.solve_pointing(home, np.array([x + 4.0, y + 3.0, 1.5]), side="right")
    assert forced.arm == "right"


def test_pointing_error_detects_wrong_direction(model, solver, home) -> None:
    """Pointing at the mirror target with the same joints is a large error."""
    x, y = home[solver.robot.base_qpos_adr[:2]]
    p = np.array([x + 4.0, y + 3.0, 1.5])
    g = solver.solve_pointing(home, p)
    d = mujoco.MjData(model)
    d.qpos[:] = home
    d.qpos[solver.robot.arm_qpos_adr(g.arm)] = g.q_arm
    mujoco.mj_kinematics(model, d)
    assert pointing_error_deg(model, d, g.arm, p) < 1.0
    assert pointing_error_deg(model, d, g.arm, np.array([x + 4.0, y - 3.0, 1.5])) > 40.0
    assert pointing_error_deg(model, d, g.arm, np.array([x - 4.0, y + 3.0, 1.5])) > 40.0


@pytest.mark.physics
def test_pointing_settles_in_physics(model, solver, home) -> None:
    robot = solver.robot
    targets = _targets(home, robot, 30, seed=2)
    d = mujoco.MjData(model)
    for p in targets:
        world.reset_home(model, d)
        g = solver.solve_pointing(d.qpos, p)
        robot.set_arm(d, g.arm, g.q_arm)
        x0, y0, yaw0 = robot.base_pose(d)
        for _ in range(round(1.5 / model.opt.timestep)):
            robot.drive_to(d, (x0, y0), yaw0)
            mujoco.mj_step(model, d)
        assert np.max(np.abs(robot.arm_qvel(d, g.arm))) < 0.02
        assert pointing_error_deg(model, d, g.arm, p) <= 3.0
        assert joint_limit_margin_deg(model, d.qpos, g.arm) > 2.0
        assert robot_self_contacts(model, d) == []
        assert [w.number for w in d.warning] == [0] * len(d.warning)


def _finite_velocity(motion: MinimumJerk, t: np.ndarray) -> np.ndarray:
    """Velocity (k, n) of the commanded positions by central differences (not motion.state)."""
    h = 1e-5
    return np.array([(motion.command(x + h) - motion.command(x - h)) / (2 * h) for x in t])


def test_minimum_jerk_velocity_zero_at_both_ends_and_peaks_midway() -> None:
    q0, qf, duration = np.array([0.0, 0.05, 1.0]), np.array([1.2, -0.4, 1.0]), 0.8
    m = MinimumJerk(q0, t=2.0)
    m.move(qf, 2.0, duration)
    t = 2.0 + np.linspace(1e-4, duration - 1e-4, 801)
    v = _finite_velocity(m, t)
    speed = np.abs(v[:, 0])
    assert speed[0] < 1e-3 and speed[-1] < 1e-3  # at rest at both ends
    assert t[int(np.argmax(speed))] == pytest.approx(2.0 + duration / 2, abs=2e-3)
    assert speed.max() == pytest.approx(1.875 * 1.2 / duration, rel=1e-3)  # 15/8 of the mean
    assert np.all(np.abs(v[:, 2]) < 1e-6)  # a joint with nowhere to go stays put
    pos = np.array([m.command(x) for x in t])
    assert np.all(np.diff(pos[:, 0]) > 0) and np.all(np.diff(pos[:, 1]) < 0)  # no overshoot
    assert np.array_equal(m.command(2.0 + duration), qf)  # exactly the goal at the end
    assert m.arrived(2.0 + duration) and not m.arrived(2.0 + duration - 1e-3)
    # the analytic state agrees with the finite differences
    assert m.state(2.3)[1] == pytest.approx(_finite_velocity(m, np.array([2.3]))[0], abs=1e-6)


def test_reaim_adds_a_correction_from_the_commanded_state() -> None:
    m = MinimumJerk(np.zeros(2))
    m.move(np.array([1.0, 0.5]), 0.0, 1.0)
    t1 = 0.4
    q1, v1 = m.state(t1)
    m.reaim(np.array([1.1, 0.4]), t1, peak_speed=2.0)
    # the correction (0.1 rad at a 2 rad/s peak) ends before the gesture: the gesture's end
    assert m.end == pytest.approx(1.0)
    # continuous position and velocity across the re-aim: the motion under way continues
    assert m.command(t1) == pytest.approx(q1, abs=1e-12)
    assert _finite_velocity(m, np.array([t1 + 1e-4]))[0] == pytest.approx(v1, abs=1e-3)
    assert np.array_equal(m.command(1.0), np.array([1.1, 0.4]))
    # re-aimed at the very end of a gesture, still at speed: no whip
    m2 = MinimumJerk(np.zeros(1))
    m2.move(np.array([1.0]), 0.0, 1.0)
    for k in range(1, 50):  # a goal creeping on every 20 ms, as the closed loop re-solves
        m2.reaim(np.array([1.0 + 0.01 * k]), 0.5 + 0.02 * k, peak_speed=2.0)
    v = _finite_velocity(m2, np.linspace(0.0, m2.end, 2001))
    assert np.abs(v).max() < 1.875 * 1.0 / 1.0 + 0.5 + 1e-6
    # after arrival a re-aim is as quick as its peak speed allows, and peaks at it
    m.reaim(np.array([1.3, 0.4]), 2.0, peak_speed=2.0)
    assert m.end == pytest.approx(2.0 + 1.875 * 0.2 / 2.0)
    v = _finite_velocity(m, 2.0 + np.linspace(1e-4, m.end - 2.0 - 1e-4, 201))
    assert np.abs(v).max() == pytest.approx(2.0, rel=1e-3)
    before = m.end
    m.reaim(np.array([1.3, 0.4]), 2.1, peak_speed=2.0)  # the same goal changes nothing
    assert m.end == before


def test_executed_arm_follows_the_minimum_jerk_profile(scene) -> None:
    """In physics the arm's speed rises from rest, peaks around mid-gesture at about the
    profile's peak, and the gesture settles shortly after its duration."""
    runner = GestureRunner(scene)
    T = runner.params.gesture_duration
    target = scene.panel_center("A")
    speeds: list[tuple[float, float]] = []
    arm_of = {}

    def observe(t, d):
        if "arm" not in arm_of:
            g = runner.solver.solve_pointing(d.qpos, target)
            arm_of["arm"], arm_of["dq"] = g.arm, g.q_arm - runner.solver.rest_pose(g.arm)
        speeds.append((t, float(np.abs(runner.robot.arm_qvel(d, arm_of["arm"])).max())))

    out = runner.run(target, observer=observe)
    t, v = np.array(speeds).T
    assert v[t < 0.05].max() < 0.1  # starts at rest
    assert T / 2 - 0.15 < t[int(np.argmax(v))] < T / 2 + 0.15
    profile_peak = 1.875 * float(np.abs(arm_of["dq"]).max()) / T
    assert out["peak_joint_speed"] == pytest.approx(profile_peak, rel=0.2)
    assert T < out["settle_time"] < T + 0.3
    assert out["pointing_error_deg"] <= 3.0


def test_gaze_closed_form_within_range(model, solver, home) -> None:
    robot = solver.robot
    rng = np.random.default_rng(3)
    d = mujoco.MjData(model)
    x, y, yaw = robot.base_pose(world.make_data(model))
    checked = 0
    while checked < 100:
        az, r = rng.uniform(-1.5, 1.5), rng.uniform(1.0, 12.0)
        p = np.array([x + r * math.cos(yaw + az), y + r * math.sin(yaw + az),
                      rng.uniform(0.2, 3.5)])
        pan, tilt = solver.solve_gaze(home, p)
        lo_t, hi_t = model.joint(names.HEAD_TILT).range
        if not (lo_t + 1e-6 < tilt < hi_t - 1e-6):
            continue  # outside the head's range: clipped, not exact
        d.qpos[:] = home
        d.qpos[robot.head_qpos_adr] = (pan, tilt)
        mujoco.mj_kinematics(model, d)
        assert gaze_error_deg(model, d, p) <= 2.0
        # the head camera looks along the same line (camera looks along its -z)
        mujoco.mj_camlight(model, d)
        cam = model.camera(names.HEAD_CAMERA).id
        look = -d.cam_xmat[cam].reshape(3, 3)[:, 2]
        v = p - d.cam_xpos[cam]
        assert math.degrees(math.acos(min(1.0, look @ v / np.linalg.norm(v)))) <= 2.0
        checked += 1


@pytest.mark.physics
def test_gaze_in_physics(model, solver) -> None:
    d = world.make_data(model)
    robot = solver.robot
    x, y, _ = robot.base_pose(d)
    p = np.array([x + 3.0, y + 2.0, 2.0])
    robot.set_head(d, *solver.solve_gaze(d.qpos, p))
    for _ in range(round(1.0 / model.opt.timestep)):
        mujoco.mj_step(model, d)
    assert gaze_error_deg(model, d, p) <= 2.0


def test_run_gesture_points_at_each_board(scene) -> None:
    for b in scene.boards:
        out = run_gesture(scene, b.name)
        assert set(out) >= {"pointing_error_deg", "arm", "settle_time",
                            "joint_limit_margin_deg", "target", "ik_solve_ms"}
        assert out["pointing_error_deg"] <= 3.0, b.name
        assert out["settle_time"] is not None and out["settle_time"] < 3.0
        assert out["joint_limit_margin_deg"] > 2.0
        assert out["target"] == pytest.approx(list(scene.panel_center(b.name)))
        # scene1's robot starts with heading 0: its left is +y
        side = "left" if b.position[1] - scene.task.robot_start[1] > 0 else "right"
        assert out["arm"] == side
    point = run_gesture(scene, (3.0, 1.0, 0.8))
    assert point["arm"] == "right" and point["pointing_error_deg"] <= 3.0


@pytest.mark.physics
def test_gesture_runner_is_the_plant_driven_directly(scene) -> None:
    """The runner adds no servo loop of its own: its numbers are those of a MujocoPlant
    commanded by hand (face the start heading, point, look at the target) and advanced to the
    physics step at which the runner said the arm settled; its observers see every step (and
    every 10th at 25 Hz)."""
    target = scene.panel_center("C")
    seen, logged = [], []
    out = GestureRunner(scene).run(target, observer=lambda t, d: logged.append(t),
                                   step_observer=lambda t, d: seen.append(t))
    plant = MujocoPlant(scene)
    model, data = plant.model, plant.data
    dt = model.opt.timestep
    n_settled = round(out["settle_time"] / dt)
    assert n_settled % plant.substeps  # settled inside a control period, not at its end
    side = "left" if target[1] > plant.robot_xy()[1] else "right"
    plant.face(plant.robot_pose()[2])
    plant.gesture(side, PointAt(target))
    plant.look_at(target)
    steps = {"n": 0}

    def count() -> bool:
        steps["n"] += 1
        return steps["n"] == n_settled

    while not plant.advance(count):
        pass
    mujoco.mj_forward(model, data)
    assert out["arm"] == side
    assert out["settle_time"] == data.time
    assert out["pointing_error_deg"] == pointing_error_deg(model, data, side, target)
    assert out["gaze_error_deg"] == gaze_error_deg(model, data, target)
    assert out["joint_limit_margin_deg"] == joint_limit_margin_deg(model, data.qpos, side)
    assert out["ik_error_deg"] == plant.gesture_motion.solution.ik_error_deg
    assert out["self_contact_pairs"] == [list(p) for p in plant.self_contacts()] == []
    assert len(seen) == n_settled + 1 and seen[-1] == data.time
    assert len(logged) == n_settled // 10 + 2  # t = 0, every 10th step, the settled state


def test_gesture_runner_resets_between_gestures(scene) -> None:
    """A runner reused after another gesture measures exactly what a fresh one does."""
    target = scene.panel_center("C")
    runner = GestureRunner(scene)
    runner.run(scene.panel_center("A"))
    again = runner.run(target)
    fresh = GestureRunner(scene).run(target)
    for out in (again, fresh):
        del out["ik_solve_ms"]  # wall clock
    assert again == fresh


@pytest.mark.physics
def test_plant_counts_self_contacts(scene) -> None:
    """An arm servoed into the torso: the plant's self-contacts are the robot-robot pairs of
    every step's contacts (gestures.robot_self_contacts), and no collision is counted."""
    plant = MujocoPlant(scene)
    plant.advance()  # the rest gesture's profile has ended: the arm servos keep their targets
    plant.robot.set_arm(plant.data, "left", np.array([-0.76, 0.57, -1.18, 1.5, -0.68, 0.32]))
    pairs: set[tuple[str, str]] = set()

    def record() -> bool:
        pairs.update(tuple(sorted(p)) for p in robot_self_contacts(plant.model, plant.data))
        return False

    for _ in range(50):
        plant.advance(record)
    assert plant.self_contacts() == sorted(pairs) == [("robot/left_wrist", "robot/torso")]
    assert plant.collisions() == {"robot_obstacle": 0, "robot_human": 0}
    plant.reset()
    assert plant.self_contacts() == []

"""Perception: sight, hearing, the executed pointing ray, its reading and its quality."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from guide_sim.perception.bodies import (
    IDEAL_SHOULDER_HEIGHT,
    IDEAL_SHOULDER_OFFSET,
    PosedArm,
    ideal_bodies,
)
from guide_sim.perception.params import PerceptionParams
from guide_sim.perception.percept import Perceiver, pointing_quality
from guide_sim.perception.pointing import (
    Ray,
    angle,
    arm_ray,
    pointing_arm,
    ray_error,
    ray_hit,
    turned,
)
from guide_sim.sim.arm.point_at import PointAt

EXACT = PerceptionParams(observer_bias_sd=0.0, observer_noise_sd=0.0)
"""An observer who reads every ray exactly."""


def _perceiver(scene, params=EXACT, seed=0):
    return Perceiver(scene, params, 1.6, seed)


def test_an_ideal_gesture_is_exact_and_read_exactly_lands_on_its_aim(scene1):
    visitor, robot = np.array([3.0, 6.0]), np.array([4.5, 5.5])
    aim = np.array([7.0, 4.0, 0.0])
    bodies = ideal_bodies(0.0, robot, visitor, pointing=("right", aim), look_at_xyz=[*visitor,
                                                                                     1.6])
    p = _perceiver(scene1).perceive(bodies, heading=None, utterance="Over there.", aim_xyz=aim)
    assert p.robot_seen and p.heard == "Over there."
    g = p.pointing
    assert g is not None and g.side == "right" and g.ideal
    assert g.error == pytest.approx(0.0, abs=1e-9)
    assert pointing_quality(p, EXACT.pointing_tolerance) == 1.0
    assert g.perceived.surface == "floor" and np.allclose(g.perceived.xyz, aim, atol=1e-9)
    assert g.gaze_at_visitor == pytest.approx(0.0, abs=1e-9)
    assert g.gaze_along_ray > EXACT.gaze_tolerance


def test_a_gesture_at_a_board_is_read_as_that_board(scene1):
    c = scene1.panel_center("C")
    bodies = ideal_bodies(0.0, [11.0, 6.5], [10.0, 6.0], pointing=("right", c))
    g = _perceiver(scene1).perceive(bodies, heading=0.0, aim_xyz=c).pointing
    assert g is not None and g.perceived.surface == "board" and g.perceived.board == "C"


def test_hanging_arms_show_nothing_and_an_arm_off_target_loses_quality(scene1):
    visitor, robot = np.array([3.0, 6.0]), np.array([4.5, 6.0])
    aim = np.array([8.0, 6.0 + IDEAL_SHOULDER_OFFSET, IDEAL_SHOULDER_HEIGHT])  # level
    hanging = ideal_bodies(0.0, robot, visitor)
    p = _perceiver(scene1).perceive(hanging, heading=None, aim_xyz=aim)
    assert p.robot_seen and p.pointing is None
    assert pointing_quality(p, EXACT.pointing_tolerance) == 0.0
    # The same arm turned 10 deg off its aim: q = tolerance / error = 0.5.
    bodies = ideal_bodies(0.0, robot, visitor, pointing=("left", aim))
    arm = bodies.arm("left")
    off = turned(arm.finger_axis, math.radians(10.0), 0.0)
    bent = dataclasses.replace(bodies, arms=(PosedArm("left", arm.shoulder_xyz, arm.elbow_xyz,
                                                      arm.fingertip_xyz, off),
                                             bodies.arm("right")))
    p = _perceiver(scene1).perceive(bent, heading=None, aim_xyz=aim)
    assert math.degrees(p.pointing.error) == pytest.approx(10.0, abs=1e-6)
    assert pointing_quality(p, math.radians(5.0)) == pytest.approx(0.5)
    # Without the point it is meant for, a raised arm is seen but grades nothing.
    p = _perceiver(scene1).perceive(bent, heading=None)
    assert p.pointing is not None and p.pointing.error is None
    assert pointing_quality(p, math.radians(5.0)) == 0.0


def test_sight_needs_line_of_sight_distance_and_the_field_of_view_unless_it_hears(scene1):
    per = _perceiver(scene1)
    behind_wall = ideal_bodies(0.0, [14.0, 9.6], [10.0, 9.6])  # the 2 m high box at x = 12
    assert not per.perceive(behind_wall, heading=None).line_of_sight
    assert not per.perceive(behind_wall, heading=None, utterance="Hello.").robot_seen
    far = ideal_bodies(0.0, [1.5 + EXACT.sight_distance + 0.5, 6.0], [1.5, 6.0])
    assert not per.perceive(far, heading=0.0).robot_seen
    behind = ideal_bodies(0.0, [2.0, 6.0], [4.0, 6.0])  # the visitor walks east, robot west
    assert not per.perceive(behind, heading=0.0).robot_seen
    assert per.perceive(behind, heading=None).robot_seen, "standing, it looks around"
    heard = per.perceive(behind, heading=0.0, utterance="This way.")
    assert heard.robot_seen and heard.heard == "This way.", "the speech makes it turn"
    deaf = _perceiver(scene1, dataclasses.replace(EXACT, hearing_distance=1.0))
    assert deaf.perceive(behind, heading=0.0, utterance="This way.").heard is None


def test_the_observer_error_is_its_own_bias_plus_noise_drawn_from_its_seed(scene1):
    params = PerceptionParams()
    biases = np.array([_perceiver(scene1, params, seed).observer.bias for seed in range(400)])
    assert np.allclose(biases.std(axis=0), params.observer_bias_sd, rtol=0.15)
    a, b = _perceiver(scene1, params, 7), _perceiver(scene1, params, 7)
    ray = Ray(np.array([4.0, 6.0, 1.2]), np.array([1.0, 0.0, -0.2]) / math.hypot(1.0, 0.2))
    assert np.array_equal(a.reading(ray).xyz, b.reading(ray).xyz), "same seed, same reading"
    bias_only = a.observer.read(ray, noise=False)
    readings = np.array([a.observer.read(ray).direction for _ in range(400)])
    spread = np.degrees([angle(d, bias_only.direction) for d in readings])
    # The angle of a 2-D normal error of sd s has a Rayleigh distribution: mean s sqrt(pi / 2).
    want = math.degrees(params.observer_noise_sd) * math.sqrt(math.pi / 2)
    assert np.mean(spread) == pytest.approx(want, rel=0.15)


def test_ray_hit_floor_board_and_wall(scene1):
    down = Ray(np.array([4.0, 6.0, 1.0]), np.array([1.0, 0.0, -1.0]) / math.sqrt(2))
    hit = ray_hit(down, scene1)
    assert hit.surface == "floor" and np.allclose(hit.xyz, [5.0, 6.0, 0.0])
    level = Ray(np.array([14.0, 6.0, 1.45]), np.array([1.0, 0.0, 0.0]))
    hit = ray_hit(level, scene1)
    assert hit.surface == "board" and hit.board == "C"
    up = Ray(np.array([4.0, 3.0, 1.2]), np.array([1.0, 0.0, 0.1]) / math.hypot(1.0, 0.1))
    hit = ray_hit(up, scene1)
    assert hit.surface == "wall" and hit.xyz[0] == pytest.approx(scene1.hall_size[0])


@pytest.mark.physics
def test_the_mujoco_plant_poses_its_arms_as_the_gesture_bench_measures_them(scene1):
    """An independent reference: the ray of the posed arm has the pointing error that
    guide_sim.sim.arm.gestures measures on the simulated state, and resting arms are not raised."""
    from guide_sim.sim.arm.gestures import pointing_error_deg
    from guide_sim.sim.plants.mujoco_plant import MujocoPlant

    plant = MujocoPlant(scene1)
    plant.advance()
    assert pointing_arm(plant.posed_bodies(), EXACT.raised_angle) is None
    target = np.array([6.0, 8.0, 0.0])
    plant.gesture("left", PointAt(target))
    for _ in range(60):
        plant.advance()
    bodies = plant.posed_bodies()
    arm = pointing_arm(bodies, EXACT.raised_angle)
    assert arm is not None and arm.side == "left"
    want = pointing_error_deg(plant.model, plant.data, "left", target)
    assert math.degrees(ray_error(arm_ray(arm), target)) == pytest.approx(want, abs=1e-6)
    assert want < 3.0
    shoulder_to_tip = np.linalg.norm(arm.fingertip_xyz - arm.shoulder_xyz)
    assert 0.4 < shoulder_to_tip < 0.75  # the shipped arm: 0.27 + 0.25 + 0.17 m, bent


def _model_visitor(scene, seed=0):
    from guide_sim.config.trial_config import TrialConfig
    from guide_sim.trial.visitors import VISITORS

    return VISITORS["model"](scene, TrialConfig(), seed)


def test_the_model_visitor_is_led_by_a_robot_it_sees_and_not_by_one_behind_it(scene1):
    from guide_sim.visitors.base import RobotCue
    from planner.behaviors import LEADING

    v = _model_visitor(scene1)
    start = np.array(scene1.task.human_start)
    v.decide(start, RobotCue(start + [2.0, 0.0], LEADING, ideal_bodies(0.0, start + [2.0, 0.0],
                                                                        start)))
    assert v.quality == 1.0
    walked = start + [1.2, 0.0]  # a step east: it walks, and looks ahead
    behind = walked - [1.5, 0.0]
    v.decide(walked, RobotCue(behind, LEADING, ideal_bodies(1.0, behind, walked)))
    assert v.heading() == pytest.approx(0.0, abs=0.2) and v.quality == 0.0


def test_a_gesture_seen_only_during_the_step_changes_the_model_visitors_mind_once(scene1):
    """At its decision the arm still hangs (physics: the gesture starts with the step), so
    q = 0; once the arm points at its aim the visitor draws its step again with q = 1 and
    walks the rest of the step at that draw's velocity; never twice in a step."""
    from guide_sim.visitors.base import RobotCue
    from planner.behaviors import POINTING

    v = _model_visitor(scene1)
    start = np.array(scene1.task.human_start)
    robot = start + [1.8, -0.6]
    aim = np.array([6.0, 3.8, 0.0])
    hanging = dataclasses.replace(ideal_bodies(0.0, robot, start), ideal=False)
    cue = RobotCue(robot, POINTING, hanging, "This way please.", aim)
    assert not v.watching
    v.decide(start, cue)
    assert v.quality == 0.0 and v.watching
    assert v.reconsider(start, cue, 0.9) is None, "nothing new to see"
    assert v.watching
    pointing = dataclasses.replace(ideal_bodies(0.3, robot, start, pointing=("right", aim)),
                                   ideal=False)
    now = start + [0.1, 0.0]
    target = v.reconsider(now, dataclasses.replace(cue, bodies=pointing), 0.7)
    assert target is not None and v.quality == 1.0
    assert not v.watching, "it changed its mind: nothing more to watch this step"
    step = (target - now) / 0.7  # the new draw's velocity, at most the model's top speed
    assert np.linalg.norm(step) <= max(v.model.params.motion.speeds) * 1.5 + 1e-9
    assert v.reconsider(now, dataclasses.replace(cue, bodies=pointing), 0.6) is None


def test_a_visitor_without_watching_is_shown_every_period():
    """guide_sim.visitors.base.watches: a visitor kind that does not say whether it watches
    is reconsidered every control period of a gesture step, as before the property."""
    from guide_sim.visitors.base import watches

    class Silent:
        pass

    class Done:
        watching = False

    assert watches(Silent()) and not watches(Done())


def test_a_poorly_perceived_gesture_never_repels(predictor1):
    xy = np.array([[2.0, 6.0]])
    for xi in (0.05, 0.3, 0.9):
        kappa = predictor1.legibility(xy, np.zeros((1, 2)), xy + [1.5, 0.0], np.array([xi]),
                                      np.array([2.2]))
        assert kappa[0] >= 1.0
    assert predictor1.legibility(xy, np.zeros((1, 2)), xy + [1.5, 0.0], np.array([0.0]),
                                 np.array([2.2]))[0] == 1.0


def test_an_old_gesture_still_held_as_the_step_starts_does_not_change_its_mind(scene1):
    """The arm still on the previous step's target when a new one starts (a minimum-jerk
    swing starts slowly) is held, but was not seen moving: no reconsidering on it."""
    from guide_sim.visitors.base import RobotCue
    from planner.behaviors import POINTING

    v = _model_visitor(scene1)
    start = np.array(scene1.task.human_start)
    robot = start + [1.8, -0.6]
    old, new = np.array([6.0, 8.0, 0.0]), np.array([6.0, 3.8, 0.0])

    def bodies(t, aim):
        return dataclasses.replace(ideal_bodies(t, robot, start, pointing=("right", aim)),
                                   ideal=False)

    cue = RobotCue(robot, POINTING, bodies(0.0, old), "This way please.", new)
    v.decide(start, cue)
    assert 0.0 < v.quality < 1.0
    for k in (1, 2, 3):  # held on the old target
        assert v.reconsider(start, dataclasses.replace(cue, bodies=bodies(0.02 * k, old)),
                            1.0 - 0.02 * k) is None
    assert v.reconsider(start, dataclasses.replace(cue, bodies=bodies(0.08, new)), 0.92) \
        is not None and v.quality == 1.0


def test_norm_is_numpys_norm_bit_for_bit():
    """perception.rays.norm: float(np.linalg.norm(x)) of every vector it is given, strided
    views (a rotation matrix's column), other dtypes and lists included."""
    from guide_sim.perception.rays import norm

    rng = np.random.default_rng(3)
    for _ in range(2000):
        m = rng.normal(size=(3, 3)) * 10.0 ** rng.integers(-8, 8)
        for x in (m[0], m[:, 0], m.ravel()[:2], m[1].astype(np.float32), m[2].tolist(),
                  np.zeros(3)):
            assert norm(x) == float(np.linalg.norm(x))

"""The independent visitor (--visitor sfm): a follower from the pedestrian-following literature
under an intention layer, walking with navground's HL."""

from __future__ import annotations

import dataclasses
import itertools
import math
import sys

import numpy as np
import pytest

from guide_sim import cli
from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.perception.bodies import ideal_bodies
from guide_sim.perception.params import PerceptionParams
from guide_sim.perception.percept import Perceiver
from guide_sim.scene import Obstacle
from guide_sim.summary.results import WALL_CLOCK_FIELDS
from guide_sim.trial.loop import run_trial
from guide_sim.visitors.base import RobotCue
from planner.behaviors import LEADING, POINTING

pytest.importorskip("navground")

from guide_sim.visitors.pedestrian import ALONE, FOLLOWING, SEARCHING, IndependentPedestrian
from guide_sim.visitors.population import sample_individual

PARAMS = DEFAULT_CONFIG.visitor.follower
EXHIBITS = DEFAULT_CONFIG.visitor.exhibits
INATTENTIVE = dataclasses.replace(EXHIBITS, attention=0.0, attention_sd=0.0)
EXACT = PerceptionParams(observer_bias_sd=0.0, observer_noise_sd=0.0)
SAYS = "This way please, around the marked area, to board C."


def _walker(scene, seed=0, perception=EXACT, params=PARAMS, exhibits=INATTENTIVE):
    return IndependentPedestrian(scene, params, exhibits,
                                 DEFAULT_CONFIG.visitor.personal_distance, 0.02, 1.0, seed,
                                 Perceiver(scene, perception, 1.6, seed))


def _leading(robot_xy, visitor_xy):
    """A leading robot at ``robot_xy`` as the world shows it (arms down, silent)."""
    return RobotCue(np.asarray(robot_xy, float), LEADING, ideal_bodies(0.0, robot_xy,
                                                                        visitor_xy))


def _pointing(robot_xy, visitor_xy, aim_xy, utterance=SAYS):
    """A pointing robot at ``robot_xy``, its ideal arm on the floor point ``aim_xy``."""
    aim = np.array([*aim_xy, 0.0])
    return RobotCue(np.asarray(robot_xy, float), POINTING,
                    ideal_bodies(0.0, robot_xy, visitor_xy, pointing=("right", aim)),
                    utterance, aim)


def test_on_its_own_it_walks_the_shortest_path_through_the_unseen_avoid_areas(scene1):
    w = _walker(scene1)
    w.intended = scene1.boards.index(scene1.destination)
    w.decide(np.array(scene1.task.human_start), None)
    path = np.vstack([scene1.task.human_start, w._path])
    samples = np.concatenate([np.linspace(a, b, 20) for a, b in itertools.pairwise(path)])
    assert scene1.in_avoid(samples).any(), "it does not know the wet floor"
    assert np.linalg.norm(path[-1] - scene1.destination.view_point) < 1e-9


def test_a_leading_robot_seen_within_range_is_its_leader_and_one_too_far_is_lost(scene1):
    w = _walker(scene1)
    start = np.array(scene1.task.human_start)  # heading east (human_heading = 0)
    w.decide(start, _leading(start + [2.0, 0.0], start))
    assert w.mode == FOLLOWING and np.allclose(w.following, start + [2.0, 0.0])
    further = start + [0.6, 0.0]
    far = further + [PARAMS.influence_range + 0.5, 0.0]  # seen, beyond its influence
    w.decide(further, _leading(far, further))
    assert w.mode == SEARCHING and w.following is None
    assert np.allclose(w._path[-1], far, atol=0.2), "it walks to where it saw its leader"
    w.decide(further, _leading(further + [3.0, 0.0], further))
    assert w.mode == FOLLOWING, "seen within range again: its leader again"


def test_a_leader_out_of_sight_for_long_is_looked_for_then_given_up(scene1):
    params = dataclasses.replace(PARAMS, lost_time=2.0, search_time=3.0)
    w = _walker(scene1, params=params)
    xy = np.array([9.0, 8.0])
    w._first = False
    leader = np.array([11.0, 7.0])  # farther than 3.6 m from every board
    w.decide(xy, _leading(leader, xy))
    assert w.mode == FOLLOWING
    hidden = np.array([13.0, 9.6])  # behind scene1's 2 m partition at x = 12
    for k in range(2):  # out of sight for two periods: not yet lost
        w.decide(xy, _leading(hidden, xy))
        assert w.mode == FOLLOWING and np.allclose(w.following, leader), k
    w.decide(xy, _leading(hidden, xy))
    assert w.mode == SEARCHING and np.allclose(w._path[-1], leader, atol=0.2)
    for _ in range(3):
        w.decide(xy, _leading(hidden, xy))
    assert w.mode == ALONE, "looked for it for search_time, then its own plan"
    assert np.allclose(w._path[-1], scene1.boards[w.intended].view_point)


def _follow_a_turn(scene, delay, seconds=6.0, dt=0.02):
    """A leader walking east at 1 m/s along y = 6 in scene1 that turns north at t = 2 s;
    the follower (delay ``delay``, no spread) walks HL's commands. Returns (times, the
    follower's heading [rad] per step)."""
    params = dataclasses.replace(PARAMS, delay=delay, delay_sd=0.0, gap=2.0, gap_sd=0.0,
                                 side_offset=0.0, side_offset_sd=0.0)
    w = _walker(scene, params=params)
    xy, leader = np.array([1.6, 6.0]), np.array([3.6, 6.0])
    times, headings = [], []
    for k in range(round(seconds / dt)):
        t = k * dt
        if k % 50 == 0:
            w.decide(xy, _leading(leader, xy))
        new, _ = w.steer(t, xy, leader)
        v = (new - xy) / dt
        xy = new
        leader = leader + dt * (np.array([1.0, 0.0]) if t < 2.0 else np.array([0.0, 1.0]))
        times.append(t)
        headings.append(math.atan2(v[1], v[0]))
    return np.array(times), np.array(headings)


def test_its_heading_change_lags_a_leaders_turn_by_its_delay(scene1):
    lags = {}
    for delay in (0.5, 1.0):
        times, heading = _follow_a_turn(scene1, delay)
        before = np.abs(heading[(times > 1.0) & (times < 2.0)])
        assert before.max() < math.radians(3.0), "heading east behind its leader"
        turned = (times >= 2.0) & (heading > math.radians(5.0))
        lags[delay] = float(times[turned][0] - 2.0)
        # HL relaxes its velocity in tau = 0.125 s on top of the delay
        assert delay <= lags[delay] <= delay + 0.3, lags
    assert lags[1.0] - lags[0.5] == pytest.approx(0.5, abs=0.1)


def test_it_steers_at_its_leader_and_cuts_its_corner(scene1):
    params = dataclasses.replace(PARAMS, delay=0.5, delay_sd=0.0, gap=2.0, gap_sd=0.0,
                                 side_offset=0.0, side_offset_sd=0.0)
    w = _walker(scene1, params=params)
    xy, leader = np.array([1.6, 6.0]), np.array([3.6, 6.0])
    path = []
    for k in range(400):
        t = k * 0.02
        if k % 50 == 0:
            w.decide(xy, _leading(leader, xy))
        xy, _ = w.steer(t, xy, leader)
        leader = leader + 0.02 * (np.array([1.0, 0.0]) if t < 2.0 else np.array([0.0, 1.0]))
        path.append(xy)
    path = np.array(path)
    corner = np.array([5.6, 6.0])  # the leader turned here
    # It does not walk the leader's path: it turns inside the corner and passes it wide.
    assert np.linalg.norm(path - corner, axis=1).min() > 0.3
    assert path[path[:, 1] > 6.5][0, 0] < corner[0] - 0.3
    assert abs(path[-1, 0] - corner[0]) < 0.1, "then it walks behind its leader again"


def test_a_visible_pointing_robot_sends_it_to_the_perceived_turn_then_the_named_board(scene1):
    w = _walker(scene1)
    others = [i for i, b in enumerate(scene1.boards) if b.name != scene1.task.destination]
    w.intended = others[0]
    start = np.array(scene1.task.human_start)
    turn = np.array([6.0, 3.8])
    w.decide(start, _pointing(start + [2.0, -0.5], start, turn))
    assert scene1.boards[w.intended].name == scene1.task.destination, "the sentence names C"
    assert np.allclose(w.waypoint, turn) and np.allclose(w._path[-1], turn, atol=0.2)
    w.decide(turn + [0.1, 0.0], None)  # reached: back to its own plan, now the destination
    assert w.waypoint is None
    assert np.allclose(w._path[-1], scene1.destination.view_point)


def test_it_watches_a_gesture_step_only_until_it_has_seen_the_gesture(scene1):
    """``watching`` (guide_sim.visitors.base.watches): after a pointing step's decision with
    the arm still hanging it watches; with the arm already pointing, or a robot that only
    leads, it has nothing to watch; before any decision neither."""
    start = np.array(scene1.task.human_start)
    robot = start + [2.0, -0.5]
    w = _walker(scene1)
    assert not w.watching
    hanging = dataclasses.replace(_pointing(robot, start, [6.0, 3.8]),
                                  bodies=ideal_bodies(0.0, robot, start))
    w.decide(start, hanging)
    assert w.watching
    w.decide(start, _pointing(robot, start, [6.0, 3.8]))
    assert not w.watching
    w.decide(start, _leading(robot, start))
    assert not w.watching


def test_a_gesture_that_points_wrong_sends_it_wrong_and_a_misreading_observer_elsewhere(
        scene1):
    start = np.array(scene1.task.human_start)
    robot = start + [2.0, -0.5]
    wrong = np.array([6.0, 8.5])  # the arm points across the room, not at the turn
    w = _walker(scene1)
    w.decide(start, _pointing(robot, start, wrong))
    assert np.allclose(w.waypoint, wrong, atol=1e-6), "it walks where the arm points"
    # An observer with a bias of its own reads the same exact gesture somewhere else.
    biased = _walker(scene1, perception=PerceptionParams(observer_noise_sd=0.0))
    biased.decide(start, _pointing(robot, start, wrong))
    assert biased.waypoint is not None and not np.allclose(biased.waypoint, wrong, atol=0.05)


def test_its_locomotion_keeps_its_personal_distance_from_a_standing_robot(scene1):
    w = _walker(scene1)
    w.intended = scene1.boards.index(scene1.destination)
    xy = np.array(scene1.task.human_start, float)
    robot = np.array([4.0, 6.0])  # standing on its way
    w.decide(xy, None)
    gaps = []
    for k in range(400):
        if k % 50 == 0:
            w.decide(xy, None)
        xy, _ = w.steer(k * 0.02, xy, robot)
        gaps.append(np.linalg.norm(xy - robot) - 0.35 - 0.25)
    assert xy[0] > robot[0] + 1.0, "it walked past the robot"
    assert min(gaps) >= DEFAULT_CONFIG.visitor.personal_distance - 0.1, min(gaps)


def test_same_seed_same_trial_and_the_independent_visitor_arrives(scene1):
    def strip(s):
        return {k: v for k, v in s.to_dict().items() if k not in WALL_CLOCK_FIELDS}

    a = run_trial(scene1, "apf", 4, visitor="sfm", kinematic=True).summary
    b = run_trial(scene1, "apf", 4, visitor="sfm", kinematic=True).summary
    assert strip(a) == strip(b) and a.visitor == "sfm"
    assert a.success


def test_a_hall_without_a_walkable_board_is_refused_in_one_line(scene1):
    walled = dataclasses.replace(scene1, obstacles=(*scene1.obstacles, Obstacle(
        "cylinder", scene1.task.human_start, 1.0, radius=0.9)))
    walled.__dict__.pop("layout", None)
    with pytest.raises(GuideSimError, match="no path to any board"):
        _walker(walled)


def test_without_navground_sfm_is_refused_in_one_line(monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "navground", None)
    monkeypatch.setitem(sys.modules, "navground.core", None)
    assert cli.main(["run", "scene1", "--visitor", "sfm", "--kinematic"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "navground" in err[0]


def test_an_unknown_visitor_is_refused_with_the_choices(capsys):
    assert cli.main(["run", "scene1", "--visitor", "robotic"]) == 2
    err = capsys.readouterr().err.strip()
    assert "--visitor" in err and "sfm" in err and "model" in err


def test_a_pointing_robot_is_heard_from_behind_and_a_blocked_waypoint_is_given_up(scene1):
    w = _walker(scene1)
    start = np.array(scene1.task.human_start)  # facing east
    turn = np.array([6.0, 3.8])
    w.decide(start, _pointing(start - [0.8, 0.5], start, turn))  # behind, speaking
    assert w.waypoint is not None
    w.decide(start + [0.05, 0.0], None)  # a period without progress towards it: blocked
    assert w.waypoint is None


def test_a_leader_that_stops_near_a_board_has_shown_it(scene1):
    w = _walker(scene1)
    dest = np.asarray(scene1.destination.view_point, float)
    others = [i for i, b in enumerate(scene1.boards) if b.name != scene1.task.destination]
    w.intended = others[0]
    xy = dest - [3.0, 0.0]
    w._heading = 0.0
    robot = dest - [2.6, -0.6]  # ahead of it, 2.7 m short of the view point
    w.decide(xy, _leading(robot, xy))
    assert w.following is not None  # still being led
    w.decide(xy, _leading(robot, xy))  # the leader has stopped
    assert w.following is None and scene1.boards[w.intended].name == scene1.task.destination


def test_a_leader_waiting_next_to_a_board_it_has_looked_at_shows_nothing(scene1):
    board = np.asarray(scene1.boards[3].view_point, float)  # D, (8, 1.2)
    xy = board + [0.3, 0.2]  # it stands at D
    robot = board + [3.0, 1.5]  # a leader stopped 3.4 m away
    for looked, shown in ((True, False), (False, True)):
        w = _walker(scene1)
        w._first = False
        if looked:
            w.attraction.visited.add(3)  # it has just dwelt at D; the robot waits for it
        w.decide(xy, _leading(robot, xy))
        w.decide(xy, _leading(robot, xy))
        assert (w.following is None) == shown, looked
        assert (w.intended == 3) == shown or not shown


def test_the_summary_records_the_person_the_seed_drew(scene1):
    s = run_trial(scene1, "apf", 5, visitor="sfm", kinematic=True).summary
    drawn = sample_individual(PARAMS, EXHIBITS, 5).as_dict()
    assert {k: s.visitor_sample[k] for k in drawn} == drawn
    assert {"observer_bias_azimuth", "observer_bias_elevation"} <= set(s.visitor_sample)
    assert run_trial(scene1, "apf", 5, kinematic=True).summary.visitor_sample is None


def test_a_study_with_sfm_but_without_navground_runs_nothing(monkeypatch, tmp_path, capsys):
    monkeypatch.setitem(sys.modules, "navground", None)
    monkeypatch.setitem(sys.modules, "navground.core", None)
    out = tmp_path / "study"
    assert cli.main(["experiment", "--scenes", "scene1", "--planners", "apf", "--trials", "1",
                     "--visitor", "sfm", "--kinematic", "--out", str(out),
                     "--no-progress"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "navground" in err[0]
    assert not out.exists()


def test_a_follower_with_a_side_offset_walks_beside_its_leaders_track(scene1):
    for side in (0.8, -0.8):
        params = dataclasses.replace(PARAMS, delay=0.5, delay_sd=0.0, gap=2.0, gap_sd=0.0,
                                     side_offset=abs(side), side_offset_sd=0.0)
        seed = next(s for s in range(50) if np.sign(
            sample_individual(params, INATTENTIVE, s).side_offset) == np.sign(side))
        w = _walker(scene1, seed=seed, params=params)
        xy, leader = np.array([1.6, 6.0]), np.array([3.6, 6.0])
        for k in range(300):  # the leader walks east along y = 6 at 1 m/s
            if k % 50 == 0:
                w.decide(xy, _leading(leader, xy))
            xy, _ = w.steer(k * 0.02, xy, leader)
            leader = leader + [0.02, 0.0]
        assert xy[1] - 6.0 == pytest.approx(side, abs=0.15), (side, xy)
        assert leader[0] - xy[0] > 0.3, "beside and behind, not ahead"


def test_a_robot_that_calls_it_over_is_its_leader_again_even_from_an_exhibit(scene1):
    w = _walker(scene1, exhibits=dataclasses.replace(EXHIBITS, notice_distance=3.0))
    w.attraction.attention = 1.0  # this one stops at every board it passes
    a = np.asarray(scene1.boards[0].view_point, float)  # A, (3, 10.8)
    xy = a + [0.2, 0.0]
    w._first = False
    w.decide(xy, None)
    w.decide(xy, None)
    assert w.attraction.dwelling and w.mode == ALONE, "it looks at board A"
    robot = xy + [3.0, -1.0]
    percept = w.perceiver.perceive(_leading(robot, xy).bodies, heading=None)
    assert w.acquire_leader(percept) is False
    assert w.mode == FOLLOWING and np.allclose(w.following, robot) and w.pursuing
    assert not w.attraction.dwelling and 0 not in w.attraction.visited
    far = xy + [6.0, -1.0]
    w2 = _walker(scene1)
    w2.acquire_leader(w2.perceiver.perceive(_leading(far, xy).bodies, heading=None))
    assert w2.mode == SEARCHING and np.allclose(w2._last_seen, far)

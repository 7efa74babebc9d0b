"""Beckoning, the third behavior: its record and who searches over it, how the prediction model
weighs it, its execution (stop, turn, wave, call; no room, no wave), how the visitors perceive
it, and the visitor-lost metric every guide gets."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from guide_sim import cli
from guide_sim.common import palette
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.perception.bodies import ideal_bodies
from guide_sim.perception.percept import Percept
from guide_sim.perception.pointing import pointing_arm
from guide_sim.recording.planner_drawing import plan_colors
from guide_sim.sim.plants.kinematic_plant import KinematicPlant
from guide_sim.summary.metrics import compute_metrics, visitor_lost
from guide_sim.summary.results import Trajectory
from guide_sim.trial.beckoning import call_sentence
from guide_sim.trial.guides import make_guide
from guide_sim.trial.kinds import BehaviorExecutor
from guide_sim.trial.loop import ClosedLoop, make_plant, run_trial, trial_scene
from guide_sim.trial.visitors import VISITORS
from guide_sim.visitors.base import RobotCue
from guide_sim.visitors.pedestrian import FOLLOWING
from guide_sim.visitors.reactions import call_quality, called_over, reactions_of
from planner.behaviors import BECKON, BECKONING
from planner.guide import Command

FAST = DEFAULT_CONFIG.with_overrides(["planner.iterations=100", "planner.time_budget=30"])
"""A search that never hits its time budget (so a trial depends on its seed alone)."""


class _Beckon:
    """A guide that always beckons from where the robot stands."""

    name = "beckon"

    def __init__(self, config: TrialConfig = DEFAULT_CONFIG) -> None:
        self.behavior = config.behaviors.beckoning

    def command(self, obs) -> Command:
        return Command(self.behavior, np.asarray(obs.robot_xy, float), None, None)


def test_beckoning_is_registered_with_its_values_and_only_mcts_beckoning_searches_it(scene1):
    b = DEFAULT_CONFIG.behaviors.beckoning
    assert b == BECKONING and b.kind == BECKON
    assert (b.legibility_gain, b.sample_radius, b.speed, b.clearance) == (4.0, 3.6, 0.6, 1.0)
    assert b.legibility_gain == DEFAULT_CONFIG.behaviors.pointing.legibility_gain
    assert [x.name for x in make_guide("mcts", scene1, FAST).behaviors] == [
        "leading", "pointing"]
    assert [x.name for x in make_guide("mcts-beckoning", scene1, FAST).behaviors] == [
        "leading", "pointing", "beckoning"]
    colours = {palette.behavior_color(n) for n in ("leading", "pointing", "beckoning")}
    assert len(colours) == 3
    r, g, b = palette.rgb8(palette.behavior_color("beckoning"))
    assert b > 200 and r < 60 and g < 120  # blue, beside the paper's red and green
    assert tuple(plan_colors(["beckoning"])[0, :3]) == (r, g, b)  # the recording's plan


def test_from_afar_the_model_weighs_a_call_above_pointing_and_leading(predictor1):
    """kappa = xi (1 + share): beckoning's wider arc makes a robot 4 m ahead count more than
    the same robot pointing (same xi) or leading (xi 2)."""
    visitor = np.array([[3.0, 6.0]])
    heading = np.array([[1.0, 0.0]])
    robot = visitor + [4.0, 0.0]
    bs = DEFAULT_CONFIG.behaviors
    kappa = {b.name: float(predictor1.legibility(visitor, heading, robot,
                                                 np.array([b.legibility_gain]),
                                                 np.array([b.sample_radius]))[0])
             for b in (bs.leading, bs.pointing, bs.beckoning)}
    assert kappa["beckoning"] > kappa["pointing"] > kappa["leading"] > 1.0


def test_the_planner_picks_beckoning_for_a_visitor_walking_away(scene1):
    """A visitor walking back, away from its destination, the robot ahead: some decisions
    beckon; the paper's mcts, in the same states, never does. (Measured: 7 of 32 seeds beckon
    since mcts-beckoning turns its arc where no spot is usable, planner/spots.py; 13 of 32
    before, 2 of the first 8.)"""
    v = np.array(scene1.task.human_start, float) + [1.5, 0.0]
    history = np.array([v + [1.2, 0.0], v + [0.6, 0.0], v])
    robot = v + [4.0, 0.0]
    picks = {name: [make_guide(name, scene1, FAST).plan(history, robot, seed=s).behavior.name
                    for s in range(32)] for name in ("mcts", "mcts-beckoning")}
    assert "beckoning" in picks["mcts-beckoning"]
    assert "beckoning" not in picks["mcts"]


@pytest.mark.physics
def test_in_physics_the_robot_turns_to_the_visitor_waves_towards_its_body_and_calls(scene1):
    scene = trial_scene(scene1, DEFAULT_CONFIG)
    plant = make_plant(scene, DEFAULT_CONFIG, kinematic=False)
    executor = BehaviorExecutor(scene, DEFAULT_CONFIG)
    cmd = _Beckon().command(type("Obs", (), {"robot_xy": plant.robot_xy()}))
    execution = executor.start(plant, cmd)
    assert execution.utterance == call_sentence("C") == "Please follow me to board C."
    assert execution.gesturing and execution.aim_xyz is None
    side = plant.gesturing_arm
    visitor, robot = plant.visitor_xy(), plant.robot_xy()
    assert side == ("left" if (visitor - robot)[1] > 0 else "right")  # the visitor's side
    reach: list[float] = []
    raised = 0
    for _ in range(125):  # 2.5 s: the raise (0.6 s), then strokes of 0.5 s
        executor.tick(plant)
        plant.advance()
        bodies = plant.posed_bodies()
        arm = next(a for a in bodies.arms if a.side == side)
        reach.append(float(np.linalg.norm(np.asarray(arm.fingertip_xyz) - arm.shoulder_xyz)))
        raised += pointing_arm(bodies, DEFAULT_CONFIG.perception.raised_angle) is not None
    to_visitor = math.atan2(*(visitor - robot)[::-1])
    assert abs(math.remainder(plant.robot_pose()[2] - to_visitor, math.tau)) < 0.1
    after_raise = np.array(reach[35:])
    assert after_raise.max() - after_raise.min() > 0.1  # the hand drawn in and out [m]
    strokes = np.diff(np.sign(np.diff(after_raise)))
    assert np.count_nonzero(strokes) >= 3  # in, out, in: a wave, not one movement
    assert raised > 100  # the arm stays up through the wave


def test_a_call_is_said_once_and_counts_as_beckoning(scene1):
    loop = ClosedLoop(scene1, 0, config=FAST, kinematic=True)
    guide = _Beckon(FAST)
    for _ in range(3):
        loop.step(guide.command(loop.observe()))
    assert [s for _, s in loop.speech.said] == ["Please follow me to board C."]
    assert loop.plant.gesturing_arm is not None
    assert set(loop.log.trajectory().behavior) == {"beckoning"}


@pytest.mark.parametrize("robot_xy, why", [((0.6, 5.0), "a wall"), ((2.3, 6.0), "the visitor")])
def test_without_room_for_the_arm_it_still_calls_and_beckons(scene1, robot_xy, why):
    """0.6 m from the west wall the arm has no room; 0.8 m from the visitor it would touch
    it: the arms stay down, the call is made, the step is beckoning."""
    plant = KinematicPlant(np.array(robot_xy), np.array(scene1.task.human_start))
    loop = ClosedLoop(scene1, 0, config=FAST, plant=plant)
    loop.step(_Beckon(FAST).command(loop.observe()))
    assert plant.gesturing_arm is None, why
    assert loop.speech.said and loop.speech.said[0][1] == "Please follow me to board C."
    assert set(loop.log.trajectory().behavior) == {"beckoning"}


def test_the_model_visitor_counts_a_call_seen_or_heard():
    assert reactions_of(BECKON).quality is call_quality
    p = DEFAULT_CONFIG.perception

    def percept(seen: bool, heard: str | None) -> Percept:
        return Percept(np.zeros(2), 3.0, seen, seen, heard, None)

    assert call_quality(percept(True, None), p) == 1.0
    assert call_quality(percept(False, "Please follow me to board C."), p) == 1.0
    assert call_quality(percept(False, None), p) == 0.0


def test_the_independent_visitor_called_over_follows_the_robot_to_the_named_board(scene1):
    pytest.importorskip("navground")
    assert reactions_of(BECKON).independent is called_over
    config = TrialConfig()
    start = np.array(scene1.task.human_start)
    robot = start + [2.5, 0.0]
    bodies = ideal_bodies(0.0, robot, start)
    waiting = VISITORS["sfm"](scene1, config, 0)
    waiting.decide(start, RobotCue(robot, config.behaviors["beckoning"], bodies))
    assert waiting.mode == FOLLOWING and waiting.following is not None
    others = [i for i, b in enumerate(scene1.boards) if b.name != "C"]
    for seed in range(6):  # whatever board it meant to see, the call names C
        person = VISITORS["sfm"](scene1, config, seed)
        person.intended = others[seed % len(others)]
        person.decide(start, RobotCue(robot, config.behaviors["beckoning"], bodies,
                                      call_sentence("C")))
        assert scene1.boards[person.intended].name == "C"


def test_visitor_lost_ratio_on_a_built_trajectory(scene1):
    """Four samples: near and in sight; 6 m apart in sight; 2 m apart across the 2-m partition
    at (12, 9.6); near again: lost half the time."""
    visitor = np.array([[3.0, 6.0], [3.0, 6.0], [11.0, 9.6], [5.0, 6.0]])
    robot = np.array([[4.0, 6.0], [9.0, 6.0], [13.0, 9.6], [6.0, 6.5]])
    assert not scene1.layout.line_of_sight(visitor[2], robot[2])
    traj = Trajectory(np.arange(4) * 0.02, visitor, robot, ("leading",) * 4)
    assert visitor_lost(scene1, traj, 5.0).tolist() == [False, True, True, False]
    assert compute_metrics(scene1, traj, 0.02).visitor_lost_ratio == 0.5
    far = DEFAULT_CONFIG.with_overrides(["metrics.lost_distance=7"]).metrics
    assert compute_metrics(scene1, traj, 0.02, far).visitor_lost_ratio == 0.25


@pytest.mark.processes
@pytest.mark.physics
def test_mcts_beckoning_runs_wherever_mcts_does(tmp_path, scene1):
    out = tmp_path / "s.json"
    assert cli.main(["run", "scene1", "--planner", "mcts-beckoning", "--kinematic", "--seed",
                     "1", "--set", "planner.iterations=60", "--summary", str(out)]) == 0
    summary = json.loads(out.read_text())
    assert summary["planner"] == "mcts-beckoning" and summary["success"]
    assert 0.0 <= summary["visitor_lost_ratio"] <= 1.0
    study = tmp_path / "study"
    assert cli.main(["experiment", "--scenes", "scene1", "--planners", "mcts,mcts-beckoning",
                     "--trials", "1", "--kinematic", "--workers", "1", "--no-progress",
                     "--set", "planner.iterations=60", "--out", str(study)]) == 0
    rows = [json.loads(line) for line in (study / "trials.jsonl").read_text().splitlines()]
    assert sorted(r["planner"] for r in rows) == ["mcts", "mcts-beckoning"]
    assert cli.main(["report", str(study)]) == 0
    tables = (study / "tables.md").read_text()
    assert "| scene1 | mcts-beckoning |" in tables and "visitor lost ratio" in tables
    ref = run_trial(scene1, "mcts-beckoning", 1, config=DEFAULT_CONFIG.with_overrides(
        ["planner.iterations=60"]), kinematic=True).summary
    assert ref.success == summary["success"] and ref.decisions == summary["decisions"]

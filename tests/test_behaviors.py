"""Behaviors as named kinds: a registered behavior that only changes numbers runs with no other
code; a new kind needs only its executor; the visitors take a behavior's numbers from the
configuration and react to its kind; a registration never changes a configuration's digest."""

from __future__ import annotations

import numpy as np
import pytest

from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.perception.bodies import ideal_bodies
from guide_sim.trial import execution
from guide_sim.trial.kinds import EXECUTORS
from guide_sim.trial.loop import ClosedLoop, run_trial
from guide_sim.trial.visitors import VISITORS
from guide_sim.visitors.base import RobotCue
from guide_sim.visitors.reactions import REACTIONS
from planner.behaviors import BEHAVIORS, KINDS, LEADING, POINTING, Behavior, BehaviorSet
from planner.guide import Command
from planner.mcts_guide import MCTSPlanner


@pytest.fixture
def hurrying():
    """A behavior that only changes numbers: its record and its registration."""
    b = BEHAVIORS.register("hurrying", Behavior("hurrying", legibility_gain=3.0,
                                                sample_radius=2.6, speed=1.0, kind="drive"))
    yield b
    BEHAVIORS.unregister(b.name)


@pytest.fixture
def waiting_kind():
    """A new way of moving: an executor registered under a new kind (it holds the base where
    it is and says the command's utterance)."""
    started: list[str] = []

    class WaitExecutor:
        def __init__(self, context: execution.ExecutionContext) -> None:
            self.context = context

        def start(self, plant, cmd: Command) -> execution.Execution:
            started.append(cmd.behavior.name)
            plant.drive(np.zeros((0, 2)), 0.0)
            plant.rest_arms()
            plant.look_at(None)
            return execution.Execution(cmd.utterance, None, gesturing=False)

        def tick(self, plant) -> None:
            plant.face(None)

    KINDS.register("wait", "wait")
    EXECUTORS.register("wait", WaitExecutor)
    b = BEHAVIORS.register("waiting", Behavior("waiting", legibility_gain=1.5,
                                               sample_radius=1.5, speed=0.3, kind="wait"))
    yield b, started
    BEHAVIORS.unregister(b.name)
    EXECUTORS.unregister("wait")
    KINDS.unregister("wait")


def test_the_shipped_kinds_each_have_an_executor_and_the_visitors_reactions():
    assert set(EXECUTORS) == set(KINDS) == set(REACTIONS)
    assert (LEADING.kind, POINTING.kind) == ("drive", "drive-then-gesture")
    assert TrialConfig().behaviors["beckoning"].kind == "drive-then-beckon"


def test_a_registration_never_changes_a_configurations_digest():
    """The default behavior set is the built-in one, whatever has been registered since."""
    before = TrialConfig().digest()
    assert before == DEFAULT_CONFIG.digest()
    BEHAVIORS.register("strolling", Behavior("strolling", speed=0.8))
    try:
        assert TrialConfig().digest() == before
        assert "strolling" not in TrialConfig().behaviors
        assert TrialConfig(behaviors=BehaviorSet.registered()).digest() != before
    finally:
        BEHAVIORS.unregister("strolling")
    assert TrialConfig().digest() == before


def test_a_behavior_that_only_changes_numbers_is_one_registration(scene1, hurrying):
    config = TrialConfig(behaviors=BehaviorSet.registered())
    assert list(config.behaviors) == ["leading", "pointing", "beckoning", "hurrying"]
    assert config.with_overrides(["behaviors.hurrying.speed=1.2"]).behaviors[
        "hurrying"].speed == 1.2
    assert config.to_dict()["behaviors"]["hurrying"]["legibility_gain"] == 3.0
    config = config.with_overrides(["planner.iterations=60"])
    guide = MCTSPlanner(scene1.layout, config.planner, config.prediction,
                        behaviors=config.behaviors.all(), cost=config.cost,
                        arrival_radius=scene1.task.arrival_radius)
    loop = ClosedLoop(scene1, 0, config=config, kinematic=True)
    while not loop.done:
        loop.step(guide.command(loop.observe()))
    s = loop.result("all-behaviors").summary
    assert s.config["behaviors"]["hurrying"]["sample_radius"] == 2.6
    assert s.decisions > 0 and s.valid
    assert set(s.behavior_time) <= {"leading", "pointing", "beckoning", "hurrying"}
    assert "hurrying" in s.behavior_time  # searched over and executed as a drive
    mcts = run_trial(scene1, "mcts", 0, config=config, kinematic=True).summary
    assert set(mcts.behavior_time) <= {"leading", "pointing"}  # the paper's two, always


class _Always:
    """A minimal guide that always commands one behavior record, 1 m ahead of the visitor."""

    name = "always"

    def __init__(self, behavior: Behavior) -> None:
        self.behavior = behavior

    def command(self, obs) -> Command:
        return Command(self.behavior, np.asarray(obs.visitor_xy) + [1.0, 0.0],
                       np.asarray(obs.visitor_xy) + [3.0, 0.0], "This way please.")


def _run(scene, config, guide, visitor="model", steps=3):
    loop = ClosedLoop(scene, 0, visitor=visitor, config=config, kinematic=True)
    cues: list[RobotCue] = []
    decide = loop.visitor.decide
    loop.visitor.decide = lambda xy, cue: (cues.append(cue), decide(xy, cue))[1]
    for _ in range(steps):
        loop.step(guide.command(loop.observe()))
    return loop, cues


def test_a_new_kind_is_its_executor_and_the_record(scene1, waiting_kind):
    behavior, started = waiting_kind
    config = TrialConfig(behaviors=BehaviorSet.registered())
    assert config.behaviors["waiting"].kind == "wait"
    loop, cues = _run(scene1, config, _Always(behavior))
    assert started == ["waiting"] * 3
    assert np.allclose(loop.plant.robot_xy(), scene1.task.robot_start)  # it waited
    assert [c.behavior.kind for c in cues] == ["wait"] * 3
    assert loop.speech.said and loop.speech.said[0][1] == "This way please."
    with pytest.raises(ValueError, match="kind"):
        Behavior("flying", kind="fly")  # a kind without an executor is not a kind


def test_the_visitor_takes_the_behavior_from_the_configuration(scene1):
    """A plug-in's Command carries the module's POINTING (xi = 4); the configuration says 8:
    the visitor perceives 8, the ideal (kinematic) arm on the gesture's aim, and a drive kind
    never gestures nor speaks."""
    config = TrialConfig().with_overrides(["behaviors.pointing.legibility_gain=8"])
    _, cues = _run(scene1, config, _Always(POINTING))
    assert {c.behavior.legibility_gain for c in cues} == {8.0}
    assert all(c.aim_xyz is not None and c.bodies.ideal for c in cues)
    loop, cues = _run(scene1, config, _Always(LEADING))
    assert all(c.aim_xyz is None and c.utterance is None for c in cues)
    assert loop.speech.said == []
    unknown = Behavior("mystery", legibility_gain=2.0, speed=1.0)
    with pytest.raises(Exception, match="not a behavior of the configuration"):
        _run(scene1, config, _Always(unknown), steps=1)


def test_the_pedestrian_reacts_by_kind_not_to_anything_that_does_not_gesture(scene1,
                                                                              waiting_kind):
    pytest.importorskip("navground")
    config = TrialConfig(behaviors=BehaviorSet.registered())
    assert waiting_kind[0].name in config.behaviors
    person = VISITORS["sfm"](scene1, config, 0)
    start = np.array(scene1.task.human_start)
    bodies = ideal_bodies(0.0, start + [2.0, 0.0], start)
    person.decide(start, RobotCue(start + [2.0, 0.0], config.behaviors["waiting"], bodies))
    assert person.following is None, "a waiting robot is not a leader"
    person.decide(start, RobotCue(start + [2.0, 0.0], config.behaviors["leading"], bodies))
    assert person.following is not None

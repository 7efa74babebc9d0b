"""Behaviors as named kinds: a registered behavior that only changes numbers runs with no other
code; a new kind needs only its executor and its declaration; the visitors take a behavior's
numbers from the configuration and react to its kind; a registration never changes a
configuration's digest."""

from __future__ import annotations

import numpy as np
import pytest

from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.perception.bodies import ideal_bodies
from guide_sim.sim.arm.point_at import PointAt
from guide_sim.trial import execution
from guide_sim.trial.kinds import executor_of
from guide_sim.trial.loop import ClosedLoop, run_trial
from guide_sim.trial.visitors import VISITORS
from guide_sim.visitors.base import RobotCue
from guide_sim.visitors.reactions import REACTIONS, reactions_of
from planner.behaviors import (
    BEHAVIORS,
    KINDS,
    LEADING,
    POINTING,
    Behavior,
    BehaviorSet,
    ExecutionKind,
)
from planner.guide import Command
from planner.mcts_guide import MCTSPlanner


@pytest.fixture
def hurrying():
    """A behavior that only changes numbers: its record and its registration."""
    b = BEHAVIORS.register("hurrying", Behavior("hurrying", legibility_gain=3.0,
                                                sample_radius=2.6, speed=1.0, kind="drive"))
    yield b
    BEHAVIORS.unregister(b.name)


STARTED: list[str] = []
"""The behaviors WaitExecutor started, in order (cleared by the fixture)."""


class WaitExecutor:
    """A new way of moving (kind ``wait``): it holds the base where it is and says the
    command's utterance."""

    def __init__(self, context: execution.ExecutionContext) -> None:
        self.context = context

    def start(self, plant, cmd: Command) -> execution.Execution:
        STARTED.append(cmd.behavior.name)
        plant.drive(np.zeros((0, 2)), 0.0)
        plant.rest_arms()
        plant.look_at(None)
        return execution.Execution(cmd.utterance, None, gesturing=False)

    def tick(self, plant) -> None:
        plant.face(None)


class StandAndPointExecutor:
    """A kind built from an existing motion (kind ``stand-and-point``): the base stops where
    it stands, points at the command's target with the left arm (PointAt, pointing's motion)
    and says the command's utterance."""

    def __init__(self, context: execution.ExecutionContext) -> None:
        self.context = context

    def start(self, plant, cmd: Command) -> execution.Execution:
        plant.drive(np.zeros((0, 2)), 0.0)
        aim = self.context.gesture_target(cmd.point_at_xy)
        plant.gesture("left", PointAt(aim))
        return execution.Execution(cmd.utterance, aim, gesturing=True, arm=True)

    def tick(self, plant) -> None:
        plant.face(None)


@pytest.fixture
def waiting_kind():
    """A new kind declared whole (its executor by entry point; a set of reactions that is not
    listed: a waiting robot is seen, and leads nobody) and a behavior of it."""
    STARTED.clear()
    KINDS.register("wait", ExecutionKind("wait", "tests.test_behaviors:WaitExecutor",
                                         reactions="none"))
    b = BEHAVIORS.register("waiting", Behavior("waiting", legibility_gain=1.5,
                                               sample_radius=1.5, speed=0.3, kind="wait"))
    yield b, STARTED
    BEHAVIORS.unregister(b.name)
    KINDS.unregister("wait")


def test_the_shipped_kinds_each_have_an_executor_and_the_visitors_reactions():
    for name in KINDS.builtin():
        kind = KINDS[name]
        assert kind.name == name and callable(executor_of(name))
        assert kind.reactions in REACTIONS
        assert reactions_of(name) is REACTIONS[kind.reactions]
    assert set(REACTIONS) == {KINDS[n].reactions for n in KINDS.builtin()}
    assert (LEADING.kind, POINTING.kind) == ("drive", "drive-then-gesture")
    assert TrialConfig().behaviors["beckoning"].kind == "drive-then-beckon"
    assert [(KINDS[n].gestures, KINDS[n].shows_way) for n in KINDS.builtin()] == [
        (False, False), (True, True), (True, False)]


def test_a_kind_built_from_an_existing_motion_is_its_executor_and_its_declaration(scene1):
    """The executor (this module's StandAndPointExecutor) and the kind's declaration, which
    names pointing's reactions and what the planner reads of it: nothing else."""
    KINDS.register("stand-and-point", ExecutionKind(
        "stand-and-point", "tests.test_behaviors:StandAndPointExecutor", reactions="shown",
        gestures=True, shows_way=True))
    showing = Behavior("showing", legibility_gain=4.0, sample_radius=2.2, speed=0.6,
                       kind="stand-and-point", clearance=1.0)
    BEHAVIORS.register("showing", showing)
    try:
        config = TrialConfig(behaviors=BehaviorSet.registered())
        loop, cues = _run(scene1, config, _Always(showing), steps=2)
        assert loop.plant.gesturing_arm == "left"
        assert np.allclose(loop.plant.robot_xy(), scene1.task.robot_start)  # it stood
        assert all(c.aim_xyz is not None for c in cues)
        assert loop.speech.said and loop.speech.said[0][1] == "This way please."
        assert reactions_of("stand-and-point") is REACTIONS["shown"]
    finally:
        BEHAVIORS.unregister("showing")
        KINDS.unregister("stand-and-point")


def test_an_unknown_kind_or_an_executor_that_cannot_be_imported_is_one_line():
    with pytest.raises(GuideSimError, match="unknown 'fly'"):
        executor_of("fly")
    KINDS.register("broken", ExecutionKind("broken", "tests.no_such_module:Executor",
                                           reactions="no-such-set"))
    try:
        with pytest.raises(GuideSimError, match=r"tests\.no_such_module:Executor"):
            executor_of("broken")
        assert reactions_of("broken").independent is None  # an unlisted set: undeclared
    finally:
        KINDS.unregister("broken")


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


def test_a_new_kind_is_its_executor_and_its_declaration(scene1, waiting_kind):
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

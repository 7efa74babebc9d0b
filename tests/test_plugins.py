"""Guide plug-ins (--planner package.module:Class): loading, refusals, the shipped example guide
end to end, and plug-ins in a study next to the built-in guides."""

from __future__ import annotations

import json
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from guide_sim import cli
from guide_sim.study.runner import ExperimentConfig, run_experiment
from guide_sim.study.store import TRIALS_FILE, read_trials, trajectory_name
from guide_sim.trial.config import DEFAULT_CONFIG
from guide_sim.trial.guides import check_guide, file_safe, load_plugin, make_guide
from guide_sim.trial.loop import TrialHooks, run_trial
from guide_sim.trial.results import Trajectory
from planner.cost import GuidingMap
from planner.guide import Observation
from planner.mcts_guide import pointing_cue

EXAMPLE = "guide_sim.examples.next_turn:NextTurnGuide"

HEADER = """
import numpy as np
from planner.behaviors import LEADING
from planner.guide import Command
"""

MODULES = {
    "pg_good": """
class StandStill:
    name = "stand-still"
    def __init__(self, layout):
        self.layout = layout
    def command(self, obs):
        said = f"{type(self.layout).__name__} {self.layout.size} {self.layout.goal_names}"
        return Command(LEADING, np.asarray(obs.robot_xy, float), utterance=said)

class FromScene:
    name = "from-scene"
    def __init__(self, scene_name, config):
        self.scene_name, self.config = scene_name, config
    @classmethod
    def from_scene(cls, scene, config):
        return cls(scene.name, config)
    def command(self, obs):
        return Command(LEADING, np.asarray(obs.robot_xy, float),
                       utterance=f"{self.scene_name} {self.config.digest()}")

class Unnamed:
    name: str  # declared, but the constructor forgets it
    def __init__(self, layout):
        pass
    def command(self, obs):
        return Command(LEADING, np.asarray(obs.robot_xy, float))

class NoCommand:
    name = "x"
    def __init__(self, layout):
        pass

class NoArgCommand:
    name = "x"
    def __init__(self, layout):
        pass
    def command(self):
        pass

class NoName:
    def __init__(self, layout):
        pass
    def command(self, obs):
        pass

class NumberName:
    name = 3
    def __init__(self, layout):
        pass
    def command(self, obs):
        pass

class NoLayout:
    name = "x"
    def __init__(self):
        pass
    def command(self, obs):
        pass

class MethodFromScene:
    name = "x"
    def from_scene(self, scene, config):
        pass
    def command(self, obs):
        pass

NOT_A_CLASS = 3
""",
    "pg_broken": """
raise RuntimeError("the plug-in's own bug")
""",
}


@pytest.fixture(scope="module")
def plugin_dir(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("plugins")
    for name, body in MODULES.items():
        (d / f"{name}.py").write_text(HEADER + textwrap.dedent(body))
    return d


@pytest.fixture
def in_plugin_dir(plugin_dir: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    """The plug-ins in the current directory only (not on sys.path): found as `python -m`
    would find them."""
    monkeypatch.chdir(plugin_dir)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(plugin_dir))])
    load_plugin.cache_clear()
    yield plugin_dir
    load_plugin.cache_clear()


def _obs(scene1) -> Observation:
    robot = np.array(scene1.task.robot_start, float)
    return Observation(0.0, np.array([scene1.task.human_start] * 3, float), robot, 7)


def test_a_plugin_in_the_current_directory_is_built_with_the_layout(in_plugin_dir, scene1):
    assert check_guide("pg_good:StandStill") == "pg_good:StandStill"
    assert load_plugin("pg_good:StandStill").source == str(in_plugin_dir / "pg_good.py")
    guide = make_guide("pg_good:StandStill", scene1, DEFAULT_CONFIG)
    try:
        assert guide.name == "stand-still"
        cmd = guide.command(_obs(scene1))
    finally:
        guide.close()
    layout = scene1.layout
    assert cmd.utterance == f"Layout {layout.size} {layout.goal_names}"
    assert cmd.behavior is DEFAULT_CONFIG.behaviors.leading  # the trial's own record
    np.testing.assert_array_equal(cmd.target_xy, scene1.task.robot_start)


def test_from_scene_gets_the_scene_and_the_configuration(in_plugin_dir, scene1):
    guide = make_guide("pg_good:FromScene", scene1, DEFAULT_CONFIG)
    try:
        assert guide.command(_obs(scene1)).utterance == f"scene1 {DEFAULT_CONFIG.digest()}"
    finally:
        guide.close()


@pytest.mark.parametrize("spec, missing", [
    ("pg_nosuch:Guide", "cannot import pg_nosuch (ModuleNotFoundError"),
    ("pg_broken:Guide", "cannot import pg_broken (RuntimeError: the plug-in's own bug)"),
    ("pg_good:Missing", "module pg_good has no Missing"),
    ("pg_good:NOT_A_CLASS", "NOT_A_CLASS is not a class"),
    ("pg_good:NoCommand", "not a Guide: no method command(obs) -> Command"),
    ("pg_good:NoArgCommand", "not a Guide: command must take one argument, the Observation"),
    ("pg_good:NoName", "not a Guide: no attribute name (a str)"),
    ("pg_good:NumberName", "not a Guide: name is a int, not a str"),
    ("pg_good:NoLayout", "not a Guide: the constructor must take the layout: Class(layout)"),
    ("pg_good:MethodFromScene", "from_scene must be a classmethod"),
    ("pg_good:", "a plug-in is named package.module:Class"),
    ("pg-good:StandStill", "a plug-in is named package.module:Class"),
    ("nope", "unknown 'nope' (choose mcts, mcts-beckoning, mcts-leading, apf, or a plug-in"),
])
def test_run_refuses_a_plugin_naming_it_and_what_is_missing(
        in_plugin_dir, capsys: pytest.CaptureFixture[str], spec: str, missing: str) -> None:
    summary = in_plugin_dir / "s.json"
    argv = ["run", "scene1", "--kinematic", "--planner", spec, "--summary", str(summary)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and missing in err[0], err
    if spec != "nope":
        assert err[0].startswith(f"guide-sim: error: --planner: {spec!r}: "), err
    assert not summary.exists()


def test_a_guide_that_never_sets_its_name_is_refused_when_built(
        in_plugin_dir, capsys: pytest.CaptureFixture[str]) -> None:
    assert cli.main(["run", "scene1", "--kinematic", "--planner", "pg_good:Unnamed"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "the built guide has no attribute name" in err[0]


@pytest.mark.processes
def test_experiment_refuses_a_bad_plugin_before_writing_anything(
        in_plugin_dir, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "study"
    argv = ["experiment", "--scenes", "scene1", "--planners", "apf,pg_good:NoCommand",
            "--trials", "1", "--workers", "1", "--out", str(out), "--kinematic",
            "--no-progress"]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--planners: 'pg_good:NoCommand': not a Guide" in err[0]
    assert not out.exists()


@pytest.mark.physics
def test_the_example_guide_points_at_the_next_turn_every_step(scene1, tmp_path: Path):
    decisions = []
    hooks = TrialHooks(on_decision=lambda plant, cmd, history, ms: decisions.append(
        (cmd, history[-1].copy())))
    result = run_trial(scene1, EXAMPLE, 0, kinematic=True, hooks=hooks)
    s = result.summary
    assert s.planner == EXAMPLE and set(s.behavior_time) == {"pointing"}
    guiding = GuidingMap(scene1.layout)
    room = 0
    for cmd, visitor in decisions:
        expected, said = pointing_cue(scene1.layout, guiding.target_path(visitor, 1.2), visitor)
        np.testing.assert_array_equal(cmd.point_at_xy, expected)
        assert cmd.utterance == said and cmd.behavior.kind == "drive-then-gesture"
        room += scene1.layout.lookup(scene1.layout.clearance, cmd.target_xy) >= 1.0
    assert room >= 0.9 * len(decisions)  # it stands where an arm has room
    assert s.utterances >= 1 and s.success
    summary = tmp_path / "s.json"
    argv = ["run", "scene1", "--kinematic", "--planner", EXAMPLE, "--summary", str(summary)]
    assert cli.main(argv) == 0
    line = json.loads(summary.read_text())
    assert line["planner"] == EXAMPLE and line["decisions"] == s.decisions


def test_the_example_guide_takes_its_behavior_from_the_trials_configuration(scene1, tmp_path):
    """One owner per fact: with ``--set behaviors.pointing.*`` the example points with the
    trial's record (a copy of the default would be refused at the plug-in boundary), stands
    where the configured clearance has room, and samples its path at the configured step."""
    config = DEFAULT_CONFIG.with_overrides(["behaviors.pointing.clearance=1.3",
                                            "behaviors.pointing.speed=0.5",
                                            "prediction.motion.t_per_step=2.0"])
    from guide_sim.examples.next_turn import NextTurnGuide

    guide = NextTurnGuide.from_scene(scene1, config)
    start = np.array(scene1.task.human_start, float)
    cmd = guide.command(Observation(0.0, start[None, :], np.array(scene1.task.robot_start), 0))
    motion = config.prediction.motion
    assert guide.spacing == pytest.approx(motion.nominal_speed * 2.0)  # the configured step
    assert cmd.behavior == config.behaviors["pointing"] != DEFAULT_CONFIG.behaviors["pointing"]
    layout = scene1.layout
    assert layout.lookup(layout.clearance, cmd.target_xy) >= 1.3
    summary = tmp_path / "s.json"
    argv = ["run", "scene1", "--kinematic", "--planner", EXAMPLE, "--set",
            "behaviors.pointing.clearance=1.3", "--summary", str(summary)]
    assert cli.main(argv) == 0
    line = json.loads(summary.read_text())
    assert line["valid"] and set(line["behavior_time"]) == {"pointing"}


@pytest.mark.physics
def test_plugins_run_in_a_study_with_paired_seeds_and_tables(
        plugin_dir: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The example guide (shipped in the package) and a plug-in from a directory the
    caller put on sys.path: the worker processes must import both."""
    monkeypatch.syspath_prepend(str(plugin_dir))
    out = tmp_path / "study"
    planners = ("apf", EXAMPLE, "pg_good:StandStill")
    run_experiment(ExperimentConfig(scenes=("scene1",), planners=planners, trials=2,
                                    workers=2, out=str(out), kinematic=True, progress=False))
    rows = read_trials(out / TRIALS_FILE)
    assert sorted((r["planner"], r["seed"]) for r in rows) == sorted(
        (p, k) for p in planners for k in (0, 1))
    for r in rows:
        name = trajectory_name("scene1", r["planner"], r["seed"], "model", True,
                               r.get("config_digest"))
        assert ":" not in name and file_safe(r["planner"]) in name
        traj = Trajectory.load(str(out / "trajectories" / name))
        assert traj.t[-1] == pytest.approx(r["sim_time"])
    by = {(r["planner"], r["seed"]): r for r in rows}
    for k in (0, 1):  # the same trial as a single run with the same seed
        ref = run_trial(_scene1(), EXAMPLE, k, kinematic=True).summary
        assert by[EXAMPLE, k]["arrival_time"] == ref.arrival_time
    tables = (out / "tables.md").read_text()
    table1 = tables[tables.index("### Table I"):tables.index("### Table II")]
    order = [line.split("|")[2].strip() for line in table1.splitlines()
             if line.startswith("| scene1 |")]
    assert order == ["apf", EXAMPLE, "pg_good:StandStill"]
    assert f"| scene1 | {EXAMPLE} - apf | ambiguity_ratio | 2 |" in tables


def _scene1():
    from guide_sim.scene import load_scene

    return load_scene("scene1")

"""Guide plug-ins (--planner package.module:Class): loading, refusals, the shipped example guide
end to end, and plug-ins in a study next to the built-in guides."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from guide_sim import cli
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.study.runner import ExperimentConfig, run_experiment
from guide_sim.study.store import TRIALS_FILE, read_trials, trajectory_name
from guide_sim.summary.results import Trajectory
from guide_sim.trial.guides import check_guide, file_safe, load_plugin, make_guide
from guide_sim.trial.loop import TrialHooks, run_trial
from planner.cost import GuidingMap
from planner.guide import Observation
from planner.mcts_guide import pointing_cue
from tests.hostile import (
    GOOD,
    assert_refused,
    children_of,
    gone,
    guarded,
    listing,
    one_line,
    popen_cli,
    run_cli,
    scene_workdir,
)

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
    # Hostile plug-ins: each misbehaves in its first command(), then stands still.
    "pg_hostile": """
import os, signal, sys, time

def _note(name):  # the pid as guide-sim sees it (/proc is the outer one in a namespace)
    with open(os.path.join(os.path.dirname(__file__), name), "w") as f:
        f.write(os.readlink("/proc/self"))

class _Once:
    name = "hostile"
    def __init__(self, layout):
        self.done = False
    def command(self, obs):
        if not self.done:
            self.done = True
            self.misbehave()
        return Command(LEADING, np.asarray(obs.robot_xy, float))

class ForkSleep(_Once):
    def misbehave(self):
        if os.fork() == 0:
            _note("fork_sleep.pid")
            time.sleep(1000)
            os._exit(0)
        time.sleep(0.2)

class Daemon(_Once):
    def misbehave(self):
        if os.fork() == 0:
            os.setsid()
            if os.fork() == 0:
                _note("daemon.pid")
                time.sleep(1000)
            os._exit(0)
        time.sleep(0.2)

class KillParent(_Once):
    def misbehave(self):
        os.kill(os.getppid(), signal.SIGKILL)

class TermParent(_Once):
    def misbehave(self):
        os.kill(os.getppid(), signal.SIGTERM)

class KillGroup(_Once):
    def misbehave(self):
        os.killpg(0, signal.SIGKILL)

class HugePlan(_Once):
    def misbehave(self):
        pass
    def command(self, obs):
        from planner.guide import PlanSummary
        path = np.zeros((100_001, 2))
        plan = PlanSummary(("leading",), path, path[:2], path[:2], 0.0, 0, False)
        return Command(LEADING, np.asarray(obs.robot_xy, float), plan=plan)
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
    ("nope", "unknown 'nope' (choose mcts, mcts-beckoning, mcts-leading, mcts-adaptive, apf, "
             "or a plug-in"),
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


@pytest.mark.processes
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


# --- hostile: plug-ins beside, behind or shadowing guide-sim's own modules --------------------

@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """An empty current directory; the test checks that nothing appears in it."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _sub(old: str, new: str) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new)


PLUGIN = """
import numpy as np
from planner.behaviors import LEADING
from planner.guide import Command


class G:
    name = "g"

    def __init__(self, layout):
        pass

    def command(self, obs):
        return Command(LEADING, np.asarray(obs.robot_xy, float) + 0.5)
"""


@pytest.mark.parametrize("shadow", ["planner.py", "guide_sim.py", "planner/__init__.py"])
@pytest.mark.processes
@pytest.mark.hostile
def test_a_study_with_a_plugin_beside_a_module_named_like_guide_sims_own(workdir, shadow):
    """The study found its plug-in in the current directory; a planner.py (or guide_sim.py,
    or a planner/ package) there must not hide guide-sim's own packages in the worker
    processes (they died with a traceback: 'planner' is not a package)."""
    (workdir / "S.toml").write_text(_sub("time_limit = 90.0", "time_limit = 3.0"))
    (workdir / "my_guides.py").write_text(PLUGIN)
    (workdir / shadow).parent.mkdir(exist_ok=True)
    (workdir / shadow).write_text("raise ImportError('not the project module')\n")
    script = Path(sys.executable).parent / "guide-sim"  # as a user runs it: not python -m
    proc = subprocess.run([str(script), "experiment", "--kinematic", "--scenes", "S.toml",
                           "--planners", "apf,my_guides:G", "--trials", "1", "--workers", "1",
                           "--out", "o", "--no-progress"], cwd=workdir, env=os.environ,
                          capture_output=True, text=True, timeout=300)
    err = proc.stderr
    assert proc.returncode == 0 and "Traceback" not in err, err
    rows = [json.loads(x) for x in (workdir / "o" / "trials.jsonl").read_text().splitlines()]
    assert sorted(r["planner"] for r in rows) == ["apf", "my_guides:G"]


# --- hostile: plug-ins that misbehave behind the boundary -------------------------------------

SHORT = GOOD.replace("time_limit = 90.0", "time_limit = 3.0")


MISBEHAVING_HEADER = """
import os, signal, sys, time
from dataclasses import replace
import numpy as np
from planner.behaviors import LEADING, POINTING, Behavior
from planner.guide import Command, PlanSummary
"""


def _guide(body: str, ctor: str = "def __init__(self, layout): pass") -> str:
    return (f"class G:\n    name = 'g'\n    {ctor}\n    def command(self, obs):\n"
            + textwrap.indent(textwrap.dedent(body).strip(), " " * 8) + "\n")


HERE = "np.asarray(obs.robot_xy, float)"


PLUGINS = {
    # module -> (source, what the one line says)
    "p_str": (_guide("return 'leading'"), "returned a str, not a planner.guide.Command"),
    "p_none": (_guide("return None"), "returned None"),
    "p_tuple": (_guide(f"return (LEADING, {HERE})"), "returned a tuple"),
    "p_shape5": (_guide("return Command(LEADING, np.zeros(5))"),
                 "target_xy has shape (5,), expected (2,)"),
    "p_shape22": (_guide("return Command(LEADING, np.zeros((2, 2)))"),
                  "target_xy has shape (2, 2)"),
    "p_here": (_guide("return Command('leading', 'here')"), "behavior is a str"),
    "p_strtarget": (_guide("return Command(LEADING, 'here')"), "target_xy is a str"),
    "p_strlist": (_guide("return Command(LEADING, ['1', '2'])"), "target_xy is a list"),
    "p_complex": (_guide("return Command(LEADING, np.array([1 + 2j, 3]))"),
                  "target_xy is a ndarray of complex128"),
    "p_bool": (_guide("return Command(LEADING, np.array([True, False]))"),
               "target_xy is an array of booleans"),
    "p_nan": (_guide("return Command(LEADING, np.array([np.nan, np.nan]))"),
              "target_xy is not finite"),
    "p_inf": (_guide("return Command(LEADING, np.array([np.inf, 1.0]))"),
              "target_xy is not finite"),
    "p_far": (_guide("return Command(LEADING, np.array([1e300, 1.0]))"), "more than 10000 m"),
    "p_point_nan": (_guide(f"return Command(POINTING, {HERE}, np.array([np.nan, 1.0]))"),
                    "point_at_xy is not finite"),
    "p_fast": (_guide(f"return Command(replace(LEADING, speed=1e6), {HERE})"),
               "speed=1000000.0: accepted: a number in (0, 5] m/s"),
    "p_fast2": (_guide(f"return Command(replace(POINTING, speed=1.6), {HERE})"),
                "speed 1.6 m/s is outside (0, 1.5]"),
    "p_zero_speed": (_guide(f"return Command(replace(LEADING, speed=0.0), {HERE})"),
                     "speed=0.0: accepted"),
    "p_nan_speed": (_guide(f"return Command(replace(LEADING, speed=float('nan')), {HERE})"),
                    "speed=nan: accepted"),
    "p_unknown": (_guide(f"return Command(Behavior('waving', 2.0, 1.0, 1.0), {HERE})"),
                  "'waving' is not one of the trial's behaviors"),
    "p_gestures": (_guide(f"return Command(replace(LEADING, kind='drive-then-gesture'), {HERE})"),
                   "kind is 'drive-then-gesture', the trial's leading behavior has 'drive'"),
    "p_xi": (_guide(f"return Command(replace(LEADING, legibility_gain=50.0), {HERE})"),
             "legibility_gain is 50.0"),
    "p_utter_int": (_guide(f"return Command(LEADING, {HERE}, utterance=3)"),
                    "utterance is a int"),
    "p_utter_nl": (_guide(f"return Command(LEADING, {HERE}, utterance='a\\nb')"),
                   "utterance is not one printable line"),
    "p_utter_long": (_guide(f"return Command(LEADING, {HERE}, utterance='x' * 10000)"),
                     "longer than 500 characters"),
    "p_plan_str": (_guide(f"return Command(LEADING, {HERE}, plan='plan')"), "plan is a str"),
    "p_plan_bad": (_guide(f"""
        p = np.zeros((2, 2))
        plan = PlanSummary(('leading',), p, p, 1.0, p, -1, False)
        return Command(LEADING, {HERE}, plan=plan)"""), "plan.iterations"),
    "p_plan_nan": (_guide(f"""
        p = np.full((2, 2), np.nan)
        plan = PlanSummary(('leading',), p, p, 1.0, p, 3, False)
        return Command(LEADING, {HERE}, plan=plan)"""), "plan.robot_path is not finite"),
    "p_raise": (_guide("raise ValueError('the plug-in\\'s own bug')"),
                "raised ValueError: the plug-in's own bug"),
    "p_recursion": (_guide("return self.command(obs)"), "raised RecursionError"),
    "p_kbd": (_guide("raise KeyboardInterrupt"), "raised KeyboardInterrupt"),
    "p_exit0": (_guide("sys.exit(0)"), "called sys.exit(0)"),
    "p_exit3": (_guide("sys.exit(3)"), "called sys.exit(3)"),
    "p_osexit": (_guide("os._exit(0)"), "ended the plug-in's process (exit status 0)"),
    "p_kill": (_guide("os.kill(os.getpid(), signal.SIGKILL)"), "killed by SIGKILL"),
    "p_later": (_guide("""
        self.n = getattr(self, 'n', 0) + 1
        if self.n > 2:
            raise RuntimeError('tired')
        return Command(LEADING, np.asarray(obs.robot_xy, float))"""),
                "command() at t = 2.00 s raised RuntimeError: tired"),
    "p_sleep": (_guide("time.sleep(1000)"), "took longer than 1 s, the plug-in time limit"),
    "p_spin": (_guide("while True: pass"), "took longer than 1 s"),
    "p_ctor": (_guide("pass", "def __init__(self, layout): raise OSError('no')"),
               "its constructor raised OSError: no"),
    "p_ctor_exit": (_guide("pass", "def __init__(self, layout): sys.exit(0)"),
                    "its constructor called sys.exit(0)"),
    "p_from_scene": (_guide("pass", "@classmethod\n    def from_scene(cls, scene, config): "
                                    "raise RuntimeError('no scene for me')"),
                     "from_scene raised RuntimeError: no scene for me"),
    "p_ctor_sleep": (_guide("pass", "def __init__(self, layout): time.sleep(1000)"),
                     "building it took longer than 1 s"),
    "p_import_exit": ("sys.exit(0)\n" + _guide("pass"), "cannot import p_import_exit "
                                                        "(called sys.exit(0))"),
    "p_import_osexit": ("os._exit(0)\n" + _guide("pass"),
                        "importing it ended the plug-in's process (exit status 0)"),
    "p_import_kbd": ("raise KeyboardInterrupt\n" + _guide("pass"),
                     "cannot import p_import_kbd (KeyboardInterrupt)"),
    "p_import_sleep": ("time.sleep(1000)\n" + _guide("pass"),
                       "importing it took longer than 1 s"),
    "p_getattr": ("def __getattr__(k):\n    raise ValueError('no ' + k)\n",
                  "checking it raised ValueError: no G"),
    "p_name_raises": ("class G:\n    @property\n    def name(self):\n"
                      "        raise RuntimeError('nameless')\n"
                      "    def __init__(self, layout): pass\n    def command(self, obs): pass\n",
                      "its attribute name raised RuntimeError: nameless"),
    "p_name_int": ("class G:\n    name: str\n    def __init__(self, layout): self.name = 3\n"
                   "    def command(self, obs): pass\n", "the built guide has no attribute name"),
    "p_good": (_guide(f"return Command(LEADING, {HERE} + 0.5)"), None),
}


@pytest.fixture
def plugins(tmp_path, monkeypatch):
    """The plug-ins in the current directory (not on sys.path: found as `python -m` would)."""
    d = tmp_path / "pl"
    d.mkdir()
    for name, (body, _) in PLUGINS.items():
        (d / f"{name}.py").write_text(MISBEHAVING_HEADER + body)
    (d / "S.toml").write_text(SHORT)
    monkeypatch.chdir(d)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(d))])
    load_plugin.cache_clear()
    yield d
    load_plugin.cache_clear()


BAD_PLUGINS = [k for k, (_, needle) in PLUGINS.items() if needle]


@pytest.mark.parametrize("module", BAD_PLUGINS)
@pytest.mark.processes
@pytest.mark.hostile
def test_a_misbehaving_plugin_is_one_line_naming_it(plugins, module):
    """P02-P27, P39, P41, P43: whatever a plug-in does, the run ends with one line naming it
    and what was wrong, exit 2, nothing written; no process of it survives."""
    before, children = listing(plugins), set(children_of(os.getpid()))
    code, out, err = guarded(["run", "S.toml", "--kinematic", "--planner", f"{module}:G",
                              "--summary", "s.json", "--plugin-timeout", "1"])
    line = assert_refused(code, err, f"{module}:G", PLUGINS[module][1])
    assert len(line) < 500, line
    assert out == "" and listing(plugins) == before
    assert set(children_of(os.getpid())) <= children


@pytest.mark.hostile
def test_a_good_plugin_still_runs_and_its_source_is_an_input(plugins):
    code, _out, err = run_cli(["run", "S.toml", "--kinematic", "--planner", "p_good:G",
                              "--summary", "s.json"])
    assert code == 0, err
    assert json.loads((plugins / "s.json").read_text())["planner"] == "p_good:G"
    before = (plugins / "p_good.py").read_text()
    assert_refused(*run_cli(["run", "S.toml", "--kinematic", "--planner", "p_good:G",
                             "--summary", "p_good.py"])[::2], "p_good.py", "input")  # X15
    assert (plugins / "p_good.py").read_text() == before


@pytest.mark.hostile
def test_a_module_hidden_by_a_package_of_the_same_name_says_so(plugins):
    """P28: ./planner.py is hidden by guide-sim's own package planner."""
    (plugins / "planner.py").write_text(MISBEHAVING_HEADER + _guide("pass"))
    code, _, err = run_cli(["run", "S.toml", "--kinematic", "--planner", "planner:G"])
    assert_refused(code, err, "module planner has no G", "hides planner.py",
                   "rename your module")


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "1e9", "x"])
@pytest.mark.hostile
def test_plugin_timeout_out_of_range_is_refused(plugins, value):
    for cmd in (["run", "S.toml", "--kinematic", "--planner", "p_good:G"],
                ["experiment", "--kinematic", "--scenes", "S.toml", "--planners", "p_good:G",
                 "--trials", "1", "--out", "o"]):
        assert_refused(*run_cli([*cmd, "--plugin-timeout", value])[::2], "--plugin-timeout")
    assert not (plugins / "o").exists()


@pytest.mark.parametrize("module", ["p_exit0", "p_osexit", "p_raise", "p_fast", "p_sleep",
                                    "p_import_exit"])
@pytest.mark.processes
@pytest.mark.hostile
def test_a_study_with_a_failing_plugin_is_not_a_success(plugins, module):
    """P41, P21b, P39: the other planners' trials are recorded, the plug-in's are not, and the
    study ends with one line and exit 2 (never "0 trials" and exit 0)."""
    argv = ["experiment", "--kinematic", "--scenes", "S.toml", "--planners", f"apf,{module}:G",
            "--trials", "2", "--workers", "1", "--out", "o", "--no-progress",
            "--plugin-timeout", "1"]
    code, _, err = guarded(argv, 120)
    assert_refused(code, err, f"{module}:G")
    if module == "p_import_exit":  # refused before anything runs
        assert not (plugins / "o").exists()
        return
    rows = [json.loads(x) for x in (plugins / "o" / TRIALS_FILE).read_text().splitlines()]
    assert sorted((r["planner"], r["seed"]) for r in rows) == [("apf", 0), ("apf", 1)]
    assert "not recorded" in err


# --- hostile: plug-ins that end or block a real process ---------------------------------------


@pytest.fixture
def tmpdir_workdir(tmp_path):
    return scene_workdir(tmp_path, SHORT)


ENDING_PLUGIN = """
import os, sys, time
import numpy as np
from planner.behaviors import LEADING
from planner.guide import Command

class Exit:
    name = "exit"
    def __init__(self, layout):
        pass
    def command(self, obs):
        os._exit(0)

class Sleep:
    name = "sleep"
    def __init__(self, layout):
        pass
    def command(self, obs):
        time.sleep(1000)
"""


@pytest.mark.parametrize(("cls", "needle"), [("Exit", "ended the plug-in's process"),
                                              ("Sleep", "took longer than 1 s")])
@pytest.mark.processes
@pytest.mark.hostile
def test_a_plugin_cannot_end_or_hang_a_real_run(tmpdir_workdir, cls, needle):
    """P19, P14: a real `guide-sim run` exits 2 with one line, its plug-in's process gone."""
    (tmpdir_workdir / "pp.py").write_text(ENDING_PLUGIN)
    proc = popen_cli(["run", "S.toml", "--kinematic", "--planner", f"pp:{cls}", "--summary",
                   "s.json", "--plugin-timeout", "1"], tmpdir_workdir)
    one_line(proc, 2, f"pp:{cls}", needle)
    assert not (tmpdir_workdir / "s.json").exists()


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
@pytest.mark.processes
@pytest.mark.hostile
def test_a_signal_while_a_plugin_blocks_stops_the_run_and_its_process(tmpdir_workdir, sig):
    """The plug-in's process ignores the signal (it is guide-sim's); guide-sim stops it."""
    (tmpdir_workdir / "pp.py").write_text(ENDING_PLUGIN)
    proc = popen_cli(["run", "S.toml", "--kinematic", "--planner", "pp:Sleep", "--summary",
                   "s.json", "--plugin-timeout", "600"], tmpdir_workdir)
    deadline = time.monotonic() + 60
    while not children_of(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(2.0)  # past the check of the import: the trial's plug-in process blocks
    hosts = children_of(proc.pid)
    assert hosts, proc.communicate()
    os.killpg(proc.pid, sig)  # the whole group, as a terminal or a service manager does
    one_line(proc, 130 if sig == signal.SIGINT else 128 + sig, timeout=60)
    assert gone(hosts)
    assert not (tmpdir_workdir / "s.json").exists()


# --- hostile plug-ins: nothing they start outlives them, guide-sim is out of their reach ----


@pytest.fixture(params=["namespace", "no-namespace"])
def isolation(request, monkeypatch: pytest.MonkeyPatch) -> str:
    """Both ways a plug-in's host runs: in a PID namespace of its own, and as a subreaper
    where the kernel makes none."""
    if request.param == "no-namespace":
        from guide_sim.common import processes

        monkeypatch.setattr(processes, "enter_pid_namespace", lambda: False)
    return request.param


def _left(plugin_dir: Path, name: str) -> int | None:
    """The pid a plug-in's process noted, if that process still runs."""
    from guide_sim.common.processes import pid_alive

    note = plugin_dir / name
    if not note.exists():
        return None
    pid = int(note.read_text())
    note.unlink()
    for _ in range(100):  # killed processes are reaped by their new parent
        if not pid_alive(pid) or Path(f"/proc/{pid}/stat").read_text().split(")")[1].split()[
                0] == "Z":
            return None
        import time

        time.sleep(0.02)
    return pid


@pytest.mark.hostile
@pytest.mark.processes
@pytest.mark.parametrize(("cls", "note"), [("ForkSleep", "fork_sleep.pid"),
                                           ("Daemon", "daemon.pid")])
def test_nothing_a_plugin_starts_outlives_its_trial(in_plugin_dir, scene1, isolation, cls,
                                                    note):
    run_trial(scene1, f"pg_hostile:{cls}", 0, kinematic=True)
    assert (in_plugin_dir / note).exists() or cls == "Daemon"
    assert _left(in_plugin_dir, note) is None


@pytest.mark.hostile
@pytest.mark.processes
def test_a_study_leaves_no_process_a_plugin_started(plugin_dir, tmp_path, monkeypatch):
    monkeypatch.syspath_prepend(str(plugin_dir))
    load_plugin.cache_clear()
    run_experiment(ExperimentConfig(scenes=("scene1",), planners=("pg_hostile:ForkSleep",),
                                    trials=2, workers=1, out=str(tmp_path / "o"),
                                    kinematic=True, progress=False))
    assert len(read_trials(tmp_path / "o" / TRIALS_FILE)) == 2
    assert _left(plugin_dir, "fork_sleep.pid") is None


@pytest.mark.hostile
@pytest.mark.processes
def test_a_plugin_that_signals_its_parent_is_reported_as_its_doing(in_plugin_dir, scene1,
                                                                   isolation):
    """The parent a plug-in sees is its host's, never guide-sim: a signal sent there ends
    the trial with one line saying what the plug-in did (and guide-sim, this test's
    process, lives on)."""
    from guide_sim.plugins.plugin_guide import PluginError

    for cls, what in (("TermParent", "sent SIGTERM to its parent process: a plug-in must not "
                                     "signal other processes"),
                      ("KillParent", "its parent process was killed by SIGKILL: a plug-in "
                                     "must not signal other processes"),
                      ("KillGroup", "its parent process was killed by SIGKILL")):
        with pytest.raises(PluginError, match=f"plug-in 'pg_hostile:{cls}': .*{what}"):
            run_trial(scene1, f"pg_hostile:{cls}", 0, kinematic=True)


@pytest.mark.hostile
def test_a_plan_over_the_point_limit_names_the_limit(in_plugin_dir, scene1, capsys):
    assert cli.main(["run", "scene1", "--kinematic", "--planner", "pg_hostile:HugePlan"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "plan.robot_path" in err[0] and "n <= 100,000" in err[0]
    assert "(100001, 2)" in err[0]

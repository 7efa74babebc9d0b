"""Hostile input, second round: outputs that are devices, FIFOs or inputs; plug-ins that
misbehave; damaged study directories; a report over damaged files.

Every case ends with one line on stderr and exit status 2 (or, where the command did its
work, one warning line and exit 0), no traceback, and nothing created or overwritten. These
run in this process (``guide_sim.cli.main``); what needs real processes (full disks, signals,
kills, Dask) is in test_hostile_round2_processes.py. A case that could block on a FIFO runs
under an alarm, so that a regression fails instead of hanging the suite.
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import stat
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from guide_sim.cli.inputs import command_inputs
from guide_sim.sim.model_files import model_files
from guide_sim.sim.world import HUMAN_XML, ROBOT_XML
from guide_sim.study.store import TRIALS_FILE
from guide_sim.trial.plugins import load_plugin
from tests.test_hostile_inputs import GOOD, assert_refused, listing, run_cli

SHORT = GOOD.replace("time_limit = 90.0", "time_limit = 3.0")


@contextlib.contextmanager
def alarm(seconds: int = 30):
    """Fail (rather than hang) if the block blocks, e.g. reading a FIFO."""

    def fire(signum, frame):
        raise AssertionError(f"blocked for more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, fire)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, previous)


def guarded(argv: list[str], seconds: int = 60) -> tuple[int, str, str]:
    with alarm(seconds):
        return run_cli(argv)


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "S.toml").write_text(SHORT)
    return tmp_path


def _mknod_null(path: Path) -> bool:
    """A character device like /dev/null (1, 3) at ``path``; False where that needs root."""
    try:
        os.mknod(path, 0o666 | stat.S_IFCHR, os.makedev(1, 3))
    except (PermissionError, OSError):
        return False
    return True


def _special(kind: str, path: Path) -> None:
    if kind == "fifo":
        os.mkfifo(path)
    elif kind == "device":
        if not _mknod_null(path):
            pytest.skip("creating a device node needs root")
    elif kind == "socket":
        s = socket.socket(socket.AF_UNIX)
        s.bind(str(path))
        s.close()
    elif kind == "link to a fifo":
        os.mkfifo(path.with_name("real_fifo"))
        path.symlink_to(path.with_name("real_fifo"))
    elif kind == "link to a directory":
        path.with_name("real_dir").mkdir()
        path.symlink_to(path.with_name("real_dir"))


SPECIAL_OUTPUTS = [
    # (argv with OUT for the special file's name, its suffix)
    (["run", "S.toml", "--kinematic", "--summary", "OUT"], ".json"),
    (["run", "S.toml", "--record", "OUT"], ".rrd"),
    (["run", "S.toml", "--video", "OUT"], ".mp4"),
    (["run", "S.toml", "--still", "1", "OUT"], ".png"),
    (["show", "S.toml", "-o", "OUT"], ".png"),
    (["export-mjcf", "S.toml", "-o", "OUT"], ".xml"),
    (["predict", "S.toml", "--plot", "OUT"], ".png"),
    (["gesture", "S.toml", "--target", "A", "--record", "OUT"], ".rrd"),
    (["gesture", "S.toml", "--target", "A", "--video", "OUT"], ".mp4"),
]


@pytest.mark.parametrize("kind", ["fifo", "device", "socket", "link to a fifo",
                                  "link to a directory"])
@pytest.mark.parametrize(("argv", "suffix"), SPECIAL_OUTPUTS,
                         ids=[" ".join(a[:1] + a[2:-1]) for a, _ in SPECIAL_OUTPUTS])
def test_an_output_is_never_a_device_fifo_socket_or_directory(workdir, kind, argv, suffix):
    """V19-V21, W08, X07, X08: the special file stays what it was; nothing is written."""
    out = workdir / f"nul{suffix}"
    _special(kind, out)
    before = listing(workdir)
    mode = os.lstat(out).st_mode
    code, stdout, err = guarded([out.name if a == "OUT" else a for a in argv])
    assert_refused(code, err, out.name)
    assert stdout == ""
    assert listing(workdir) == before
    assert os.lstat(out).st_mode == mode


def test_summary_onto_a_dev_null_is_refused_and_it_stays_a_device(workdir):
    """X07 without touching the machine's /dev/null: a device node named null in a temporary
    /dev-like directory."""
    dev = workdir / "dev"
    dev.mkdir()
    if not _mknod_null(dev / "null"):
        pytest.skip("creating a device node needs root")
    for argv in (["run", "scene1", "--kinematic", "--summary", "dev/null"],
                 ["run", "S.toml", "--record", "dev/null", "--summary", "s.json"]):
        assert_refused(*run_cli(argv)[::2], "character device")
        assert stat.S_ISCHR(os.stat(dev / "null").st_mode)
    assert not (workdir / "s.json").exists()


# --- outputs onto inputs: the robot model's includes, plug-in sources, the models --------------


@pytest.fixture
def robot_with_include(workdir):
    """rb/with_include.xml: the shipped robot with <include file="part.xml"/>, which itself
    includes deep/part2.xml (found beside it, MuJoCo's second place to look)."""
    rb = workdir / "rb"
    (rb / "deep").mkdir(parents=True)
    text = ROBOT_XML.read_text().replace('<mujoco model="guide_robot">',
                                         '<mujoco model="guide_robot">\n  '
                                         '<include file="part.xml"/>')
    (rb / "with_include.xml").write_text(text)
    (rb / "part.xml").write_text('<mujoco>\n  <include file="deep/part2.xml"/>\n</mujoco>\n')
    (rb / "deep" / "part2.xml").write_text('<mujoco>\n  <statistic meansize="0.1"/>\n'
                                           '</mujoco>\n')
    return rb


@pytest.mark.parametrize(("argv", "victim"), [
    (["run", "S.toml", "--robot", "rb/with_include.xml", "--summary", "rb/part.xml"],
     "rb/part.xml"),
    (["run", "S.toml", "--robot", "rb/with_include.xml", "--record", "rb/deep/part2.xml"],
     "rb/deep/part2.xml"),
    (["run", "S.toml", "--robot", "rb/with_include.xml", "--summary", "./rb/../rb/part.xml"],
     "rb/part.xml"),
    (["gesture", "S.toml", "--target", "C", "--robot", "rb/with_include.xml", "--record",
      "rb/part.xml"], "rb/part.xml"),
    (["gesture", "S.toml", "--target", "C", "--robot", "rb/with_include.xml", "--video",
      "rb/part.mp4", "--record", "rb/with_include.xml"], "rb/with_include.xml"),
], ids=["run summary", "run record nested", "run summary other path", "gesture record",
        "gesture record onto the model"])
def test_no_output_overwrites_a_file_the_robot_model_includes(robot_with_include, argv,
                                                              victim):
    """R14, X02: the included files are inputs of the command."""
    workdir = robot_with_include.parent
    before = {p: p.read_bytes() for p in robot_with_include.rglob("*.xml")}
    code, _, err = run_cli(argv)
    assert_refused(code, err, "is an input of the command")
    assert {p: p.read_bytes() for p in robot_with_include.rglob("*.xml")} == before
    assert not (workdir / "rb" / "part.mp4").exists()


def test_gestures_report_does_not_overwrite_a_file_the_robot_includes(robot_with_include):
    """X03: the robot model in the output directory includes gestures.md."""
    o = robot_with_include.parent / "o"
    o.mkdir()
    (o / "r.xml").write_text((robot_with_include / "with_include.xml").read_text()
                             .replace("part.xml", "gestures.md"))
    (o / "gestures.md").write_text('<mujoco>\n  <statistic meansize="0.1"/>\n</mujoco>\n')
    before = listing(o), (o / "gestures.md").read_text()
    argv = ["gestures", "S.toml", "--azimuth", "0:0:1", "--elevation", "0:0:1", "--distance",
            "2", "--robot", "o/r.xml", "--out", "o", "--no-progress"]
    assert_refused(*run_cli(argv)[::2], "gestures.md", "input")
    assert (listing(o), (o / "gestures.md").read_text()) == before


def test_model_files_follow_includes_and_assets(tmp_path):
    (tmp_path / "sub").mkdir()
    (tmp_path / "m.xml").write_text(
        '<mujoco><compiler meshdir="meshes"/><include file="sub/a.xml"/>'
        '<asset><mesh file="arm.stl"/><texture name="t" file="wood.png"/></asset></mujoco>')
    (tmp_path / "sub" / "a.xml").write_text('<mujoco><include file="b.xml"/></mujoco>')
    (tmp_path / "sub" / "b.xml").write_text('<mujoco><include file="sub/a.xml"/></mujoco>')
    files = set(model_files(tmp_path / "m.xml"))
    for p in ("m.xml", "sub/a.xml", "sub/b.xml", "meshes/arm.stl", "wood.png"):
        assert (tmp_path / p).resolve() in files, p
    (tmp_path / "bad.xml").write_text("<mujoco><include")  # unparsable: the file itself only
    assert model_files(tmp_path / "bad.xml") == [(tmp_path / "bad.xml").resolve()]


def test_the_shipped_models_are_inputs_of_every_physics_command(workdir):
    inputs = command_inputs("S.toml")
    assert ROBOT_XML.resolve() in inputs["the robot model"]
    assert HUMAN_XML.resolve() in inputs["the visitor model"]


# --- plug-ins behind the boundary -------------------------------------------------------------

HEADER = """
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
        (d / f"{name}.py").write_text(HEADER + body)
    (d / "S.toml").write_text(SHORT)
    monkeypatch.chdir(d)
    monkeypatch.setattr(sys, "path", [p for p in sys.path if p not in ("", str(d))])
    load_plugin.cache_clear()
    yield d
    load_plugin.cache_clear()


BAD_PLUGINS = [k for k, (_, needle) in PLUGINS.items() if needle]


@pytest.mark.parametrize("module", BAD_PLUGINS)
def test_a_misbehaving_plugin_is_one_line_naming_it(plugins, module):
    """P02-P27, P39, P41, P43: whatever a plug-in does, the run ends with one line naming it
    and what was wrong, exit 2, nothing written; no process of it survives."""
    before, children = listing(plugins), set(_children(os.getpid()))
    code, out, err = guarded(["run", "S.toml", "--kinematic", "--planner", f"{module}:G",
                              "--summary", "s.json", "--plugin-timeout", "1"])
    line = assert_refused(code, err, f"{module}:G", PLUGINS[module][1])
    assert len(line) < 500, line
    assert out == "" and listing(plugins) == before
    assert set(_children(os.getpid())) <= children


def _children(pid: int) -> list[int]:
    out = []
    for task in Path(f"/proc/{pid}/task").iterdir():
        for c in (task / "children").read_text().split():
            with contextlib.suppress(FileNotFoundError):
                if Path(f"/proc/{c}/stat").read_text().split()[2] != "Z":
                    out.append(int(c))
    return out


def test_a_good_plugin_still_runs_and_its_source_is_an_input(plugins):
    code, _out, err = run_cli(["run", "S.toml", "--kinematic", "--planner", "p_good:G",
                              "--summary", "s.json"])
    assert code == 0, err
    assert json.loads((plugins / "s.json").read_text())["planner"] == "p_good:G"
    before = (plugins / "p_good.py").read_text()
    assert_refused(*run_cli(["run", "S.toml", "--kinematic", "--planner", "p_good:G",
                             "--summary", "p_good.py"])[::2], "p_good.py", "input")  # X15
    assert (plugins / "p_good.py").read_text() == before


def test_a_module_hidden_by_a_package_of_the_same_name_says_so(plugins):
    """P28: ./planner.py is hidden by guide-sim's own package planner."""
    (plugins / "planner.py").write_text(HEADER + _guide("pass"))
    code, _, err = run_cli(["run", "S.toml", "--kinematic", "--planner", "planner:G"])
    assert_refused(code, err, "module planner has no G", "hides planner.py",
                   "rename your module")


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "1e9", "x"])
def test_plugin_timeout_out_of_range_is_refused(plugins, value):
    for cmd in (["run", "S.toml", "--kinematic", "--planner", "p_good:G"],
                ["experiment", "--kinematic", "--scenes", "S.toml", "--planners", "p_good:G",
                 "--trials", "1", "--out", "o"]):
        assert_refused(*run_cli([*cmd, "--plugin-timeout", value])[::2], "--plugin-timeout")
    assert not (plugins / "o").exists()


@pytest.mark.parametrize("module", ["p_exit0", "p_osexit", "p_raise", "p_fast", "p_sleep",
                                    "p_import_exit"])
@pytest.mark.processes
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


# --- study directories of the wrong kind ------------------------------------------------------

STUDY = ["experiment", "--kinematic", "--scenes", "S.toml", "--planners", "apf", "--trials",
         "2", "--workers", "1", "--out", "o", "--no-progress"]


def _fifo(p: Path) -> None:
    p.parent.mkdir(parents=True, exist_ok=True)
    os.mkfifo(p)


def _zero(p: Path) -> None:
    p.parent.mkdir(parents=True, exist_ok=True)
    p.symlink_to("/dev/zero")


STUDY_DAMAGE = {
    # case -> (damage to DIR=o before the run, what the line says)
    "E16 scenes is a file": (lambda o: (o / "scenes").touch(), "o/scenes"),
    "E17 scene copy is a directory": (
        lambda o: (o / "scenes" / "scene1.toml").mkdir(parents=True), "o/scenes/scene1.toml"),
    "scene copy is a FIFO": (lambda o: _fifo(o / "scenes" / "scene1.toml"), "FIFO"),
    "scene copy is /dev/zero": (lambda o: _zero(o / "scenes" / "scene1.toml"),
                                "character device"),
    "E18 trajectories is a file": (lambda o: (o / "trajectories").touch(), "o/trajectories"),
    "trajectories is a FIFO": (lambda o: _fifo(o / "trajectories"), "FIFO"),
    "a trajectory is a directory": (
        lambda o: (o / "trajectories" / "S__apf__0__kinematic__x.npz").mkdir(parents=True),
        "is a directory"),
    "E25 the lock is a directory": (lambda o: (o / ".experiment.lock").mkdir(parents=True),
                                    ".experiment.lock"),
    "the lock is a FIFO": (lambda o: _fifo(o / ".experiment.lock"), "FIFO"),
    "E20 trials.jsonl is a FIFO": (lambda o: _fifo(o / TRIALS_FILE), "FIFO"),
    "E21 trials.jsonl is /dev/zero": (lambda o: _zero(o / TRIALS_FILE), "character device"),
    "trials.jsonl is a directory": (lambda o: (o / TRIALS_FILE).mkdir(parents=True),
                                    "directory"),
    "E22 bad UTF-8 tail": (lambda o: (o / TRIALS_FILE).write_bytes(b"\xff\xfe{"),
                           "not UTF-8"),
    "bad UTF-8 in a whole line": (lambda o: (o / TRIALS_FILE).write_bytes(b"{\xff}\n"),
                                  "not UTF-8"),
    "UTF-16 file": (lambda o: (o / TRIALS_FILE).write_bytes('{"a": 1}\n'.encode("utf-16")),
                    "line 1"),
    "an overlong line": (lambda o: (o / TRIALS_FILE).write_bytes(b"[" * (2 << 20) + b"\n"),
                         "longer than"),
    "tables.md is a directory": (lambda o: (o / "tables.md").mkdir(parents=True), "tables.md"),
    "a figure is a FIFO": (lambda o: _fifo(o / "metrics_kinematic.png"), "FIFO"),
}


@pytest.mark.parametrize("case", list(STUDY_DAMAGE))
@pytest.mark.processes
def test_a_damaged_study_directory_is_one_line_before_anything_is_created(workdir, case):
    o = workdir / "o"
    o.mkdir()
    damage, needle = STUDY_DAMAGE[case]
    damage(o)
    before = listing(workdir)
    code, _out, err = guarded(STUDY)
    assert_refused(code, err, needle)
    assert listing(workdir) == before


@pytest.mark.parametrize("part", [TRIALS_FILE, "trajectories", "scenes"])
@pytest.mark.processes
def test_a_part_of_the_study_that_cannot_be_written_is_refused_before_any_trial(workdir, part):
    from tests.test_hostile_inputs import _make_unwritable, _restore

    assert run_cli(STUDY)[0] == 0
    locked = workdir / "o" / part
    before = listing(workdir)
    _make_unwritable(locked)
    try:
        assert_refused(*run_cli([*STUDY[:7], "3", *STUDY[8:]])[::2], part, "not writable")
    finally:
        _restore(locked)
    assert listing(workdir) == before


@pytest.mark.processes
def test_a_truncated_tail_is_still_cut_off_and_the_study_resumes(workdir):
    assert run_cli(STUDY)[0] == 0
    f = workdir / "o" / TRIALS_FILE
    f.write_bytes(f.read_bytes() + b'{"scene": "S", "plan')
    code, _, err = run_cli([*STUDY[:7], "3", *STUDY[8:]])
    assert code == 0, err
    assert [json.loads(x)["seed"] for x in f.read_text().splitlines()] == [0, 1, 2]


@pytest.mark.processes
def test_an_input_of_the_study_that_it_would_overwrite_is_refused(workdir):
    (workdir / "o").mkdir()
    shutil.copy(workdir / "S.toml", workdir / "o" / TRIALS_FILE)
    before = (workdir / "o" / TRIALS_FILE).read_bytes()
    argv = [*STUDY[:3], f"o/{TRIALS_FILE}", *STUDY[4:]]
    assert_refused(*run_cli(argv)[::2], "would be overwritten")
    assert (workdir / "o" / TRIALS_FILE).read_bytes() == before


# --- report over damaged files ----------------------------------------------------------------


@pytest.fixture(scope="module")
def finished(tmp_path_factory) -> Path:
    """A finished kinematic study (2 trials of apf in scene1)."""
    d = tmp_path_factory.mktemp("finished") / "o"
    code, _, err = run_cli(["experiment", "--kinematic", "--scenes", "scene1", "--planners",
                            "apf", "--trials", "2", "--workers", "1", "--out", str(d),
                            "--no-progress"])
    assert code == 0, err
    return d


@pytest.fixture
def study_copy(finished, tmp_path) -> Path:
    o = tmp_path / "o"
    shutil.copytree(finished, o, symlinks=True)
    return o


def _each_npz(o: Path, write) -> None:
    for f in sorted((o / "trajectories").glob("*.npz")):
        f.unlink()
        write(f)


def _savez(**arrays):
    def write(f: Path) -> None:
        with open(f, "wb") as fh:
            np.savez(fh, **arrays)
    return write


NPZ_DAMAGE = {
    "RP10 random bytes": (lambda f: f.write_bytes(os.urandom(3000)), "not a .npz archive"),
    "a truncated archive": (lambda f: f.write_bytes(b"PK\x03\x04" + os.urandom(100)),
                            "not a trajectory file"),
    "RP12 wrong shapes": (_savez(t=np.zeros(3), visitor_xy=np.zeros((4, 2)),
                                 robot_xy=np.zeros((3, 2)), behavior=np.array(["a"] * 3)),
                          "shapes"),
    "RP13 an object array": (_savez(t=np.arange(3.0), visitor_xy=np.zeros((3, 2)),
                                    robot_xy=np.zeros((3, 2)),
                                    behavior=np.array([{}, 1, "c"], dtype=object)),
                             "Object arrays cannot be loaded"),
    "another program's npz": (_savez(x=np.zeros(3)), "holds x"),
    "NaN positions": (_savez(t=np.arange(3.0), visitor_xy=np.full((3, 2), np.nan),
                             robot_xy=np.zeros((3, 2)), behavior=np.array(["a"] * 3)),
                      "not finite"),
    "a FIFO": (lambda f: os.mkfifo(f), "FIFO"),
}


@pytest.mark.parametrize("case", list(NPZ_DAMAGE))
@pytest.mark.processes
def test_report_over_a_damaged_trajectory_is_one_warning_and_no_stale_figure(
        study_copy, case):
    write, needle = NPZ_DAMAGE[case]
    if case == "a FIFO":  # a FIFO in trajectories/ is refused outright, before any write
        _each_npz(study_copy, write)
        before = listing(study_copy)
        assert_refused(*guarded(["report", str(study_copy)])[::2], needle)
        assert listing(study_copy) == before
        return
    _each_npz(study_copy, write)
    code, _out, err = guarded(["report", str(study_copy)])
    lines = err.strip().splitlines()
    assert code == 0 and len(lines) == 1 and "Traceback" not in err, err
    assert lines[0].startswith("guide-sim: warning: ") and needle in lines[0], lines[0]
    assert not (study_copy / "scene1_trajectories_kinematic.png").exists()  # not left stale
    assert (study_copy / "tables.md").exists()


@pytest.mark.parametrize(("case", "damage", "needle"), [
    ("RP14 garbage", lambda p: p.write_text("garbage = = ="), "TOML syntax error"),
    ("RP15 a directory", lambda p: (p.unlink(), p.mkdir()), "not a regular file"),
    ("not UTF-8", lambda p: p.write_bytes(b"\xff" * 10), "not UTF-8"),
    ("too large", lambda p: p.write_bytes(b"#" * (2 << 20)), "at most"),
    ("a FIFO", lambda p: (p.unlink(), os.mkfifo(p)), "not a regular file"),
], ids=lambda x: x if isinstance(x, str) else "")
@pytest.mark.processes
def test_report_over_a_damaged_scene_copy_is_one_warning_and_no_stale_figure(
        study_copy, case, damage, needle):
    damage(study_copy / "scenes" / "scene1.toml")
    code, _out, err = guarded(["report", str(study_copy)])
    lines = err.strip().splitlines()
    assert code == 0 and len(lines) == 1 and needle in lines[0], err
    assert "scenes/scene1.toml" in lines[0]
    assert not (study_copy / "scene1_trajectories_kinematic.png").exists()


@pytest.mark.parametrize(("case", "damage", "needle"), [
    ("RP08 a FIFO", lambda o: (o / TRIALS_FILE).unlink() or os.mkfifo(o / TRIALS_FILE), "FIFO"),
    ("RP09 /dev/zero", lambda o: (o / TRIALS_FILE).unlink()
     or (o / TRIALS_FILE).symlink_to("/dev/zero"), "character device"),
    ("RP16 tables.md a directory", lambda o: (o / "tables.md").unlink()
     or (o / "tables.md").mkdir(), "tables.md"),
    ("a figure a directory", lambda o: (o / "metrics_kinematic.png").unlink()
     or (o / "metrics_kinematic.png").mkdir(), "metrics_kinematic.png"),
], ids=lambda x: x if isinstance(x, str) else "")
@pytest.mark.processes
def test_report_refuses_before_writing_anything(study_copy, case, damage, needle):
    """RP08, RP09, RP16: one line and every file as it was (no figure rewritten first)."""
    damage(study_copy)
    before = {p: (p.stat().st_mtime_ns if p.is_file() else None)
              for p in study_copy.rglob("*") if not p.is_symlink()}
    assert_refused(*guarded(["report", str(study_copy)])[::2], needle)
    after = {p: (p.stat().st_mtime_ns if p.is_file() else None)
             for p in study_copy.rglob("*") if not p.is_symlink()}
    assert after == before


@pytest.mark.processes
def test_report_into_a_read_only_directory_is_one_line(study_copy):
    """D15: a directory the report cannot write (read-only for a user; immutable for root)."""
    from tests.test_hostile_inputs import _make_unwritable, _restore

    before = listing(study_copy)
    _make_unwritable(study_copy)
    try:
        assert_refused(*run_cli(["report", str(study_copy)])[::2], "not writable")
    finally:
        _restore(study_copy)
    assert listing(study_copy) == before


def test_show_with_names_the_font_cannot_draw_is_one_warning(workdir):
    """W10: matplotlib's glyph warnings become one line."""
    (workdir / "u.toml").write_text(GOOD.replace('name = "A"', 'name = "展板A"'))
    code, _out, err = run_cli(["show", "u.toml", "-o", "u.png"])
    assert code == 0 and (workdir / "u.png").exists()
    lines = err.strip().splitlines()
    assert len(lines) <= 1 and "Traceback" not in err, err  # none if a CJK font is installed
    if lines:
        assert lines[0].startswith("guide-sim: warning: u.png:") and "展" in lines[0]


def test_a_valid_command_crosses_the_boundary_unchanged(scene1):
    """The MCTS guide's own Commands (plan included) survive plain_command -> checked_command
    field for field: the checks refuse nothing a built-in guide returns."""
    from guide_sim.sim.world import base_speed_limit
    from guide_sim.trial.commands import checked_command, plain_command
    from guide_sim.trial.config import DEFAULT_CONFIG
    from guide_sim.trial.guides import make_guide
    from planner.guide import Observation

    guide = make_guide("mcts", scene1, DEFAULT_CONFIG)
    visitor = np.array(scene1.task.human_start, float)
    for step, robot in enumerate(([2.5, 5.0], [4.0, 6.0], [6.0, 4.0])):
        obs = Observation(float(step), np.array([visitor] * 3), np.array(robot), 11 + step)
        cmd = guide.command(obs)
        back = checked_command(plain_command(cmd), DEFAULT_CONFIG.behaviors.all(),
                               base_speed_limit())
        assert back.behavior == cmd.behavior and back.utterance == cmd.utterance
        np.testing.assert_array_equal(back.target_xy, cmd.target_xy)
        if cmd.point_at_xy is None:
            assert back.point_at_xy is None
        else:
            np.testing.assert_array_equal(back.point_at_xy, cmd.point_at_xy)
        assert back.plan.behaviors == cmd.plan.behaviors
        assert back.plan.iterations == cmd.plan.iterations
        assert back.plan.expected_cost == cmd.plan.expected_cost
        np.testing.assert_array_equal(back.plan.robot_path, cmd.plan.robot_path)
        np.testing.assert_array_equal(back.plan.target_path, cmd.plan.target_path)

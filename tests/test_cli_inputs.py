"""The command line's arguments and outputs (guide_sim/cli/arguments.py, cli/inputs.py): bad
arguments, outputs that are devices, FIFOs, unwritable or the command's own inputs, full disks,
signals and concurrent runs each end in one line and exit 2, with nothing left behind."""

from __future__ import annotations

import json
import os
import resource
import signal
import socket
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from guide_sim.cli.inputs import command_inputs
from guide_sim.sim.model_files import model_files
from guide_sim.sim.robot_file import HUMAN_XML, ROBOT_XML
from tests.hostile import (
    GOOD,
    REPO,
    _make_unwritable,
    _restore,
    assert_refused,
    guarded,
    listing,
    run_cli,
)

# --- hostile: arguments, outputs, signals, full disks, concurrent runs ------------------------

@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """An empty current directory; the test checks that nothing appears in it."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _sub(old: str, new: str) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new)


ARG_CASES = [
    ("run negative seed", ["run", "scene1", "--seed", "-1"], "--seed"),
    ("run huge seed", ["run", "scene1", "--seed", str(2**64)], "--seed"),
    ("run seed not int", ["run", "scene1", "--seed", "1.5"], "--seed"),
    ("run unknown planner", ["run", "scene1", "--planner", "nope"], "planner"),
    ("run unknown visitor", ["run", "scene1", "--visitor", "nope"], "visitor"),
    ("run record kinematic", ["run", "scene1", "--kinematic", "--record", "x.rrd"],
     "--record"),
    ("predict robot nan", ["predict", "scene1", "--robot", "nan", "3"], "--robot"),
    ("predict robot inf", ["predict", "scene1", "--robot", "3", "inf"], "--robot"),
    ("predict robot outside", ["predict", "scene1", "--robot", "30", "3"], "--robot"),
    ("predict human nan", ["predict", "scene1", "--human", "nan", "nan"], "--human"),
    ("predict previous huge", ["predict", "scene1", "--previous", "1e300", "2"], "--previous"),
    ("predict samples zero", ["predict", "scene1", "--samples", "0"], "--samples"),
    ("predict samples huge", ["predict", "scene1", "--samples", "1000000000"], "--samples"),
    ("predict steps zero", ["predict", "scene1", "--steps", "0"], "--steps"),
    ("predict steps huge", ["predict", "scene1", "--steps", "10000000"], "--steps"),
    ("predict negative seed", ["predict", "scene1", "--seed", "-5"], "--seed"),
    ("predict unknown behavior", ["predict", "scene1", "--behavior", "waving"], "--behavior"),
    ("predict plot svg", ["predict", "scene1", "--plot", "p.svg"], "--plot"),
    ("predict plot no extension", ["predict", "scene1", "--plot", "p"], "--plot"),
    ("gesture target nan", ["gesture", "scene1", "--target", "nan", "5", "1"], "--target"),
    ("gesture target inf", ["gesture", "scene1", "--target", "1", "inf", "1"], "--target"),
    ("gesture target two numbers", ["gesture", "scene1", "--target", "1", "2"], "--target"),
    ("gesture unknown board", ["gesture", "scene1", "--target", "Z"], "--target"),
    ("unknown option", ["run", "scene1", "--bogus"], "--bogus"),
    ("missing scene", ["run"], "scene"),
    ("unknown command", ["fly"], "fly"),
    ("no command", [], "command"),
    ("missing -o", ["export-mjcf", "scene1"], "-o"),
    ("missing target", ["gesture", "scene1"], "--target"),
    ("unknown built-in scene", ["run", "scene9"], "no such scene"),
]


@pytest.mark.parametrize(("case", "argv", "needle"), ARG_CASES, ids=[c[0] for c in ARG_CASES])
@pytest.mark.hostile
def test_argument_refused(workdir, case, argv, needle):
    code, out, err = run_cli(argv)
    assert_refused(code, err, needle)
    assert out == ""
    assert listing(workdir) == set()


@pytest.mark.hostile
def test_argparse_usage_only_behind_help(workdir):
    code, out, err = run_cli(["run", "--help"])
    assert code == 0 and "usage:" in out and err == ""


@pytest.fixture
def scene_copy(workdir):
    p = workdir / "F.toml"
    p.write_text(GOOD)
    return p


OUTPUT_CASES = [
    ("record onto the scene", ["run", "F.toml", "--record", "F.toml"], "input"),
    ("summary onto the scene", ["run", "F.toml", "--kinematic", "--summary", "F.toml"],
     "input"),
    ("summary onto the scene by another path", ["run", "F.toml", "--kinematic", "--summary",
                                                "./sub/../F.toml"], "input"),
    ("export onto the scene", ["export-mjcf", "F.toml", "-o", "F.toml"], "input"),
    ("plot onto the scene", ["predict", "F.toml", "--plot", "F.toml"], "input"),
    ("gesture record onto the scene", ["gesture", "F.toml", "--target", "A", "--record",
                                       "F.toml"], "input"),
    ("record and summary the same", ["run", "F.toml", "--record", "X", "--summary", "X"],
     "same file"),
    ("record and summary the same by another path", ["run", "F.toml", "--record", "X",
                                                     "--summary", "./X"], "same file"),
    ("summary onto a directory", ["run", "F.toml", "--kinematic", "--summary", "sub"],
     "directory"),
    ("record onto a directory", ["run", "F.toml", "--record", "sub"], "directory"),
    ("export onto a directory", ["export-mjcf", "F.toml", "-o", "sub"], "directory"),
    ("plot onto a directory", ["predict", "F.toml", "--plot", "sub"], "directory"),
    ("summary in a missing directory", ["run", "F.toml", "--kinematic", "--summary",
                                        "nope/s.json"], "does not exist"),
    ("empty summary path", ["run", "F.toml", "--kinematic", "--summary", " "], "empty"),
]


@pytest.mark.parametrize(("case", "argv", "needle"), OUTPUT_CASES,
                         ids=[c[0] for c in OUTPUT_CASES])
@pytest.mark.hostile
def test_output_refused_before_work(scene_copy, case, argv, needle):
    workdir = scene_copy.parent
    (workdir / "sub").mkdir()
    before = listing(workdir)
    code, out, err = run_cli(argv)
    assert_refused(code, err, needle)
    assert out == ""
    assert scene_copy.read_text() == GOOD
    assert listing(workdir) == before


@pytest.mark.hostile
def test_symlink_onto_the_scene_refused(scene_copy):
    link = scene_copy.parent / "link.json"
    link.symlink_to(scene_copy)
    code, _, err = run_cli(["run", "F.toml", "--kinematic", "--summary", "link.json"])
    assert_refused(code, err, "input")
    assert scene_copy.read_text() == GOOD


@pytest.mark.parametrize("target", ["file", "directory"])
@pytest.mark.processes
@pytest.mark.hostile
def test_output_onto_unwritable(scene_copy, target):
    workdir = scene_copy.parent
    locked = workdir / ("s.json" if target == "file" else "ro")
    if target == "file":
        locked.write_text("keep")
    else:
        locked.mkdir()
    out = locked if target == "file" else locked / "s.json"
    _make_unwritable(locked)
    try:
        before = listing(workdir)
        code, _, err = run_cli(["run", "F.toml", "--kinematic", "--summary", str(out)])
        assert_refused(code, err, "not writable")
        assert listing(workdir) == before
        if target == "file":
            assert locked.read_text() == "keep"
    finally:
        _restore(locked)


def _env() -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _default_sigint() -> None:
    """In the child: SIGINT as a terminal delivers it (a test runner started in the background
    inherits it ignored, and Python then installs no KeyboardInterrupt handler)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _popen(args: list[str], cwd: Path, *, preexec_fn=None, **kw) -> subprocess.Popen:
    def setup() -> None:
        _default_sigint()
        if preexec_fn is not None:
            preexec_fn()

    return subprocess.Popen([sys.executable, "-m", "guide_sim", *args], cwd=cwd, env=_env(),
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                            preexec_fn=setup, **kw)


LONG_HALL = """name = "corridor"
[hall]
size = [200.0, 10.0]
[[boards]]
name = "A"
position = [199.85, 5.0]
view_point = [198.7, 5.0]
[[boards]]
name = "B"
position = [100.0, 9.85]
view_point = [100.0, 8.7]
[task]
destination = "A"
human_start = [1.5, 5.0]
robot_start = [2.5, 4.0]
time_limit = 600.0
"""


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT],
                         ids=["SIGTERM", "SIGHUP", "SIGINT"])
@pytest.mark.processes
@pytest.mark.hostile
def test_signal_during_record_leaves_no_file(workdir, sig):
    """A signal mid-work: no recording, no summary, no temporary file; the exit status says
    which signal (128 + its number; 130 for Ctrl-C)."""
    (workdir / "L.toml").write_text(LONG_HALL)
    proc = _popen(["run", "L.toml", "--record", "out.rrd", "--summary", "out.json"], workdir)
    try:
        time.sleep(3.0)  # start-up, model, recorder, then the guide's MDPs and the trial
        assert proc.poll() is None, proc.communicate()
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == (130 if sig == signal.SIGINT else 128 + sig), err
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in err, err
    assert listing(workdir) == {"L.toml"}


def _limit_file_size(limit: int):
    def setup() -> None:
        signal.signal(signal.SIGXFSZ, signal.SIG_IGN)  # a write past the limit fails: EFBIG
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))
    return setup


@pytest.mark.parametrize(("case", "args", "limit"), [
    ("record", ["run", "S.toml", "--record", "out.rrd"], 64_000),
    ("summary", ["run", "S.toml", "--kinematic", "--summary", "out.json"], 100),
    ("export", ["export-mjcf", "S.toml", "-o", "out.xml"], 1000),
], ids=["record", "summary", "export"])
@pytest.mark.processes
@pytest.mark.hostile
def test_full_disk_leaves_no_partial_file(workdir, case, args, limit):
    """Writes fail part-way (the file-size limit stands in for a full disk): one line, exit 2,
    no partial output and no temporary file."""
    (workdir / "S.toml").write_text(_sub("time_limit = 90.0", "time_limit = 3.0"))
    proc = _popen(args, workdir, preexec_fn=_limit_file_size(limit))
    _, err = proc.communicate(timeout=120)
    lines = err.strip().splitlines()
    assert proc.returncode == 2, err
    assert len(lines) == 1 and "cannot write" in lines[0] and "Traceback" not in err, err
    assert listing(workdir) == {"S.toml"}


@pytest.mark.processes
@pytest.mark.hostile
def test_concurrent_runs_writing_the_same_summary(workdir):
    """Two runs race to one output: the file is one of the two summaries, whole; no temp files."""
    (workdir / "S.toml").write_text(_sub("time_limit = 90.0", "time_limit = 3.0"))
    procs = [_popen(["run", "S.toml", "--kinematic", "--seed", str(s), "--summary", "out.json"],
                    workdir) for s in (1, 2)]
    for p in procs:
        _, err = p.communicate(timeout=120)
        assert p.returncode == 0, err
    summary = json.loads((workdir / "out.json").read_text())
    assert summary["seed"] in (1, 2)
    assert listing(workdir) == {"S.toml", "out.json"}


@pytest.mark.processes
@pytest.mark.hostile
def test_traceback_free_in_a_real_process(workdir):
    """The in-process cases above, checked once end to end: a real interpreter, a real exit."""
    proc = _popen(["predict", "scene1", "--robot", "nan", "3"], workdir)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and out == "" and len(err.strip().splitlines()) == 1, err


# --- hostile: outputs that are devices, FIFOs or the command's own inputs ---------------------

SHORT = GOOD.replace("time_limit = 90.0", "time_limit = 3.0")


@pytest.fixture
def short_scene_dir(tmp_path, monkeypatch):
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
@pytest.mark.hostile
def test_an_output_is_never_a_device_fifo_socket_or_directory(short_scene_dir, kind, argv, suffix):
    """V19-V21, W08, X07, X08: the special file stays what it was; nothing is written."""
    out = short_scene_dir / f"nul{suffix}"
    _special(kind, out)
    before = listing(short_scene_dir)
    mode = os.lstat(out).st_mode
    code, stdout, err = guarded([out.name if a == "OUT" else a for a in argv])
    assert_refused(code, err, out.name)
    assert stdout == ""
    assert listing(short_scene_dir) == before
    assert os.lstat(out).st_mode == mode


@pytest.mark.hostile
def test_summary_onto_a_dev_null_is_refused_and_it_stays_a_device(short_scene_dir):
    """X07 without touching the machine's /dev/null: a device node named null in a temporary
    /dev-like directory."""
    dev = short_scene_dir / "dev"
    dev.mkdir()
    if not _mknod_null(dev / "null"):
        pytest.skip("creating a device node needs root")
    for argv in (["run", "scene1", "--kinematic", "--summary", "dev/null"],
                 ["run", "S.toml", "--record", "dev/null", "--summary", "s.json"]):
        assert_refused(*run_cli(argv)[::2], "character device")
        assert stat.S_ISCHR(os.stat(dev / "null").st_mode)
    assert not (short_scene_dir / "s.json").exists()


@pytest.fixture
def robot_with_include(short_scene_dir):
    """rb/with_include.xml: the shipped robot with <include file="part.xml"/>, which itself
    includes deep/part2.xml (found beside it, MuJoCo's second place to look)."""
    rb = short_scene_dir / "rb"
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
@pytest.mark.hostile
def test_no_output_overwrites_a_file_the_robot_model_includes(robot_with_include, argv,
                                                              victim):
    """R14, X02: the included files are inputs of the command."""
    short_scene_dir = robot_with_include.parent
    before = {p: p.read_bytes() for p in robot_with_include.rglob("*.xml")}
    code, _, err = run_cli(argv)
    assert_refused(code, err, "is an input of the command")
    assert {p: p.read_bytes() for p in robot_with_include.rglob("*.xml")} == before
    assert not (short_scene_dir / "rb" / "part.mp4").exists()


@pytest.mark.hostile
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


@pytest.mark.hostile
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


@pytest.mark.hostile
def test_the_shipped_models_are_inputs_of_every_physics_command(short_scene_dir):
    inputs = command_inputs("S.toml")
    assert ROBOT_XML.resolve() in inputs["the robot model"]
    assert HUMAN_XML.resolve() in inputs["the visitor model"]


@pytest.mark.hostile
def test_a_valid_command_crosses_the_boundary_unchanged(scene1):
    """The MCTS guide's own Commands (plan included) survive plain_command -> checked_command
    field for field: the checks refuse nothing a built-in guide returns."""
    from guide_sim.config.trial_config import DEFAULT_CONFIG
    from guide_sim.plugins.commands import checked_command, plain_command
    from guide_sim.sim.robot_file import base_speed_limit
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

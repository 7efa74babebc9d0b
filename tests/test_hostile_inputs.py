"""Hostile input: every case exits 2 with one line on stderr, no traceback, and no files left.

Classes: scene files, arguments (numbers, seeds, argparse's own errors), output paths,
signals, a full disk, concurrent runs writing the same output. Most cases run the command in
this process (``guide_sim.cli.main``) and end before any simulation; signals, the full disk
and concurrency need real processes (short kinematic or physics trials).
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import resource
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from guide_sim.cli import main
from guide_sim.scene import SCENES_DIR

GOOD = (SCENES_DIR / "scene1.toml").read_text()
REPO = Path(__file__).resolve().parents[1]


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of ``guide-sim argv`` in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as e:  # argparse
            code = int(e.code or 0)
    return code, out.getvalue(), err.getvalue()


def listing(d: Path) -> set[str]:
    return {str(p.relative_to(d)) for p in d.rglob("*")}


def assert_refused(code: int, err: str, *needles: str) -> str:
    """Exit 2, exactly one line on stderr (containing every needle), no traceback."""
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1, err
    assert "Traceback" not in err
    assert lines[0].startswith("guide-sim: error: "), lines[0]
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """An empty current directory; the test checks that nothing appears in it."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _sub(old: str, new: str) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new)


def _with_obstacles(n: int) -> str:
    block = ('\n[[obstacles]]\nshape = "cylinder"\ncenter = [15.5, 0.5]\nradius = 0.1\n'
             'height = 1.0\n')
    return GOOD + block * n


def _with_boards(n: int) -> str:
    block = ('\n[[boards]]\nname = "X{i}"\nposition = [0.15, {y}]\n'
             'view_point = [1.2, {y}]\n')
    return GOOD + "".join(block.format(i=i, y=3.0 + 0.1 * (i % 40)) for i in range(n))


WALLED_IN = GOOD + "".join(
    f'\n[[obstacles]]\nshape = "box"\ncenter = [{x}, {y}]\nsize = [{sx}, {sy}]\nheight = 1.0\n'
    for x, y, sx, sy in ((2.5, 5.75, 1.2, 0.1), (2.5, 4.25, 1.2, 0.1), (1.95, 5.0, 0.1, 1.6),
                         (3.05, 5.0, 0.1, 1.6)))
"""The robot's start boxed in by four low walls (the visitor, outside, can walk)."""

SCENE_CASES = [
    # (id, file text or bytes, key, problem)
    ("not utf-8", GOOD.encode() + b"\n# caf\xe9\n", "(file)", "not UTF-8"),
    ("nested arrays", "a = " + "[" * 3000 + "]" * 3000, "(syntax)", "nested too deeply"),
    ("too large", GOOD + "#" * (1 << 20), "(file)", "at most"),
    ("name with slash", _sub('name = "scene1"', 'name = "../../etc"'), "name",
     "not an identifier"),
    ("name dots", _sub('name = "scene1"', 'name = ".."'), "name", "not an identifier"),
    ("name hidden", _sub('name = "scene1"', 'name = ".hidden"'), "name", "not an identifier"),
    ("name newline", _sub('name = "scene1"', 'name = "a\\nb"'), "name", "printable"),
    ("name empty", _sub('name = "scene1"', 'name = ""'), "name", "empty"),
    ("name too long", _sub('name = "scene1"', f'name = "{"a" * 65}"'), "name", "longer"),
    ("board name control", _sub('name = "A"', 'name = "A\\u0007"'), "boards[0].name",
     "printable"),
    ("heading nan", _sub("robot_heading = 0.0", "robot_heading = nan"), "task.robot_heading",
     "finite"),
    ("heading inf", _sub("human_heading = 0.0", "human_heading = -inf"), "task.human_heading",
     "finite"),
    ("heading huge", _sub("robot_heading = 0.0", "robot_heading = 1e10"), "task.robot_heading",
     "radians"),
    ("heading degrees", _sub("robot_heading = 0.0", "robot_heading = 90"),
     "task.robot_heading", "radians"),
    ("time limit below a decision", _sub("time_limit = 90.0", "time_limit = 0.01"),
     "task.time_limit", ">= 1"),
    ("time limit huge", _sub("time_limit = 90.0", "time_limit = 1e9"), "task.time_limit",
     "<= 3600"),
    ("arrival radius tiny", _sub("arrival_radius = 0.8", "arrival_radius = 0.01"),
     "task.arrival_radius", ">= 0.2"),
    ("arrival radius covers hall", _sub("arrival_radius = 0.8", "arrival_radius = 100.0"),
     "task.arrival_radius", "already arrived"),
    ("visitor starts arrived", _sub("human_start = [1.5, 6.0]", "human_start = [14.5, 6.0]"),
     "task.arrival_radius", "already arrived"),
    ("hall 500 m", _sub("size = [16.0, 12.0]", "size = [500.0, 500.0]"), "hall.size",
     "at most 200"),
    ("hall too many cells", _sub("size = [16.0, 12.0]", "size = [150.0, 150.0]"), "hall.size",
     "100,000 cells"),
    ("hall huge", _sub("size = [16.0, 12.0]", "size = [1e308, 1e308]"), "hall.size",
     "at most 200 m"),
    ("too many boards for memory", _sub("size = [16.0, 12.0]", "size = [80.0, 50.0]")
     .replace("[[boards]]", "[[boards]]", 1) + _with_boards(8)[len(GOOD):], "boards",
     "MiB"),
    ("too many boards", _with_boards(40), "boards", "at most 32"),
    ("too many obstacles", _with_obstacles(501), "obstacles", "at most 500"),
    ("obstacle height huge", _sub("height = 1.1", "height = 1e300"), "obstacles[0].height",
     "<= 10"),
    ("obstacle radius zero-ish", _sub("radius = 0.45", "radius = 1e-300"),
     "obstacles[0].radius", ">= 0.01"),
    ("obstacle yaw huge", _sub("size = [2.4, 0.8]", "size = [2.4, 0.8]\nyaw = 1e10"),
     "obstacles[1].yaw", "radians"),
    ("obstacle far away", _sub("center = [4.5, 9.5]", "center = [4.5e9, 9.5]"),
     "obstacles[0].center", "far outside"),
    ("polygon too many points", _sub('shape = "box"\ncenter = [8.5, 7.2]\nsize = [2.6, 4.4]',
                                     'shape = "polygon"\npoints = ['
                                     + ", ".join(f"[{8 + (i % 2) * 0.1}, {i * 0.05}]"
                                                 for i in range(100)) + "]"),
     "avoid[0].points", "at most 64"),
    ("polygon no area", _sub('shape = "box"\ncenter = [8.5, 7.2]\nsize = [2.6, 4.4]',
                             'shape = "polygon"\npoints = [[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]'),
     "avoid[0].points", "no area"),
    ("polygon self-crossing", _sub('shape = "box"\ncenter = [8.5, 7.2]\nsize = [2.6, 4.4]',
                                   'shape = "polygon"\n'
                                   'points = [[6.0, 6.0], [10.0, 9.0], [10.0, 6.0], [6.0, 7.0]]'),
     "avoid[0].points", "cross"),
    ("robot walled in", WALLED_IN, "task.robot_start", "cannot drive"),
    ("robot on the visitor", _sub("robot_start = [2.5, 5.0]", "robot_start = [1.5, 6.0]"),
     "task.robot_start", "from the visitor"),
    ("robot touching the visitor", _sub("robot_start = [2.5, 5.0]", "robot_start = [2.1, 6.0]"),
     "task.robot_start", "more than 0.75 m"),
    ("robot start at a wall", _sub("robot_start = [2.5, 5.0]", "robot_start = [0.3, 5.0]"),
     "task.robot_start", "inside an obstacle or a wall"),
    ("value nested in a pair", _sub("center = [4.5, 9.5]", "center = " + "[" * 50 + "]" * 50),
     "obstacles[0].center", "expected [x, y]"),
]


@pytest.mark.parametrize(("case", "text", "key", "problem"), SCENE_CASES,
                         ids=[c[0] for c in SCENE_CASES])
def test_scene_file_refused(workdir, case, text, key, problem):
    scene = workdir / "bad.toml"
    if isinstance(text, bytes):
        scene.write_bytes(text)
    else:
        scene.write_text(text)
    before = listing(workdir)
    code, out, err = run_cli(["export-mjcf", str(scene), "-o", str(workdir / "out.xml")])
    line = assert_refused(code, err, str(scene), key, problem)
    assert len(line) < 400, line
    assert out == ""
    assert listing(workdir) == before


def test_scene_that_is_a_directory(workdir):
    (workdir / "d.toml").mkdir()
    assert_refused(*run_cli(["predict", str(workdir / "d.toml")])[::2], "not a regular file")


def test_shipped_scenes_still_load():
    from guide_sim.scene import BUILTIN_SCENES, load_scene

    for name in BUILTIN_SCENES:
        assert load_scene(name).name == name


def test_big_hall_is_refused_before_allocating(workdir):
    """A 500 x 500 m hall would need ~30 GB; the refusal costs no memory to speak of."""
    scene = workdir / "big.toml"
    scene.write_text(_sub("size = [16.0, 12.0]", "size = [199.0, 199.0]"))
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    code, _, err = run_cli(["predict", str(scene)])
    assert_refused(code, err, "hall.size", "100,000 cells")
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 50_000  # kB


def test_heading_is_wrapped(workdir):
    from guide_sim.scene import load_scene

    scene = workdir / "turned.toml"
    scene.write_text(_sub("robot_heading = 0.0", "robot_heading = 6.0"))
    assert load_scene(scene).task.robot_heading == pytest.approx(6.0 - 2 * 3.141592653589793)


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
def test_argument_refused(workdir, case, argv, needle):
    code, out, err = run_cli(argv)
    assert_refused(code, err, needle)
    assert out == ""
    assert listing(workdir) == set()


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
def test_output_refused_before_work(scene_copy, case, argv, needle):
    workdir = scene_copy.parent
    (workdir / "sub").mkdir()
    before = listing(workdir)
    code, out, err = run_cli(argv)
    assert_refused(code, err, needle)
    assert out == ""
    assert scene_copy.read_text() == GOOD
    assert listing(workdir) == before


def test_symlink_onto_the_scene_refused(scene_copy):
    link = scene_copy.parent / "link.json"
    link.symlink_to(scene_copy)
    code, _, err = run_cli(["run", "F.toml", "--kinematic", "--summary", "link.json"])
    assert_refused(code, err, "input")
    assert scene_copy.read_text() == GOOD


def _make_unwritable(p: Path) -> None:
    """Read-only for this user; for root (who ignores modes) the immutable attribute."""
    if os.geteuid() != 0:
        p.chmod(0o555 if p.is_dir() else 0o444)
        return
    chattr = shutil.which("chattr")
    if chattr is None or subprocess.run([chattr, "+i", str(p)], capture_output=True,
                                        check=False).returncode != 0:
        pytest.skip("running as root without chattr +i: nothing is unwritable")


def _restore(p: Path) -> None:
    if os.geteuid() == 0 and shutil.which("chattr"):
        subprocess.run(["chattr", "-i", str(p)], capture_output=True, check=False)
    p.chmod(0o755 if p.is_dir() else 0o644)


@pytest.mark.parametrize("target", ["file", "directory"])
@pytest.mark.processes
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


# --- real processes: signals, full disk, concurrency -----------------------------------------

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
"""A 100 m walk: a physics trial of many seconds of work, long enough to be interrupted."""


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT],
                         ids=["SIGTERM", "SIGHUP", "SIGINT"])
@pytest.mark.processes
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


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT],
                         ids=["SIGTERM", "SIGHUP", "SIGINT"])
@pytest.mark.parametrize("delay", [0.4, 1.0])
@pytest.mark.processes
def test_signal_while_the_command_line_loads_is_one_line(workdir, sig, delay):
    """A signal while guide-sim is still importing MuJoCo, numba and matplotlib ends it like
    one later: one line, 128 + its number, nothing written."""
    proc = _popen(["run", "scene1", "--kinematic", "--summary", "out.json"], workdir)
    try:
        time.sleep(delay)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    if proc.returncode == 0:  # it finished first: nothing to interrupt
        return
    assert proc.returncode == (130 if sig == signal.SIGINT else 128 + sig), err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert listing(workdir) == set()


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
def test_traceback_free_in_a_real_process(workdir):
    """The in-process cases above, checked once end to end: a real interpreter, a real exit."""
    proc = _popen(["predict", "scene1", "--robot", "nan", "3"], workdir)
    out, err = proc.communicate(timeout=60)
    assert proc.returncode == 2 and out == "" and len(err.strip().splitlines()) == 1, err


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


@pytest.mark.parametrize("prefix", [b"\xef\xbb\xbf", b"\xef\xbb\xbf\n\n", b"\xef\xbb\xbf# c\n"])
def test_a_scene_with_a_byte_order_mark_says_so(workdir, prefix):
    """C30: a UTF-8 BOM (some editors write one) was 'Invalid statement (at line 1,
    column 1)'; the one line names the BOM."""
    (workdir / "bom.toml").write_bytes(prefix + GOOD.encode())
    code, _, err = run_cli(["run", "bom.toml", "--kinematic", "--summary", "s.json"])
    assert_refused(code, err, "bom.toml", "byte order mark (BOM)")
    assert listing(workdir) == {"bom.toml"}

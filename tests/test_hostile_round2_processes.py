"""Hostile cases, second round, that need real processes: full disks (videos, the gesture
sweep), signals, killed studies (nothing left in TMPDIR), Dask addresses and scratch space,
and plug-ins that end a real process.

A full disk is stood in for by a file-size limit (RLIMIT_FSIZE, SIGXFSZ ignored: a write past
it fails with EFBIG), which needs neither root nor a mount. Every process started here runs in
a session of its own and is killed at the end of its test if it is still there.
"""

from __future__ import annotations

import contextlib
import os
import resource
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

from guide_sim.scene import SCENES_DIR
from guide_sim.study.store import TRIALS_FILE
from tests.test_hostile_inputs import GOOD, REPO, listing

SHORT = GOOD.replace("time_limit = 90.0", "time_limit = 3.0")
_STARTED: list[subprocess.Popen] = []


@pytest.fixture(autouse=True)
def _kill_leftovers():
    yield
    while _STARTED:
        proc = _STARTED.pop()
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def _env(tmpdir: Path | None = None) -> dict[str, str]:
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    if tmpdir is not None:
        env["TMPDIR"] = str(tmpdir)
    return env


def _popen(args: list[str], cwd: Path, *, tmpdir: Path | None = None,
           limit: int | None = None) -> subprocess.Popen:
    def setup() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        if limit is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    proc = subprocess.Popen([sys.executable, "-m", "guide_sim", *args], cwd=cwd,
                            env=_env(tmpdir), stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, preexec_fn=setup, start_new_session=True)
    _STARTED.append(proc)
    return proc


def _one_line(proc: subprocess.Popen, code: int, *needles: str, timeout: float = 180) -> str:
    _, err = proc.communicate(timeout=timeout)
    lines = err.strip().splitlines()
    assert proc.returncode == code, err
    assert len(lines) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


@pytest.fixture
def workdir(tmp_path):
    (tmp_path / "S.toml").write_text(SHORT)
    tmpdir = tmp_path / "tmp"
    tmpdir.mkdir()
    return tmp_path


def _gl_works() -> bool:
    from guide_sim.scene import load_scene
    from guide_sim.sim.render import HallRenderer, RenderingUnavailableError
    from guide_sim.sim.world import build_model

    try:
        HallRenderer(build_model(load_scene("scene1")), 64, 48).close()
    except RenderingUnavailableError:
        return False
    return True


needs_gl = pytest.mark.skipif("not _gl_works()", reason="no OpenGL backend (EGL)")


# --- full disks --------------------------------------------------------------------------------


@needs_gl
@pytest.mark.parametrize(("case", "args", "limit"), [
    ("D03 run video", ["run", "S.toml", "--planner", "apf", "--video", "v.mp4"], 60_000),
    ("D19 video and summary", ["run", "S.toml", "--planner", "apf", "--video", "v.mp4",
                               "--summary", "s.json"], 60_000),
    ("D20 gesture video", ["gesture", "S.toml", "--target", "C", "--video", "g.mp4"], 30_000),
], ids=lambda x: x if isinstance(x, str) else "")
@pytest.mark.processes
def test_a_full_disk_leaves_no_truncated_video(workdir, case, args, limit):
    """One line (no ffmpeg messages), exit 2, no .mp4 and no temporary file."""
    proc = _popen(args, workdir, tmpdir=workdir / "tmp", limit=limit)
    _one_line(proc, 2, "cannot write")
    assert listing(workdir) == {"S.toml", "tmp"}


@pytest.mark.processes
def test_a_full_disk_leaves_no_partial_gesture_set(workdir):
    """D06, D18: gestures.jsonl, gestures.md and the heat maps all appear or none does; an
    --out directory the run created is removed again."""
    args = ["gestures", "S.toml", "--azimuth", "-30:30:30", "--elevation", "0:0:1",
            "--distance", "2", "--out", "o", "--no-progress"]
    proc = _popen(args, workdir, tmpdir=workdir / "tmp", limit=12_000)
    _one_line(proc, 2, "cannot write")
    assert listing(workdir) == {"S.toml", "tmp"}
    (workdir / "o").mkdir()
    (workdir / "o" / "gestures.md").write_text("old report\n")
    proc = _popen(args, workdir, tmpdir=workdir / "tmp", limit=12_000)
    _one_line(proc, 2, "cannot write")
    assert listing(workdir / "o") == {"gestures.md"}  # the old set untouched, nothing added
    assert (workdir / "o" / "gestures.md").read_text() == "old report\n"


# --- signals -----------------------------------------------------------------------------------


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT],
                         ids=["SIGTERM", "SIGHUP", "SIGINT"])
@pytest.mark.processes
def test_a_signal_during_gestures_leaves_no_new_directory(workdir, sig):
    """SG05, SG06: the new, empty --out directory is removed with the temporary files."""
    proc = _popen(["gestures", "S.toml", "--out", "o", "--no-progress"], workdir)
    deadline = time.monotonic() + 60
    while not (workdir / "o").exists() and time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    time.sleep(1.0)  # into the sweep
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(sig)
    _one_line(proc, 130 if sig == signal.SIGINT else 128 + sig, timeout=60)
    assert listing(workdir) == {"S.toml", "tmp"}


def _wait_for_lines(out: Path, n: int, proc: subprocess.Popen, timeout: float = 120) -> None:
    f = out / TRIALS_FILE
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if f.exists() and f.read_bytes().count(b"\n") >= n:
            return
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    raise AssertionError(f"fewer than {n} trials after {timeout} s")


def _children(pid: int) -> list[int]:
    out = []
    with contextlib.suppress(FileNotFoundError):
        for task in Path(f"/proc/{pid}/task").iterdir():
            out += [int(c) for c in (task / "children").read_text().split()]
    return out


def _alive(pid: int) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except (FileNotFoundError, ProcessLookupError):
        return False


def _gone(pids: list[int], timeout: float = 15) -> bool:
    deadline = time.monotonic() + timeout
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return not any(_alive(p) for p in pids)


STUDY = ["experiment", "--kinematic", "--scenes", "scene1", "--planners", "mcts,apf",
         "--trials", "12", "--workers", "2", "--out", "o", "--no-progress"]


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGTERM, signal.SIGINT],
                         ids=["SIGKILL", "SIGTERM", "SIGINT"])
@pytest.mark.processes
def test_a_stopped_or_killed_local_study_leaves_nothing_in_tmpdir(workdir, sig):
    """E50, E55, E57, SG: no pymp-* listener, no scene copy, no worker left, whatever stops
    the study (SIGKILL of the parent alone included); the resumed study completes, and leaves
    nothing either."""
    tmpdir = workdir / "tmp"
    proc = _popen(STUDY, workdir, tmpdir=tmpdir)
    _wait_for_lines(workdir / "o", 3, proc)
    workers = _children(proc.pid)
    assert workers
    os.kill(proc.pid, sig)  # the parent only
    proc.communicate(timeout=60)
    assert _gone(workers)
    assert list(tmpdir.iterdir()) == []
    proc = _popen(STUDY, workdir, tmpdir=tmpdir)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    assert (workdir / "o" / TRIALS_FILE).read_bytes().count(b"\n") == 24
    assert list(tmpdir.iterdir()) == []


@pytest.mark.processes
def test_a_killed_worker_names_its_trial_and_the_others_finish(workdir):
    proc = _popen(STUDY, workdir, tmpdir=workdir / "tmp")
    _wait_for_lines(workdir / "o", 3, proc)
    victim = _children(proc.pid)[0]
    os.kill(victim, signal.SIGKILL)
    line = _one_line(proc, 2, "a worker process died (killed by SIGKILL)", "rerun")
    assert "1 trials lost (scene" in line
    lines = (workdir / "o" / TRIALS_FILE).read_bytes().count(b"\n")
    assert lines >= 3
    assert list((workdir / "tmp").iterdir()) == []


# --- plug-ins that end a real process ----------------------------------------------------------

PLUGIN = """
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
def test_a_plugin_cannot_end_or_hang_a_real_run(workdir, cls, needle):
    """P19, P14: a real `guide-sim run` exits 2 with one line, its plug-in's process gone."""
    (workdir / "pp.py").write_text(PLUGIN)
    proc = _popen(["run", "S.toml", "--kinematic", "--planner", f"pp:{cls}", "--summary",
                   "s.json", "--plugin-timeout", "1"], workdir)
    _one_line(proc, 2, f"pp:{cls}", needle)
    assert not (workdir / "s.json").exists()


# --- Dask --------------------------------------------------------------------------------------


def _silent_server() -> tuple[socket.socket, int]:
    """A TCP port that accepts connections and never answers (not a Dask scheduler)."""
    srv = socket.socket()
    srv.bind(("127.0.0.1", 0))
    srv.listen(8)
    held: list[socket.socket] = []

    def accept() -> None:
        with contextlib.suppress(OSError):
            while True:
                held.append(srv.accept()[0])

    threading.Thread(target=accept, daemon=True).start()
    return srv, srv.getsockname()[1]


DASK_STUDY = ["experiment", "--kinematic", "--scenes", "scene1", "--planners", "apf",
              "--trials", "1", "--workers", "1", "--out", "o", "--no-progress", "--executor",
              "dask"]


@pytest.mark.parametrize("address", [
    "not an address", "http://127.0.0.1:80", "inproc://nothing", "tcp://127.0.0.1:99999",
    "tcp://127.0.0.1", "tcp://:8786", "ws://127.0.0.1:8786", "tcp://127.0.0.1:0", " "])
@pytest.mark.processes
def test_a_malformed_dask_address_is_refused_before_anything(workdir, address, monkeypatch):
    """E02, E09, E10 and variants: refused by its form, before any connection."""
    pytest.importorskip("distributed")
    from tests.test_hostile_inputs import assert_refused, run_cli

    monkeypatch.chdir(workdir)
    assert_refused(*run_cli([*DASK_STUDY, "--address", address])[::2], "--address")
    assert listing(workdir) == {"S.toml", "tmp"}


@pytest.mark.parametrize("address", ["tcp://127.0.0.1:9", "tls://127.0.0.1:8786", "SILENT"])
@pytest.mark.processes
def test_a_bad_dask_address_is_one_line_and_exit_2(workdir, address):
    """E04, E05 and a port where something silent listens: one line, exit 2, no
    Client.__del__ traceback afterwards, nothing written (the process must end on its own
    well within the timeout)."""
    pytest.importorskip("distributed")
    srv = None
    if address == "SILENT":
        srv, port = _silent_server()
        address = f"tcp://127.0.0.1:{port}"
    try:
        proc = _popen([*DASK_STUDY, "--address", address], workdir, tmpdir=workdir / "tmp")
        _one_line(proc, 2, "--address", timeout=60)
    finally:
        if srv is not None:
            srv.close()
    assert listing(workdir) == {"S.toml", "tmp"}
    assert list((workdir / "tmp").iterdir()) == []


@pytest.mark.processes
def test_a_dask_study_with_a_plugin_leaves_no_scratch_space(workdir):
    """E08, X04, E52: a LocalCluster study with a plug-in from the current directory runs;
    Dask's scratch space (dask-scratch-space/global.lock) is not left in TMPDIR, and a stale
    one of a killed run is removed."""
    pytest.importorskip("distributed")
    tmpdir = workdir / "tmp"
    dead = subprocess.Popen([sys.executable, "-c", "pass"])
    dead.wait()
    stale = tmpdir / f"guide-sim-dask-{dead.pid}-abc"
    (stale / "dask-scratch-space").mkdir(parents=True)
    (stale / "dask-scratch-space" / "global.lock").touch()
    (workdir / "pp.py").write_text(PLUGIN + """
class Stand:
    name = "stand"
    def __init__(self, layout):
        pass
    def command(self, obs):
        return Command(LEADING, np.asarray(obs.robot_xy, float) + 0.5)
""")
    argv = [*DASK_STUDY[:5], "apf,pp:Stand", *DASK_STUDY[6:]]
    argv[argv.index("--scenes") + 1] = str(SCENES_DIR / "scene1.toml")
    proc = _popen(argv, workdir, tmpdir=tmpdir)
    _, err = proc.communicate(timeout=300)
    assert proc.returncode == 0, err
    rows = (workdir / "o" / TRIALS_FILE).read_text().splitlines()
    assert len(rows) == 2 and any('"planner": "pp:Stand"' in r for r in rows)
    assert list(tmpdir.iterdir()) == []


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
@pytest.mark.processes
def test_a_signal_while_a_plugin_blocks_stops_the_run_and_its_process(workdir, sig):
    """The plug-in's process ignores the signal (it is guide-sim's); guide-sim stops it."""
    (workdir / "pp.py").write_text(PLUGIN)
    proc = _popen(["run", "S.toml", "--kinematic", "--planner", "pp:Sleep", "--summary",
                   "s.json", "--plugin-timeout", "600"], workdir)
    deadline = time.monotonic() + 60
    while not _children(proc.pid) and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(2.0)  # past the check of the import: the trial's plug-in process blocks
    hosts = _children(proc.pid)
    assert hosts, proc.communicate()
    os.killpg(proc.pid, sig)  # the whole group, as a terminal or a service manager does
    _one_line(proc, 130 if sig == signal.SIGINT else 128 + sig, timeout=60)
    assert _gone(hosts)
    assert not (workdir / "s.json").exists()

"""The command line loads only what the named subcommand needs, and its help still lists all."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from guide_sim.cli import COMMANDS, build_parser
from tests.hostile import REPO, listing

HEAVY = ("matplotlib", "mujoco", "dask", "navground", "guide_sim.study.calibration",
         "guide_sim.gesture_bench.report")


def _loaded_by(argv: list[str]) -> set[str]:
    """The HEAVY modules a fresh interpreter holds after building the parser for ``argv``."""
    code = ("import sys; from guide_sim.cli import build_parser; "
            f"build_parser({argv!r}); "
            f"print(' '.join(m for m in {HEAVY!r} if m in sys.modules))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True).stdout
    return set(out.split())


@pytest.mark.parametrize(("argv", "must_not"), [
    (["run", "scene1"], {"matplotlib", "dask", "guide_sim.study.calibration",
                         "guide_sim.gesture_bench.report"}),
    (["experiment", "--help"], {"matplotlib", "mujoco", "guide_sim.gesture_bench.report"}),
    (["--version"], set(HEAVY)),
])
@pytest.mark.processes
def test_a_named_command_loads_its_module_alone(argv, must_not):
    assert not _loaded_by(argv) & must_not


def test_help_and_a_mistyped_command_list_every_subcommand():
    for argv in ([], ["--help"], ["bogus"]):
        sub = next(a for a in build_parser(argv)._actions if a.dest == "command")
        assert list(sub.choices) == list(COMMANDS)
    sub = next(a for a in build_parser(["show"])._actions if a.dest == "command")
    assert list(sub.choices) == ["show"]


@pytest.mark.processes
def test_the_console_script_runs_a_command_parsed_alone(tmp_path):
    res = subprocess.run([sys.executable, "-m", "guide_sim", "run", "scene1", "--kinematic",
                          "--seed", "1", "--summary", str(tmp_path / "s.json")],
                         capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stderr
    assert (tmp_path / "s.json").is_file() and "scene1" in res.stdout


def test_a_signal_inside_an_extension_modules_initialisation_is_still_one_line(
        monkeypatch, capsys):
    """A startup signal whose exception an extension module's initialisation turns into an
    ImportError (pybind11: "initialization failed", as MuJoCo's do) ends the command as the
    signal: one line, 128 + its number."""
    import signal

    import guide_sim.__main__ as entry_point
    import guide_sim.cli

    def load_hit_by_sighup(argv):
        try:
            entry_point._raise_startup_signal(signal.SIGHUP, None)
        except BaseException as e:
            raise ImportError("initialization failed") from e

    handlers = {s: signal.getsignal(s) for s in entry_point.STARTUP_SIGNALS}
    try:
        monkeypatch.setattr(entry_point, "_received", [])
        monkeypatch.setattr(guide_sim.cli, "build_parser", load_hit_by_sighup)
        monkeypatch.setattr(sys, "argv", ["guide-sim", "run", "scene1"])
        assert entry_point.entry() == 128 + signal.SIGHUP
        assert capsys.readouterr().err == "guide-sim: terminated by SIGHUP\n"
        monkeypatch.setattr(entry_point, "_received", [])  # no signal: a bug, raised
        monkeypatch.setattr(guide_sim.cli, "build_parser",
                            lambda argv: (_ for _ in ()).throw(ImportError("broken")))
        with pytest.raises(ImportError, match="broken"):
            entry_point.entry()
    finally:  # the entry point leaves its handlers to the process it ends
        for s, handler in handlers.items():
            signal.signal(s, handler)


# --- hostile: a signal while the command line loads -------------------------------------------

@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """An empty current directory; the test checks that nothing appears in it."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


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


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT],
                         ids=["SIGTERM", "SIGHUP", "SIGINT"])
@pytest.mark.parametrize("delay", [0.4, 1.0])
@pytest.mark.processes
@pytest.mark.hostile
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


# --- hostile output streams, missing extras, modules run as scripts --------------------------

import errno  # noqa: E402

from guide_sim import cli  # noqa: E402


def _guide_sim(argv: list[str], *, stdout=subprocess.PIPE, close_stdout: bool = False,
               env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "guide_sim", *argv], stdout=stdout,
                          stderr=subprocess.PIPE, text=True, check=False, env=env, timeout=300,
                          preexec_fn=(lambda: os.close(1)) if close_stdout else None)


@pytest.mark.hostile
@pytest.mark.parametrize("argv", [["--version"], ["--help"], ["run", "--help"],
                                  ["experiment", "--list-keys"],
                                  ["experiment", "--list-keys", "--markdown"],
                                  ["predict", "scene1", "--json"]],
                         ids=lambda a: " ".join(a))
@pytest.mark.processes
def test_stdout_on_a_full_device_is_one_line_and_exit_2(argv):
    with open("/dev/full", "w") as full:
        res = _guide_sim(argv, stdout=full)
    assert res.returncode == 2, res.stderr
    assert res.stderr == "guide-sim: error: cannot write to stdout: No space left on device\n"


@pytest.mark.hostile
@pytest.mark.parametrize("argv", [["--version"], ["experiment", "--list-keys"]])
@pytest.mark.processes
def test_a_closed_stdout_is_one_line_and_exit_2_never_a_silent_0(argv):
    res = _guide_sim(argv, close_stdout=True)
    assert res.returncode == 2
    assert res.stderr.startswith("guide-sim: error: cannot write to stdout")
    assert len(res.stderr.splitlines()) == 1


@pytest.mark.hostile
@pytest.mark.processes
def test_a_reader_that_goes_away_is_the_quiet_closed_pipe_convention():
    proc = subprocess.Popen([sys.executable, "-m", "guide_sim", "experiment", "--list-keys",
                             "--markdown"], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    proc.stdout.close()  # before the command writes: every write then meets a closed pipe
    assert proc.wait(timeout=120) == 141
    assert proc.stderr.read() == b""


class _Full:
    """A stdout on a full device: every write and flush fails."""

    def write(self, text: str) -> int:
        raise OSError(errno.ENOSPC, "No space left on device")

    def flush(self) -> None:
        raise OSError(errno.ENOSPC, "No space left on device")


@pytest.mark.hostile
@pytest.mark.parametrize("argv", [
    ["run", "scene1", "--kinematic"],
    ["experiment", "--list-keys"],
    ["predict", "scene1", "--json"],
    ["gesture", "scene1", "--target", "C", "--json"],
], ids=lambda a: a[0])
def test_every_command_whose_stdout_fails_says_so_in_one_line(argv, monkeypatch, capsys):
    monkeypatch.setattr(sys, "stdout", _Full())
    assert cli.main(argv) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == ["guide-sim: error: cannot write to stdout: No space left on device"]


@pytest.mark.hostile
@pytest.mark.parametrize(("module", "argv"), [
    ("guide_sim.summary.text", ["--help"]),
    ("guide_sim.summary.text", ["out.md"]),
    ("guide_sim.bench.world", ["--help"]),
    ("guide_sim.study.worker", []),
    ("guide_sim.study.worker", ["--help"]),
    ("guide_sim.study.worker", ["1", "2", "x"]),
])
@pytest.mark.processes
def test_a_module_that_looks_like_a_command_line_refuses_arguments(module, argv, tmp_path):
    res = subprocess.run([sys.executable, "-m", module, *argv], capture_output=True,
                         text=True, check=False, timeout=120, cwd=tmp_path)
    assert res.returncode == 2 and res.stdout == ""
    assert len(res.stderr.splitlines()) == 1 and f"python -m {module}: error:" in res.stderr
    assert not list(tmp_path.iterdir())


@pytest.mark.hostile
@pytest.mark.processes
def test_a_module_printing_docs_fails_in_one_line_on_a_full_device():
    with open("/dev/full", "w") as full:
        res = subprocess.run([sys.executable, "-m", "guide_sim.summary.text"],
                             stdout=full, stderr=subprocess.PIPE, text=True, check=False)
    assert res.returncode == 2 and "cannot write to stdout" in res.stderr


@pytest.fixture(scope="module")
def without_extras(tmp_path_factory) -> dict:
    """An environment where the optional libraries (the extras bench, sfm, dask) cannot be
    imported: as the wheel installed without extras."""
    d = tmp_path_factory.mktemp("no_extras")
    for module in ("mdptoolbox", "navground", "dask", "distributed"):
        (d / module).mkdir()
        (d / module / "__init__.py").write_text("raise ImportError('not installed')\n")
    env = dict(os.environ)
    env["PYTHONPATH"] = os.pathsep.join([str(d), *filter(None, [env.get("PYTHONPATH")]),
                                         os.getcwd()])
    return env


@pytest.mark.hostile
@pytest.mark.parametrize(("argv", "extra"), [
    (["bench"], "guide-sim[bench]"),
    (["bench", "--only", "prediction"], "guide-sim[bench]"),
    (["bench", "--only", "crowd"], "guide-sim[sfm]"),
    (["bench", "--only", "growth"], "guide-sim[sfm]"),
    (["run", "scene1", "--kinematic", "--visitor", "sfm"], "guide-sim[sfm]"),
    (["run", "scene1", "--kinematic", "--set", "bystanders.count=2"], "guide-sim[sfm]"),
    (["experiment", "--kinematic", "--scenes", "scene1", "--planners", "apf", "--trials", "1",
      "--executor", "dask", "--out", "o"], "guide-sim[dask]"),
], ids=lambda a: " ".join(a) if isinstance(a, list) else a)
@pytest.mark.processes
def test_without_extras_a_command_names_the_extra_it_needs(argv, extra, without_extras,
                                                          tmp_path):
    res = subprocess.run([sys.executable, "-m", "guide_sim", *argv], capture_output=True,
                         text=True, check=False, timeout=300, env=without_extras, cwd=tmp_path)
    assert res.returncode == 2, res.stderr
    assert len(res.stderr.splitlines()) == 1 and extra in res.stderr
    assert not list(tmp_path.iterdir())


@pytest.mark.hostile
@pytest.mark.parametrize("argv", [["run", "scene1", "--kinematic"], ["--version"],
                                  ["show", "scene1", "-o", "x.png"]])
@pytest.mark.processes
def test_without_extras_the_other_commands_work(argv, without_extras, tmp_path):
    res = subprocess.run([sys.executable, "-m", "guide_sim", *argv], capture_output=True,
                         text=True, check=False, timeout=300, env=without_extras, cwd=tmp_path)
    assert res.returncode == 0, res.stderr


@pytest.mark.hostile
@pytest.mark.parametrize("module", sorted(set(COMMANDS.values())))
@pytest.mark.processes
def test_a_command_module_run_as_a_script_is_that_command(module, tmp_path):
    res = subprocess.run([sys.executable, "-m", f"guide_sim.cli.{module}", "--no-such-flag"],
                         capture_output=True, text=True, check=False, timeout=120,
                         cwd=tmp_path)
    assert res.returncode == 2 and res.stdout == ""
    assert len(res.stderr.splitlines()) == 1 and res.stderr.startswith("guide-sim: error:")

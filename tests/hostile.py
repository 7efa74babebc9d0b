"""Helpers the hostile cases share (in the test files of their subjects, marked ``hostile``):
the command line run in this process, its refusal checked as one line, directory listings,
unwritable paths and an alarm against blocking; the command line in a child process, its
children and their end."""

from __future__ import annotations

import contextlib
import io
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


# --- the command line in a child process ------------------------------------------------------

STARTED: list[subprocess.Popen] = []
"""Every child ``popen_cli`` started; conftest.py kills what a failed test left running."""


def kill_started() -> None:
    """Kill the session of each child still running (a test that failed half-way)."""
    while STARTED:
        proc = STARTED.pop()
        if proc.poll() is None:
            with contextlib.suppress(ProcessLookupError):
                os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


def child_env(tmpdir: Path | None = None) -> dict[str, str]:
    """This environment with the checkout first on PYTHONPATH (and TMPDIR if given)."""
    env = dict(os.environ)
    env["PYTHONPATH"] = str(REPO) + os.pathsep + env.get("PYTHONPATH", "")
    if tmpdir is not None:
        env["TMPDIR"] = str(tmpdir)
    return env


def popen_cli(args: list[str], cwd: Path, *, tmpdir: Path | None = None,
              limit: int | None = None) -> subprocess.Popen:
    """``python -m guide_sim args`` in its own session (files capped at ``limit`` bytes)."""
    def setup() -> None:
        signal.signal(signal.SIGINT, signal.SIG_DFL)
        if limit is not None:
            signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
            resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    proc = subprocess.Popen([sys.executable, "-m", "guide_sim", *args], cwd=cwd,
                            env=child_env(tmpdir), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, preexec_fn=setup,
                            start_new_session=True)
    STARTED.append(proc)
    return proc


def one_line(proc: subprocess.Popen, code: int, *needles: str, timeout: float = 180) -> str:
    """The child's exit status is ``code`` and its stderr one line holding every needle."""
    _, err = proc.communicate(timeout=timeout)
    lines = err.strip().splitlines()
    assert proc.returncode == code, err
    assert len(lines) == 1 and "Traceback" not in err, err
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


def scene_workdir(tmp_path: Path, scene_text: str) -> Path:
    """``tmp_path`` holding ``S.toml`` and an empty ``tmp/``."""
    (tmp_path / "S.toml").write_text(scene_text)
    (tmp_path / "tmp").mkdir()
    return tmp_path


def children_of(pid: int) -> list[int]:
    out = []
    with contextlib.suppress(FileNotFoundError):
        for task in Path(f"/proc/{pid}/task").iterdir():
            out += [int(c) for c in (task / "children").read_text().split()]
    return out


def alive(pid: int) -> bool:
    """The process exists and is no zombie."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except (FileNotFoundError, ProcessLookupError):
        return False


def gone(pids: list[int], timeout: float = 15) -> bool:
    """Every one of ``pids`` has ended within ``timeout`` seconds."""
    deadline = time.monotonic() + timeout
    while any(alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return not any(alive(p) for p in pids)

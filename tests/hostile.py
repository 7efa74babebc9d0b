"""Helpers the hostile cases share (in the test files of their subjects, marked ``hostile``):
the command line run in this process, its refusal checked as one line, directory listings,
unwritable paths and an alarm against blocking."""

from __future__ import annotations

import contextlib
import io
import os
import shutil
import signal
import subprocess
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

"""The `guide-sim` command: argument parsing and printing; the work lives in the library.

One module per subcommand, each with ``add_parser(subparsers)`` and ``main(args) -> int``; a
new command is a new module listed in COMMANDS. A module is named after its subcommand but for
``gesture`` (single_gesture: one gesture) and ``gestures`` (gesture_sweep: a sweep of them).
A command line that names its subcommand loads that module alone (``guide-sim run`` does not
load the study, the calibration or matplotlib), ``--version`` none; ``--help`` loads them all.

Exit status (docs/cli.md): 0 when the command did its work, 2 for bad input (one line on
stderr, argparse's own errors included: the usage is behind ``--help``), 1 for a bug,
130 / 143 / 129 when interrupted by SIGINT / SIGTERM / SIGHUP (temporary files removed).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import signal
import sys
from collections.abc import Iterator, Sequence
from typing import NoReturn

from guide_sim.common.errors import GuideSimError
from guide_sim.common.provenance import package_version
from guide_sim.common.streams import UnwritableStreamError, guarded_streams, silence
from planner.registry import Registry

COMMANDS: Registry[str] = Registry("command", {
    "run": "run",
    "experiment": "experiment",
    "report": "report",
    "compare": "compare",
    "calibrate": "calibrate",
    "predict": "predict",
    "gesture": "single_gesture",
    "gestures": "gesture_sweep",
    "show": "show",
    "export-mjcf": "export_mjcf",
    "bench": "bench",
    "halls": "halls",
}, error=GuideSimError)
"""Each subcommand and its module in guide_sim.cli, in the order ``--help`` lists them."""

PROG = "guide-sim"

TERMINATING_SIGNALS = (signal.SIGTERM, signal.SIGHUP)
"""Signals turned into an orderly exit, so outputs' temporary files are removed as on Ctrl-C."""


class ArgumentParser(argparse.ArgumentParser):
    """argparse with errors as one line on stderr, ``guide-sim: error: ...``, exit status 2."""

    def error(self, message: str) -> NoReturn:
        sub = self.prog.removeprefix(PROG).strip()
        where = f"{sub}: " if sub else ""
        flat = " ".join(message.split())
        self.exit(2, f"{PROG}: error: {where}{flat} (see {self.prog} --help)\n")


class Terminated(BaseException):
    """A terminating signal arrived; unwinding removes temporary files like Ctrl-C does."""

    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


def _raise_terminated(signum: int, _frame: object) -> None:
    raise Terminated(signum)


@contextlib.contextmanager
def _terminating_signals_unwind() -> Iterator[None]:
    """While the command runs, SIGTERM and SIGHUP raise Terminated (restored afterwards)."""
    previous = {}
    for s in TERMINATING_SIGNALS:
        with contextlib.suppress(ValueError, OSError):  # not the main thread: leave as is
            previous[s] = signal.signal(s, _raise_terminated)
    try:
        yield
    finally:
        for s, handler in previous.items():
            signal.signal(s, handler)


def _commands_to_load(argv: Sequence[str] | None) -> list[str]:
    """The subcommands whose modules ``argv`` needs: the one it starts with, none for a bare
    ``--version``, else all (``--help``, a mistyped command: the usage lists them all)."""
    if argv is not None and list(argv) == ["--version"]:
        return []
    if argv and argv[0] in COMMANDS:
        return [argv[0]]
    return list(COMMANDS)


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The parser of every subcommand, or of the one ``argv`` starts with (loading it alone)."""
    parser = ArgumentParser(
        prog=PROG,
        description="A physics-simulated humanoid tour-guide robot and its guiding planners.")
    parser.add_argument("--version", action="version", version=f"{PROG} {package_version()}",
                        help="print the installed package's version and exit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=ArgumentParser)
    for name in _commands_to_load(argv):
        importlib.import_module(f"guide_sim.cli.{COMMANDS[name]}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None, parser: argparse.ArgumentParser | None = None
         ) -> int:
    """Run the command line ``argv`` (default: the process's), with ``parser`` if built.

    Standard output or error that cannot be written (a full device, a closed descriptor)
    ends the command with one line and exit status 2 (guide_sim.cli.streams), also for
    ``--version`` and ``--help``; a reader that went away ends it quietly with 141."""
    argv = sys.argv[1:] if argv is None else list(argv)
    try:
        with guarded_streams():
            return _main(argv, parser)
    except UnwritableStreamError as e:
        silence(sys.stdout)
        with contextlib.suppress(Exception):
            print(f"{PROG}: error: {e}", file=sys.stderr, flush=True)
        silence(sys.stderr)
        return 2
    except BrokenPipeError:
        silence(sys.stdout)
        return 141


def _main(argv: list[str], parser: argparse.ArgumentParser | None) -> int:
    parser = build_parser(argv) if parser is None else parser
    try:
        args = parser.parse_args(argv)
    except SystemExit as e:  # --version, --help, a usage error: said, then flushed here
        sys.stdout.flush()
        if e.code is None or isinstance(e.code, int):
            raise
        raise SystemExit(2) from None
    try:
        with _terminating_signals_unwind():
            return args.func(args)
    except UnwritableStreamError:
        raise
    except GuideSimError as e:
        print(f"{PROG}: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"{PROG}: interrupted", file=sys.stderr)
        return 130
    except Terminated as e:
        print(f"{PROG}: terminated by {signal.Signals(e.signum).name}", file=sys.stderr)
        return 128 + e.signum
    except BrokenPipeError:
        # The reader of stdout went away (e.g. `| head`): nothing left to say to it.
        silence(sys.stdout)
        return 141


def run_as_script(command: str) -> NoReturn:
    """``python -m guide_sim.cli.MODULE ARGS``: the same as ``guide-sim COMMAND ARGS``."""
    sys.exit(main([command, *sys.argv[1:]]))


if __name__ == "__main__":
    sys.exit(main())

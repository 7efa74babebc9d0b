"""``python -m guide_sim`` and the ``guide-sim`` console script.

Loading the command line takes a second or more (MuJoCo, numba, matplotlib); a Ctrl-C,
SIGTERM or SIGHUP that arrives meanwhile ends the command as cleanly as one that arrives
later: one line on stderr and exit status 130 / 143 / 129, no traceback (docs/cli.md).
"""

import signal
import sys

STARTUP_SIGNALS = (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)


class _StartupSignal(BaseException):
    def __init__(self, signum: int) -> None:
        super().__init__(signum)
        self.signum = signum


_received: list[int] = []
"""The startup signals that arrived, in order."""


def _raise_startup_signal(signum: int, _frame: object) -> None:
    _received.append(signum)
    raise _StartupSignal(signum)


def _stopped_by(signum: int) -> int:
    what = ("interrupted" if signum == signal.SIGINT
            else f"terminated by {signal.Signals(signum).name}")
    print(f"guide-sim: {what}", file=sys.stderr)
    return 128 + signum


def entry() -> int:
    """Load the command line with the startup signals caught, then run it."""
    previous = {s: signal.signal(s, _raise_startup_signal) for s in STARTUP_SIGNALS}
    try:
        from guide_sim.cli import build_parser, main
        parser = build_parser(sys.argv[1:])
    except _StartupSignal as e:
        return _stopped_by(e.signum)
    except Exception:
        # A signal raised inside an extension module's initialisation comes out as that
        # module's ImportError ("initialization failed", MuJoCo's pybind11 modules).
        if _received:
            return _stopped_by(_received[0])
        raise
    for s, handler in previous.items():
        signal.signal(s, handler)
    return main(sys.argv[1:], parser)


if __name__ == "__main__":
    sys.exit(entry())

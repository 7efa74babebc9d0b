"""Standard output and error that cannot be written end the command in one line, exit 2.

While a command runs, ``sys.stdout`` and ``sys.stderr`` are wrapped so that a write or flush
that fails (a full device, ``> /dev/full``; an I/O error; a closed descriptor) raises
:class:`UnwritableStreamError`, a GuideSimError (one line on stderr where stderr still takes it,
exit status 2), instead of a traceback from ``print`` or, for output still buffered at exit,
a silent 0. A reader that went away (``| head``) stays the shell's convention: a
BrokenPipeError, which the command line ends quietly with 141.
"""

from __future__ import annotations

import contextlib
import errno
import os
import sys
from collections.abc import Callable, Iterator, Sequence
from typing import Any, TextIO

from guide_sim.common.errors import GuideSimError


class UnwritableStreamError(GuideSimError):
    """stdout or stderr could not be written."""

    def __init__(self, name: str, error: OSError) -> None:
        why = error.strerror or os.strerror(error.errno or errno.EIO)
        super().__init__(f"cannot write to {name}: {why}")
        self.stream = name


class GuardedStream:
    """A text stream whose failed writes and flushes raise UnwritableStreamError (BrokenPipeError
    passes as it is); everything else is the wrapped stream's."""

    def __init__(self, stream: TextIO, name: str) -> None:
        self._stream, self._name = stream, name

    def _failed(self, e: OSError) -> UnwritableStreamError:
        return UnwritableStreamError(self._name, e)

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except BrokenPipeError:
            raise
        except OSError as e:
            raise self._failed(e) from None

    def writelines(self, lines: Any) -> None:
        for line in lines:
            self.write(line)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except BrokenPipeError:
            raise
        except OSError as e:
            raise self._failed(e) from None

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


class _Closed:
    """What Python gives as sys.stdout / sys.stderr when the descriptor was closed at start
    (None, which print() skips silently): a stream every write to which fails."""

    def write(self, text: str) -> int:
        if not text:
            return 0
        raise OSError(errno.EBADF, "the descriptor is closed")

    def flush(self) -> None:
        return None


def silence(stream: TextIO | GuardedStream | None) -> None:
    """Point a stream's descriptor at /dev/null and drop what it still buffers, so that the
    interpreter's flush at exit neither fails again nor prints "Exception ignored"."""
    inner = getattr(stream, "_stream", stream)
    if inner is None or isinstance(inner, _Closed):
        return
    with contextlib.suppress(Exception):
        fd = inner.fileno()
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, fd)
        os.close(null)
    with contextlib.suppress(Exception):
        inner.flush()


@contextlib.contextmanager
def guarded_streams() -> Iterator[None]:
    """Within the block, sys.stdout and sys.stderr are GuardedStreams; at its end stdout is
    flushed, so that output still buffered fails here rather than at exit."""
    saved = sys.stdout, sys.stderr
    if not isinstance(sys.stdout, GuardedStream):
        sys.stdout = GuardedStream(sys.stdout or _Closed(), "stdout")  # type: ignore
    if not isinstance(sys.stderr, GuardedStream):
        sys.stderr = GuardedStream(sys.stderr or _Closed(), "stderr")  # type: ignore
    try:
        yield
        sys.stdout.flush()
    finally:
        sys.stdout, sys.stderr = saved


def run_guarded(run: Callable[[], object], prog: str) -> int:
    """``run()`` with guarded streams: 0, or 2 after one line when stdout or stderr cannot be
    written, or 141 quietly when stdout's reader went away."""
    try:
        with guarded_streams():
            run()
        return 0
    except UnwritableStreamError as e:
        silence(sys.stdout)
        with contextlib.suppress(Exception):
            print(f"{prog}: error: {e}", file=sys.stderr, flush=True)
        silence(sys.stderr)
        return 2
    except BrokenPipeError:
        silence(sys.stdout)
        return 141


def module_main(prog: str, does: str, run: Callable[[], object],
                argv: Sequence[str] | None = None) -> int:
    """The ``python -m`` entry of a module that takes no arguments: any argument (``--help``
    included) is refused with one line saying what the module does, exit status 2; else
    :func:`run_guarded`."""
    argv = sys.argv[1:] if argv is None else list(argv)
    if argv:
        with contextlib.suppress(Exception):
            print(f"{prog}: error: takes no arguments ({does}), got {' '.join(argv)!r}",
                  file=sys.stderr)
        return 2
    return run_guarded(run, prog)

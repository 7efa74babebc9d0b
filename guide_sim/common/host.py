"""A host: someone else's code in a process tree of its own that ends whole, when told.

``Host(serve, what)`` forks four processes (guide_sim.plugins.plugin_guide runs each plug-in in
one):

- the *keeper*, guide-sim's child: leaves guide-sim's session and process group (a signal
  to the plug-in's group never reaches guide-sim), asks for a PID namespace
  (guide_sim.common.processes.enter_pid_namespace), forks the *init* and waits for it;
- the *init*, the first process of that namespace: forks the *parent* and reaps whatever is
  re-parented to it until the parent ends; then it exits, and Linux kills every process left
  in the namespace (children, grandchildren, setsid daemons);
- the *parent*: forks the *server*, reports the server's exit status when it ends, and any
  signal the server sends it (``os.kill(os.getppid(), ...)``: the plug-in is told so; a
  SIGKILL that ends the parent is reported by the init);
- the *server*: runs ``serve(recv, send)``, whose requests and replies cross two pipes to
  guide-sim directly.

Seen from the server, guide-sim does not exist: ``os.getppid()`` is the parent, the init
ignores signals from inside its namespace (as every namespace's first process does), and no
number names a process outside. Where the kernel makes no namespace, the init is a child
subreaper in a session of its own instead: the server's parent is still not guide-sim, and
what the server started is found through /proc and killed when it ends; a process that left
the session and was re-parented away before then survives (docs/guides.md).

Each process dies with its parent (PR_SET_PDEATHSIG), holds no descriptor but its own
(another host's pipes, ffmpeg's input, a cluster's sockets are closed), and ignores SIGINT,
SIGTERM and SIGHUP: those are guide-sim's, which ends the host itself.
"""

from __future__ import annotations

import contextlib
import os
import pickle
import select
import signal
import struct
import sys
import time
import warnings
import weakref
from collections.abc import Callable
from typing import Any

from guide_sim.common import messages, processes
from guide_sim.common.errors import GuideSimError

MAX_REPLY_BYTES = 64 * 2**20
"""A reply larger than this from a host is refused (a plug-in's Command is a few kB)."""
GRACE_S = 0.5
"""How long a host may take to end once its pipe is closed before it is killed [s]."""
_RECORD = struct.Struct("!ci")
"""What the host's processes tell guide-sim: (b"I", the init's pid), (b"S", the server's
wait status), (b"K", a signal the parent received: sent by the server or its children, the
only processes that can name it) and (b"P", the signal that killed the parent)."""
REPORTED_SIGNALS = (signal.SIGTERM, signal.SIGINT, signal.SIGHUP, signal.SIGQUIT,
                    signal.SIGUSR1, signal.SIGUSR2)
"""Signals the parent catches and reports: a plug-in that sends one to its parent is told so
(a SIGKILL ends the parent, and the init reports that)."""


def _close_inherited(keep: set[int]) -> None:
    """Close every file descriptor but stdin, stdout, stderr and ``keep``."""
    try:
        fds = [int(x) for x in os.listdir("/proc/self/fd")]
    except OSError:
        fds = list(range(3, 1024))
    for fd in fds:
        if fd > 2 and fd not in keep:
            with contextlib.suppress(OSError):
                os.close(fd)


def _flush_std() -> None:
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()


def describe_status(status: int) -> str:
    """A wait status in words: ``exit status 3``, ``killed by SIGKILL``."""
    if os.WIFSIGNALED(status):
        try:
            name = signal.Signals(os.WTERMSIG(status)).name
        except ValueError:
            name = f"signal {os.WTERMSIG(status)}"
        return f"killed by {name}"
    return f"exit status {os.WEXITSTATUS(status)}"


def _keeper(parent: int, serve: Callable, to_r: int, from_w: int, status_w: int) -> None:
    """The keeper's life (in guide-sim's child); never returns."""
    code = 0
    try:
        _close_inherited({to_r, from_w, status_w})
        for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
            signal.signal(s, signal.SIG_IGN)
        processes.die_with_parent(parent)
        os.setsid()
        isolated = processes.enter_pid_namespace()
        keeper = os.getpid()
        init = os.fork()
        if init == 0:
            _init(keeper, isolated, serve, to_r, from_w, status_w)
        os.close(to_r)
        os.close(from_w)
        os.write(status_w, _RECORD.pack(b"I", init))
        os.close(status_w)
        while True:
            try:
                _, status = os.waitpid(init, 0)
                break
            except InterruptedError:
                continue
        code = 0 if os.WIFEXITED(status) else 100 + os.WTERMSIG(status)
    except BaseException:
        code = 70
    finally:
        os._exit(code)


def _init(keeper: int, isolated: bool, serve: Callable, to_r: int, from_w: int,
          status_w: int) -> None:
    """The init's life: the parent's, and what is re-parented to it reaped; never returns."""
    code = 0
    try:
        processes.die_with_parent(0 if isolated else keeper)  # outside: invisible, 0
        os.setsid()
        if not isolated:
            processes.become_subreaper()
        me = os.getpid()
        parent = os.fork()
        if parent == 0:
            _parent(me, serve, to_r, from_w, status_w)
        os.close(to_r)
        os.close(from_w)
        while True:  # reap what is re-parented here until the parent ends
            try:
                pid, status = os.waitpid(-1, 0)
            except InterruptedError:
                continue
            except ChildProcessError:
                break
            if pid == parent:
                if os.WIFSIGNALED(status):  # killed: by the server, which sees it as its parent
                    os.write(status_w, _RECORD.pack(b"P", os.WTERMSIG(status)))
                break
        if not isolated:
            processes.kill_tree(os.getpid())
    except BaseException:
        code = 70
    finally:
        os._exit(code)


def _parent(init: int, serve: Callable, to_r: int, from_w: int, status_w: int) -> None:
    """The server's parent's life: start the server, report the signals it sends here and
    its exit status; never returns."""
    code = 0
    try:
        processes.die_with_parent(init)
        me = os.getpid()
        server = os.fork()
        if server == 0:
            os.close(status_w)
            _server(me, serve, to_r, from_w)
        os.close(to_r)
        os.close(from_w)

        def signalled(signum: int, _frame: object) -> None:  # by the server: its parent
            with contextlib.suppress(OSError):
                os.write(status_w, _RECORD.pack(b"K", signum))

        for s in REPORTED_SIGNALS:
            signal.signal(s, signalled)
        while True:
            try:
                _, status = os.waitpid(server, 0)
                break
            except InterruptedError:
                continue
        os.write(status_w, _RECORD.pack(b"S", status))
    except BaseException:
        code = 70
    finally:
        os._exit(code)


def _server(parent: int, serve: Callable, to_r: int, from_w: int) -> None:
    """The server's life: ``serve`` over the pipes; never returns."""
    code = 0
    try:
        processes.die_with_parent(parent)

        def recv() -> Any:
            try:
                return messages.recv(to_r)
            except (messages.ChannelClosedError, EOFError):
                return None

        serve(recv, lambda reply: messages.send(from_w, reply))
    except BaseException:  # nothing may escape the server
        code = 70
    finally:
        _flush_std()
        os._exit(code)


class Host:
    """``serve(recv, send)`` in a host (see the module's docstring): the caller sends
    requests and gets each reply within a time limit; :meth:`close` ends the host and every
    process it started.

    ``serve`` runs in the server with ``recv() -> request | None`` (None: the caller closed
    the pipe) and ``send(reply)``; the server exits when it returns. Errors are
    ``error(message)`` (a GuideSimError), each naming ``what``.
    """

    def __init__(self, serve: Callable[[Callable[[], Any], Callable[[Any], None]], None],
                 what: str, error: type[GuideSimError] = GuideSimError) -> None:
        self.what, self.error = what, error
        fds = [*os.pipe(), *os.pipe(), *os.pipe()]
        to_r, to_w, from_r, from_w, status_r, status_w = fds
        _flush_std()  # buffered output must not be written twice, once by each process
        parent = os.getpid()
        try:
            with warnings.catch_warnings():  # 3.12+: fork of a process with threads; the
                warnings.simplefilter("ignore", DeprecationWarning)  # child runs none of them
                pid = os.fork()
        except OSError as e:
            for fd in fds:
                os.close(fd)
            raise error(f"{what}: cannot start the plug-in's process: {e.strerror}") from None
        if pid == 0:
            _keeper(parent, serve, to_r, from_w, status_w)
        for fd in (to_r, from_w, status_w):
            os.close(fd)
        self.pid, self._w, self._r, self._status = pid, to_w, from_r, status_r
        self._seen: dict[bytes, int] = {}
        self._finalizer = weakref.finalize(self, _end, pid, to_w, from_r, status_r,
                                           self._seen)

    def _check_signals(self, call: str) -> None:
        """Refuse a host whose server signalled its parent (a record from the init)."""
        self._seen |= _records(self._status, time.monotonic())
        sig = self._seen.get(b"K")
        if sig is not None:
            self._finalizer()
            try:
                name = signal.Signals(sig).name
            except ValueError:
                name = f"signal {sig}"
            raise self.error(f"{self.what}: {call} sent {name} to its parent process: a "
                             "plug-in must not signal other processes")

    def ask(self, request: Any, timeout: float, call: str) -> Any:
        """Send ``request`` (None: only wait for the first reply) and return the reply;
        ``error`` naming ``call`` if the host ends or does not answer in ``timeout`` s."""
        if not self._finalizer.alive:
            raise self.error(f"{self.what}: {call}: the plug-in's process has ended")
        self._check_signals("before " + call if request is not None else call)
        try:
            if request is not None:
                messages.send(self._w, request)
            reply = messages.recv(self._r, time.monotonic() + timeout, plain=True,
                                  max_bytes=MAX_REPLY_BYTES)
        except messages.ChannelTimeoutError:
            self._finalizer()  # kills the host
            raise self.error(f"{self.what}: {call} took longer than {timeout:g} s, the "
                             "plug-in time limit (--plugin-timeout)") from None
        except (messages.ChannelClosedError, BrokenPipeError, EOFError):
            status = self._finalizer()
            raise self.error(f"{self.what}: {call} ended the plug-in's process "
                             f"({status}); a plug-in must return, not exit") from None
        except (pickle.UnpicklingError, struct.error, ValueError) as e:
            self._finalizer()
            raise self.error(f"{self.what}: {call}: unreadable reply from the plug-in's "
                             f"process ({e})") from None
        self._check_signals(call)
        return reply

    def close(self) -> None:
        """End the host and everything it started (idempotent)."""
        self._finalizer()


def _records(fd: int, deadline: float) -> dict[bytes, int]:
    """What the keeper and the init wrote, read until both ends closed or ``deadline``."""
    data = b""
    while True:
        left = max(0.0, deadline - time.monotonic())
        if not select.select([fd], [], [], left)[0]:
            break
        try:
            chunk = os.read(fd, 64)
        except OSError:
            break
        if not chunk:
            break
        data += chunk
    out = {}
    for i in range(0, len(data) - _RECORD.size + 1, _RECORD.size):
        tag, value = _RECORD.unpack_from(data, i)
        out[tag] = value
    return out


def _end(keeper: int, w: int, r: int, status_r: int, seen: dict[bytes, int]) -> str:
    """Close the pipes; let the host end (killed with all it started if it lingers); the
    server's exit status in words."""
    for fd in (w, r):
        with contextlib.suppress(OSError):
            os.close(fd)
    deadline = time.monotonic() + GRACE_S
    status = None
    while status is None:
        try:
            done, st = os.waitpid(keeper, os.WNOHANG)
        except ChildProcessError:
            break
        if done:
            status = st
        elif time.monotonic() >= deadline:
            break
        else:
            time.sleep(0.005)
    records = seen | _records(status_r,
                              time.monotonic() + (0.05 if status is not None else 0.0))
    if status is None:  # lingering: kill the init (its namespace with it), then the keeper
        init = records.get(b"I")
        if init is not None:
            with contextlib.suppress(OSError):
                os.killpg(init, signal.SIGKILL)
            with contextlib.suppress(OSError):
                os.kill(init, signal.SIGKILL)
        with contextlib.suppress(OSError):
            os.kill(keeper, signal.SIGKILL)
        with contextlib.suppress(ChildProcessError):
            _, status = os.waitpid(keeper, 0)
        records |= _records(status_r, time.monotonic() + 0.05)
    with contextlib.suppress(OSError):
        os.close(status_r)
    if b"S" in records:
        return describe_status(records[b"S"])
    if b"P" in records:
        sig = records[b"P"]
        with contextlib.suppress(ValueError):
            return (f"its parent process was killed by {signal.Signals(sig).name}: a plug-in "
                    "must not signal other processes")
    if status is not None and os.WIFEXITED(status) and os.WEXITSTATUS(status) > 100:
        sig = os.WEXITSTATUS(status) - 100
        with contextlib.suppress(ValueError):
            return (f"its parent process was killed by {signal.Signals(sig).name}: a plug-in "
                    "must not signal other processes")
    return "its exit status is unknown"

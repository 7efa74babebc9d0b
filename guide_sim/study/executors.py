"""Where a study's trials run: local worker processes (default) or a Dask cluster.

Both run :func:`guide_sim.study.worker.run_task` on self-contained tasks and hand its result
(summary line, trajectory) back to the parent, which alone writes the study's files; the
results are therefore the same bit for bit on either. An executor only submits, waits and
stops; what to run, and what to record, is the runner's business.

Dask (``dask`` + ``distributed``, the optional ``dask`` extra) rather than Ray: a pure-Python
install of a few MB, a ``LocalCluster`` that tests can start in-process, and
``dask scheduler`` / ``dask worker tcp://HOST:8786`` for a cluster of machines (docs/study.md).
"""

from __future__ import annotations

import contextlib
import logging
import os
import select
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from collections import deque
from collections.abc import Iterable
from concurrent.futures import Future
from pathlib import Path
from typing import Any, Protocol

from guide_sim.common import messages
from guide_sim.common.errors import GuideSimError
from guide_sim.common.processes import pid_alive
from guide_sim.study.worker import TrialTask, run_task
from planner.registry import Registry

EXECUTORS: Registry[str] = Registry("executor", {
    "local": "local worker processes",
    "dask": "a Dask cluster",
}, error=GuideSimError)
"""Where a study's trials may run (``--executor``)."""
DASK_POLL_S = 0.02
"""How often [s] the parent looks at its Dask futures while waiting."""
CONNECT_TIMEOUT_S = 10.0
"""How long the Client may take to connect to a scheduler that answered the probe."""


class Executor(Protocol):
    """Runs tasks somewhere; futures have ``done()``, ``result()`` and ``cancel()``."""

    slots: int
    """How many trials can run at once (the runner keeps about twice that in flight)."""

    def submit(self, task: TrialTask) -> Any: ...

    def wait(self, pending: Iterable[Any], timeout: float) -> set[Any]:
        """The futures among ``pending`` that are done, waiting up to ``timeout`` [s] for one."""

    def is_crash(self, error: BaseException) -> bool:
        """Whether a future's error means a worker died (rather than the trial raised)."""

    def stop(self) -> None:
        """Cancel what is queued and stop running trials now (Ctrl-C, errors)."""

    def close(self) -> None:
        """Release the workers after every future is done."""


class WorkerDiedError(RuntimeError):
    """A local worker process ended while it ran a trial (killed, out of memory)."""


_WORKER_CODE = ("import sys; sys.path[:] = {own!r}; "
                "from guide_sim.study.worker import serve; sys.path[:] = {path!r}; "
                "serve({r}, {w}, {study})")
"""What a local worker process runs: guide-sim's own modules imported from the study's module
path without the current directory (a ``planner.py`` there must not hide guide-sim's
``planner`` package, which the study itself had imported before it searched the current
directory for plug-ins), then the study's whole path (plug-ins, PYTHONPATH and the current
directory resolve as in the study) and the worker loop."""


class _Worker:
    """One local worker process and the pipes to it; runs one task at a time."""

    def __init__(self, study_pid: int) -> None:
        to_r, self.to_w = os.pipe()
        self.from_r, from_w = os.pipe()
        for fd in (self.to_w, self.from_r):
            os.set_inheritable(fd, False)
        cwd = os.getcwd()
        code = _WORKER_CODE.format(own=[p for p in sys.path if p not in ("", cwd)],
                                   path=list(sys.path), r=to_r, w=from_w, study=study_pid)
        self.proc = subprocess.Popen([sys.executable, "-c", code], pass_fds=(to_r, from_w),
                                     stdin=subprocess.DEVNULL)
        os.close(to_r)
        os.close(from_w)
        self.future: Future | None = None

    def start(self, future: Future, task: TrialTask) -> bool:
        """Hand ``task`` to the worker; False if it is gone."""
        try:
            messages.send(self.to_w, task)
        except OSError:
            return False
        self.future = future
        return True

    def close(self) -> None:
        for fd in (self.to_w, self.from_r):
            with contextlib.suppress(OSError):
                os.close(fd)


class LocalExecutor:
    """A pool of worker processes on this machine (``python -c`` children, no
    multiprocessing: nothing of theirs is left in TMPDIR, not even after a kill) that die with
    the study. A worker that dies fails only the trial it was running."""

    def __init__(self, workers: int) -> None:
        self.slots = workers
        self._workers = [_Worker(os.getpid()) for _ in range(workers)]
        self._queue: deque[tuple[Future, TrialTask]] = deque()

    def submit(self, task: TrialTask) -> Future:
        future: Future = Future()
        self._queue.append((future, task))
        self._dispatch()
        return future

    def _dispatch(self) -> None:
        for w in self._workers:
            while w.future is None and self._queue:
                future, task = self._queue.popleft()
                if not future.set_running_or_notify_cancel():
                    continue
                if not w.start(future, task):
                    self._died(w)
                    future.set_exception(WorkerDiedError(f"the worker for {task.label()} "
                                                         "could not start it"))
                    break
        if self._queue and not self._workers:  # every worker has died
            while self._queue:
                future, task = self._queue.popleft()
                if future.set_running_or_notify_cancel():
                    future.set_exception(WorkerDiedError("no worker process left"))

    def _died(self, w: _Worker) -> None:
        w.close()
        with contextlib.suppress(Exception):
            w.proc.wait(timeout=5)
        self._workers.remove(w)

    def wait(self, pending: Iterable[Any], timeout: float) -> set[Any]:
        futures = list(pending)
        deadline = time.monotonic() + timeout
        while True:
            done = {f for f in futures if f.done()}
            busy = {w.from_r: w for w in self._workers if w.future is not None}
            left = deadline - time.monotonic()
            if done or left <= 0 or not busy:
                return done
            ready, _, _ = select.select(list(busy), [], [], left)
            for fd in ready:
                self._collect(busy[fd])
            self._dispatch()

    def _collect(self, w: _Worker) -> None:
        future, w.future = w.future, None
        assert future is not None
        try:
            status, *payload = messages.recv(w.from_r)
        except (messages.ChannelClosedError, EOFError, OSError):
            self._died(w)
            code = w.proc.returncode
            how = (f"killed by {signal.Signals(-code).name}" if code is not None and code < 0
                   else f"exit status {code}")
            future.set_exception(WorkerDiedError(f"a worker process died ({how})"))
            return
        if status == "ok":
            future.set_result(tuple(payload))
        else:
            future.set_exception(payload[0])

    def is_crash(self, error: BaseException) -> bool:
        return isinstance(error, WorkerDiedError)

    def stop(self) -> None:
        """Cancel what is queued and kill the workers now."""
        while self._queue:
            self._queue.popleft()[0].cancel()
        for w in self._workers:
            with contextlib.suppress(OSError):
                w.proc.kill()
        self._shutdown()

    def close(self) -> None:
        """Let the workers finish their loop (their pipe closes) and reap them."""
        self._shutdown()

    def _shutdown(self) -> None:
        for w in list(self._workers):
            w.close()
            try:
                w.proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                w.proc.kill()
                w.proc.wait()
            if w.future is not None and not w.future.done():
                w.future.cancel()
        self._workers.clear()


def dask_available() -> bool:
    try:
        import distributed  # noqa: F401
    except ImportError:
        return False
    return True


DASK_SCHEMES = ("tcp", "tls")
"""Scheduler addresses guide-sim connects to (docs/study.md)."""
PROBE_TIMEOUT_S = 5.0
"""How long to wait for a scheduler's port to answer, and for its handshake, before one line."""
SCRATCH_PREFIX = "guide-sim-dask-"
"""The Dask temporary directory of a run: $TMPDIR/guide-sim-dask-<pid>-<random>, removed at
the end of the run (and, after a kill with SIGKILL, by the next Dask run)."""


def check_dask_address(address: str) -> tuple[str, str, int]:
    """(scheme, host, port) of a scheduler address ``tcp://HOST:PORT`` or ``tls://HOST:PORT``;
    refused with one line before anything connects (a TLS address needs Dask's TLS
    configuration)."""
    from distributed.comm import parse_address
    from distributed.comm.addressing import parse_host_port

    form = "expected tcp://HOST:PORT or tls://HOST:PORT, a Dask scheduler's address"
    text = address.strip()
    if not text or not text.isprintable() or any(c.isspace() for c in text):
        raise GuideSimError(f"--address {address!r}: {form}")
    scheme = text.split("://", 1)[0] if "://" in text else "tcp"
    if scheme == "inproc":
        raise GuideSimError(f"--address {address!r}: inproc:// addresses exist only inside "
                            "one process; " + form)
    if scheme not in DASK_SCHEMES:
        raise GuideSimError(f"--address {address!r}: {scheme}:// is not supported; {form}")
    try:
        scheme, loc = parse_address(text)
        host, port = parse_host_port(loc)
    except (ValueError, TypeError):
        raise GuideSimError(f"--address {address!r}: {form}") from None
    if not host or not isinstance(port, int) or not 1 <= port <= 65535:
        raise GuideSimError(f"--address {address!r}: {form} (port in 1..65535)")
    if scheme == "tls" and _security().get_connection_args("client").get("ssl_context") is None:
        raise GuideSimError(
            f"--address {address!r}: a TLS address needs Dask's TLS configuration (the CA and "
            "the client's certificate and key: distributed.comm.tls.ca-file, "
            "distributed.comm.tls.client.cert and .key, e.g. DASK_DISTRIBUTED__COMM__TLS__"
            "CA_FILE); none is set")
    return scheme, host, port


def _security() -> Any:
    from distributed.security import Security

    return Security()  # from Dask's configuration (files, DASK_* environment variables)


def _probe(address: str) -> None:
    """Refuse (one line, within seconds) an address where no Dask scheduler answers: the
    port first (a refused connection is immediate), then Dask's handshake and an identity
    request, so that a Client is only made for a scheduler that is there."""
    import asyncio
    import socket

    _, host, port = check_dask_address(address)
    where = f"--address {address}: cannot reach a Dask scheduler"
    try:
        socket.create_connection((host, port), timeout=PROBE_TIMEOUT_S).close()
    except OSError as e:
        raise GuideSimError(f"{where} ({e.strerror or type(e).__name__})") from None

    async def identity() -> Any:
        from distributed.comm import connect

        comm = await asyncio.wait_for(  # connect's own timeout leaves out its handshake
            connect(address, timeout=PROBE_TIMEOUT_S, **_security().get_connection_args(
                "client")), PROBE_TIMEOUT_S)
        try:
            await asyncio.wait_for(comm.write({"op": "identity", "reply": True}),
                                   PROBE_TIMEOUT_S)
            return await asyncio.wait_for(comm.read(), PROBE_TIMEOUT_S)
        finally:
            comm.abort()

    try:
        reply = asyncio.run(identity())
    except TimeoutError:
        raise GuideSimError(f"{where} (the port is open, but nothing answers as a Dask "
                            f"scheduler within {PROBE_TIMEOUT_S:g} s)") from None
    except Exception as e:
        raise GuideSimError(f"{where} (the port is open, but what answers does not speak "
                            f"Dask's protocol: {type(e).__name__})") from None
    if not (isinstance(reply, dict) and reply.get("type") == "Scheduler"):
        raise GuideSimError(f"{where} (what answers there is not a Dask scheduler)")


def _silence(client_error: BaseException) -> None:
    """A Client whose constructor failed is still collected later, and its ``__del__`` then
    waits 40 s to close a connection that never was, and prints a traceback: mark it closed
    (found in the constructor's frame) so that it goes quietly."""
    from distributed import Client

    tb = client_error.__traceback__
    while tb is not None:
        me = tb.tb_frame.f_locals.get("self")
        if isinstance(me, Client):
            with contextlib.suppress(Exception):
                me.status = "closed"
                me._loop_runner.stop()
        tb = tb.tb_next


def _scratch_dir() -> Path:
    """A new Dask temporary directory for this run; those of dead runs are removed."""
    base = Path(tempfile.gettempdir())
    with contextlib.suppress(OSError):
        for old in base.glob(SCRATCH_PREFIX + "*"):
            pid = old.name[len(SCRATCH_PREFIX):].split("-")[0]
            if pid.isdigit() and not pid_alive(int(pid)) and old.is_dir():
                shutil.rmtree(old, ignore_errors=True)
    return Path(tempfile.mkdtemp(prefix=f"{SCRATCH_PREFIX}{os.getpid()}-"))


class DaskExecutor:
    """Trials on a Dask cluster: the scheduler at ``address``, or a LocalCluster of
    ``workers`` single-threaded worker processes started (and stopped) here. Dask's scratch
    space (``dask-scratch-space``, its locks) lives in a directory of this run, removed when
    it ends."""

    def __init__(self, address: str | None, workers: int) -> None:
        try:
            import dask
            from distributed import Client, LocalCluster
        except ImportError:
            raise GuideSimError("--executor dask: Dask is not installed (pip install "
                                "'guide-sim[dask]')") from None
        self._cluster = None
        self._client = None
        self._scratch = _scratch_dir()
        self._config = dask.config.set({"temporary-directory": str(self._scratch)})
        try:
            if address:
                _probe(address)
                self._client = Client(address, timeout=CONNECT_TIMEOUT_S, security=_security(),
                                      set_as_default=False)
            else:
                self._cluster = LocalCluster(n_workers=workers, threads_per_worker=1,
                                             processes=True, dashboard_address=":0",
                                             silence_logs=logging.ERROR,
                                             local_directory=str(self._scratch))
                self._client = Client(self._cluster, set_as_default=False)
        except GuideSimError:
            self.close()
            raise
        except Exception as e:
            _silence(e)
            self.close()
            where = address or "a local cluster"
            first = str(e).splitlines()[0] if str(e) else type(e).__name__
            raise GuideSimError(f"--address {where}: cannot reach a Dask scheduler "
                                f"({type(e).__name__}: {first})") from None
        threads = sum(self._client.nthreads().values())
        if threads < 1:
            self.close()
            raise GuideSimError(f"--address {address}: the Dask cluster has no workers")
        self.slots = threads

    def submit(self, task: TrialTask) -> Any:
        digest = task.config_digest
        key = (f"guide-sim-trial-{task.scene}-{task.planner}-{task.seed}-{task.visitor}-"
               f"{int(task.kinematic)}-{digest}-{os.getpid()}")
        return self._client.submit(run_task, task, key=key, pure=False)

    def wait(self, pending: Iterable[Any], timeout: float) -> set[Any]:
        futures = list(pending)
        deadline = time.monotonic() + timeout
        while True:
            done = {f for f in futures if f.done()}
            if done or time.monotonic() >= deadline:
                return done
            time.sleep(DASK_POLL_S)

    def is_crash(self, error: BaseException) -> bool:
        from distributed.scheduler import KilledWorker

        return isinstance(error, KilledWorker)

    def stop(self) -> None:
        """Closing the client releases its futures: the scheduler drops their queued tasks (a
        trial already running on a remote worker finishes there, unrecorded); a LocalCluster
        started here is shut down with its processes."""
        self.close()

    def close(self) -> None:
        if self._client is not None:
            with contextlib.suppress(Exception):
                self._client.close()
            self._client = None
        if self._cluster is not None:
            with contextlib.suppress(Exception):
                self._cluster.close()
            self._cluster = None
        if self._config is not None:
            with contextlib.suppress(Exception):
                self._config.__exit__(None, None, None)
            self._config = None
        shutil.rmtree(self._scratch, ignore_errors=True)


def make_executor(name: str, workers: int, address: str | None) -> Executor:
    """The executor named by ``--executor`` (checked beforehand by the runner)."""
    if name == "dask":
        return DaskExecutor(address, workers)
    return LocalExecutor(workers)

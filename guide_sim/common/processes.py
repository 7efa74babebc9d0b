"""Child processes that end with guide-sim, and the processes they start with them.

- :func:`pid_alive`: whether a process id names a running process (stale temporary files of
  killed runs are removed by it).
- :func:`die_with_parent`: a forked child asks Linux to kill it when its parent dies
  (prctl PR_SET_PDEATHSIG), and exits at once if the parent is already gone.
- :func:`enter_pid_namespace`: the next child of the caller starts a PID namespace of its
  own (Linux ``unshare(CLONE_NEWPID)``, with a user namespace where the caller is not root).
  Inside, guide-sim's processes do not exist (they cannot be signalled from there), and when
  the namespace's first process ends, Linux kills every process left in it: daemons that
  double-forked and called setsid included.
- :func:`descendants` and :func:`kill_tree`: where no namespace can be made (a kernel or
  container that refuses unprivileged namespaces), what is left of a process tree is found
  through /proc and killed; a process that left its session and was re-parented away
  before then is beyond reach (docs/guides.md says so).

Linux only, like the rest of guide-sim's process handling; elsewhere each function does
what it can (no PDEATHSIG, no namespace) and says so by its return value.
"""

from __future__ import annotations

import contextlib
import ctypes
import os
import signal
from functools import cache

PR_SET_PDEATHSIG = 1
PR_SET_CHILD_SUBREAPER = 36
"""From <linux/prctl.h>."""
CLONE_NEWUSER = 0x10000000
CLONE_NEWPID = 0x20000000
"""From <linux/sched.h>."""


@cache
def _libc() -> ctypes.CDLL | None:
    try:
        return ctypes.CDLL(None, use_errno=True)
    except OSError:
        return None


def pid_alive(pid: int) -> bool:
    """Whether ``pid`` names a running process (one of another user counts)."""
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def die_with_parent(parent: int, sig: int = signal.SIGKILL) -> bool:
    """In a freshly forked child of ``parent``: be sent ``sig`` when the parent dies; exit
    at once (status 1) if it died before the request took effect. False where the request
    is not available (not Linux)."""
    libc = _libc()
    done = False
    if libc is not None:
        with contextlib.suppress(AttributeError, OSError):
            done = libc.prctl(PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0
    if os.getppid() != parent:
        os._exit(1)
    return done


def become_subreaper() -> bool:
    """Orphaned descendants of the caller are re-parented to it rather than to init, so that
    :func:`descendants` still finds them. False where not available."""
    libc = _libc()
    if libc is None:
        return False
    with contextlib.suppress(AttributeError, OSError):
        return libc.prctl(PR_SET_CHILD_SUBREAPER, 1, 0, 0, 0) == 0
    return False


def enter_pid_namespace() -> bool:
    """Make the caller's next child the first process of a new PID namespace. Call it in a
    single-threaded process that does nothing else afterwards but fork that child and wait
    (a user namespace, needed where the caller is not root, also moves the caller into it).
    False where the kernel refuses (no unprivileged namespaces, seccomp, not Linux)."""
    libc = _libc()
    if libc is None or not hasattr(libc, "unshare"):
        return False
    uid, gid = os.getuid(), os.getgid()
    if uid == 0:
        return libc.unshare(CLONE_NEWPID) == 0
    if libc.unshare(CLONE_NEWUSER | CLONE_NEWPID) != 0:
        return False
    try:  # the same ids inside as outside: files are read and written as before
        for path, text in (("/proc/self/uid_map", f"{uid} {uid} 1"),
                           ("/proc/self/setgroups", "deny"),
                           ("/proc/self/gid_map", f"{gid} {gid} 1")):
            with open(path, "w") as f:
                f.write(text)
    except OSError:
        return True  # the namespace exists; unmapped ids only change what files report
    return True


def _parents() -> dict[int, int]:
    """pid -> parent pid of every process in /proc (empty where there is no /proc)."""
    out: dict[int, int] = {}
    with contextlib.suppress(OSError):
        for name in os.listdir("/proc"):
            if not name.isdigit():
                continue
            try:
                with open(f"/proc/{name}/stat", "rb") as f:
                    stat = f.read()
            except OSError:
                continue
            fields = stat[stat.rfind(b")") + 2:].split()
            if len(fields) > 1:
                out[int(name)] = int(fields[1])
    return out


def descendants(pid: int) -> list[int]:
    """Every living descendant of ``pid`` (children first), read from /proc."""
    parents = _parents()
    children: dict[int, list[int]] = {}
    for child, parent in parents.items():
        children.setdefault(parent, []).append(child)
    out, todo = [], list(children.get(pid, ()))
    while todo:
        p = todo.pop(0)
        out.append(p)
        todo.extend(children.get(p, ()))
    return out


def kill_tree(pid: int, rounds: int = 3) -> None:
    """SIGKILL every descendant of ``pid`` and the process groups they lead (stopped first,
    so that none forks meanwhile); ``pid`` itself is left to its parent."""
    for _ in range(rounds):
        found = descendants(pid)
        if not found:
            return
        for p in found:
            with contextlib.suppress(OSError):
                os.kill(p, signal.SIGSTOP)
        for p in found:
            with contextlib.suppress(OSError):
                os.kill(p, signal.SIGKILL)

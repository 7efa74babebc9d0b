"""The worker side of a study: one trial from a self-contained task, nothing written to disk.

A task carries the scene file's bytes and the whole configuration, so a worker on another
machine needs only guide-sim installed (the same version: its summaries record the source
hash, which the parent checks). The worker returns the summary line and the trajectory; the
parent writes both, so no trajectory exists that trials.jsonl does not record. The scene is
parsed from the bytes, never written to a temporary file (a killed worker leaves nothing).

Local worker processes (:func:`serve`, started by guide_sim.study.executors) die with the
study: they ask Linux to kill them when their parent dies (prctl PR_SET_PDEATHSIG), and a
watchdog thread kills them when the study's process exits (see :func:`die_with`).
"""

from __future__ import annotations

import os
import select
import signal
import sys
import threading
import time
from dataclasses import dataclass
from functools import cache

from guide_sim.common import messages, processes
from guide_sim.config.trial_config import TrialConfig
from guide_sim.plugins.plugin_guide import DEFAULT_TIMEOUT_S, plugin_time_limit
from guide_sim.scene import Scene, scene_from_bytes
from guide_sim.summary.results import Trajectory
from guide_sim.trial.loop import run_trial

PARENT_POLL_S = 1.0
"""How often [s] the watchdog checks that the study is alive where there is no pidfd."""


@dataclass(frozen=True)
class TrialTask:
    """One trial to run: the scene (its file's bytes), planner, seed, setting and configuration.

    Attributes:
        scene: The scene's name.
        scene_toml: The scene file's bytes; ``scene_file`` its name where it was read (the
            worker loads a copy under that name, so an unnamed scene keeps its name).
        scene_hash: provenance.bytes_sha256 of ``scene_toml``.
        config_digest: ``config.digest()`` (the sweep cell), part of the trial's identity.
    """

    scene: str
    scene_toml: bytes
    scene_file: str
    scene_hash: str
    planner: str
    seed: int
    visitor: str
    kinematic: bool
    config: TrialConfig
    config_digest: str
    trajectory_file: str
    """The trajectory's file name inside DIR/trajectories (written by the parent)."""
    plugin_timeout: float = DEFAULT_TIMEOUT_S
    """The wall-clock limit [s] of each call into a plug-in guide (not part of the trial's
    identity: a trial that finishes within it is the same whatever the limit)."""

    @property
    def key(self) -> tuple[str, str, int, str, bool, str | None]:
        return (self.scene, self.planner, self.seed, self.visitor, self.kinematic,
                self.config_digest)

    def label(self) -> str:
        return f"{self.scene}/{self.planner}/seed {self.seed}"


@cache
def _scene(data: bytes, file_name: str) -> Scene:
    """The task's scene, parsed (and validated) once per worker process from its bytes."""
    return scene_from_bytes(data, file_name)


def run_task(task: TrialTask) -> tuple[str, Trajectory]:
    """Run one trial; return its summary as one JSON line and its trajectory."""
    scene = _scene(task.scene_toml, task.scene_file)
    with plugin_time_limit(task.plugin_timeout):
        result = run_trial(scene, task.planner, task.seed, visitor=task.visitor,
                           config=task.config, kinematic=task.kinematic,
                           scene_hash=task.scene_hash)
    return result.summary.to_json(), result.trajectory


# --- local worker processes -------------------------------------------------------------------


def die_with(study_pid: int) -> None:
    """Make this process die when the study's process ``study_pid`` does.

    Linux kills a process whose parent dies if it asked (prctl PR_SET_PDEATHSIG = SIGKILL);
    but with the forkserver start method the parent is the fork server, which itself lives on
    while its children do. So a watchdog thread also waits for the study's process itself to
    exit (a pidfd: woken at its exit, no polling, no pid-reuse race), falling back to checking
    once a second that the parent is unchanged and the study's pid alive.
    """
    parent = os.getppid()
    processes.die_with_parent(parent)
    try:
        pidfd: int | None = os.pidfd_open(study_pid)
    except ProcessLookupError:
        os._exit(1)  # the study died before this worker started
    except (AttributeError, OSError):
        pidfd = None
    threading.Thread(target=_watch, args=(study_pid, parent, pidfd), name="study-watchdog",
                     daemon=True).start()


def _watch(study_pid: int, parent: int, pidfd: int | None) -> None:
    if pidfd is not None:
        select.select([pidfd], [], [])  # readable once the process has exited
    else:
        while os.getppid() == parent and processes.pid_alive(study_pid):
            time.sleep(PARENT_POLL_S)
    os.kill(os.getpid(), signal.SIGKILL)


def serve(requests: int, replies: int, study_pid: int) -> None:
    """A local worker process: run each task read from the pipe ``requests`` and write
    ("ok", line, trajectory) or ("error", exception) to ``replies``, until the study closes
    the pipe. Ctrl-C and hang-ups go to the study's process, which decides what to cancel and
    stops the workers itself; the worker dies with it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGHUP, signal.SIG_IGN)
    die_with(study_pid)
    while True:
        try:
            task = messages.recv(requests)
        except messages.ChannelClosedError:
            return
        try:
            reply: tuple = ("ok", *run_task(task))
        except Exception as e:  # a trial's error is the study's to report
            reply = ("error", _picklable(e))
        messages.send(replies, reply)


def _picklable(e: Exception) -> Exception:
    """``e`` if it survives pickling, else a RuntimeError with its type and message."""
    import pickle

    try:
        pickle.loads(pickle.dumps(e))
    except Exception:
        return RuntimeError(f"{type(e).__name__}: {e}")
    return e


if __name__ == "__main__":  # python -m guide_sim.study.worker REQUESTS REPLIES STUDY_PID
    args = sys.argv[1:]
    if len(args) != 3 or not all(a.isdigit() for a in args):
        print("python -m guide_sim.study.worker: error: a study's worker, started by guide-sim "
              "experiment with three numbers (REQUESTS REPLIES STUDY_PID: two pipes' "
              f"descriptors and the study's pid), got {' '.join(args)!r}", file=sys.stderr)
        sys.exit(2)
    serve(int(args[0]), int(args[1]), int(args[2]))

"""A study's trial loop: tasks to an executor, each finished trial recorded whole.

Only this process writes the study's directory (guide_sim.study.runner describes it): a
trial's trajectory is written under a temporary name, its line appended to trials.jsonl, then
the file moved into place. A trial whose plug-in guide fails (it raised, exited, took too
long or returned a bad Command: guide_sim.plugins.plugin_guide) is bad input: the other trials go
on, no further trial of that plug-in starts, and the study ends with one line (exit 2). A
worker process that dies loses its trial; the study ends with one line naming it.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import sys
from pathlib import Path
from typing import Any

from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import temp_path
from guide_sim.common.provenance import package_version, source_hash
from guide_sim.study.executors import Executor
from guide_sim.study.schema import check_summary
from guide_sim.study.signals import DeferredStop
from guide_sim.study.store import TRAJECTORY_DIR, TRIALS_FILE, TrialLog, row_trajectory_name
from guide_sim.study.worker import TrialTask
from guide_sim.summary.results import Trajectory
from guide_sim.trial.guides import is_plugin

POLL_S = 0.2
"""How often [s] the trial loop wakes up to check for Ctrl-C / SIGTERM / SIGHUP."""


class WorkerCrashError(GuideSimError):
    """A worker process died (killed, out of memory); finished trials are kept on disk."""


_TEMP_SUFFIX = re.compile(r"\.\d+\.[0-9a-f]{8}\.tmp\.npz$")
"""What common.files.temp_path appends to a trajectory's name (pid, random, suffix)."""


def recover_trajectories(traj_dir: Path, rows: list[dict[str, Any]]) -> None:
    """Finish what a killed parent left: a temporary trajectory whose trial is recorded is
    moved into place (the parent writes it before appending the line, and moves it after);
    one whose trial is not recorded is removed. Entries that are not regular files are not
    ours and are left alone."""
    recorded = {row_trajectory_name(r) for r in rows}
    for tmp in traj_dir.glob(".*.tmp.npz"):
        if not tmp.is_file() or tmp.is_symlink():
            continue
        final = _TEMP_SUFFIX.sub("", tmp.name[1:])
        if final in recorded and not (traj_dir / final).exists():
            os.replace(tmp, traj_dir / final)
        else:
            tmp.unlink()


def checked_line(line: str, task: TrialTask, allow_mixed: bool,
                 here: tuple[str, str] | None = None) -> str:
    """A worker's summary line, checked against the schema and this run's code (``here``:
    (package_version(), source_hash()), looked up once per study by :func:`run_tasks`)."""
    d = json.loads(line)
    problem = check_summary(d)
    if problem:
        raise RuntimeError(f"{task.label()}: the worker's summary is invalid: {problem}")
    here = here or (package_version(), source_hash())
    theirs = (d.get("code_version"), d.get("source_hash"))
    if theirs != here and not allow_mixed:
        raise GuideSimError(
            f"{task.label()}: a worker runs other code (guide-sim {theirs[0]}, source "
            f"{theirs[1]}) than this run (guide-sim {here[0]}, source {here[1]}); install the "
            "same guide-sim on every worker, or --allow-mixed")
    return line


def _store(out: Path, task: TrialTask, line: str, traj: Trajectory, log: TrialLog) -> None:
    """Write the trajectory under a temporary name, append the line, then move the file into
    place: a kill in between leaves a hidden temporary file (removed by the next run), never a
    trajectory that trials.jsonl does not record."""
    final = out / TRAJECTORY_DIR / task.trajectory_file
    tmp = temp_path(final, ".tmp.npz")
    try:
        traj.save(str(tmp))
        log.append(line)
    except BaseException:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)
        raise
    os.replace(tmp, final)


class _Outcome:
    """What became of the tasks: lost to dead workers, refused (a plug-in that failed), or
    raising (a bug)."""

    def __init__(self) -> None:
        self.crashed: list[TrialTask] = []
        self.died: str = "a worker process died"  # how, if the executor knows
        self.refused: list[TrialTask] = []  # submitted to an executor that could not take it
        self.bad_plugin: dict[str, tuple[TrialTask, GuideSimError]] = {}
        self.not_run: list[TrialTask] = []  # trials of a failed plug-in, never started
        self.failed: list[tuple[TrialTask, BaseException]] = []

    def raise_for(self, trials_file: Path, not_started: int) -> None:
        """One line for the first problem: a dead worker, a failed plug-in, a bug."""
        if self.crashed or self.refused:
            lost = sorted(self.crashed, key=lambda t: t.key)
            names = ", ".join(t.label() for t in lost[:8]) or "none running"
            more = f" and {len(lost) - 8} more" if len(lost) > 8 else ""
            hint = ("; a plug-in guide runs in a process of its own, so this was guide-sim's "
                    "worker itself (killed, or out of memory)"
                    if any(is_plugin(t.planner) for t in lost) else "")
            raise WorkerCrashError(
                f"{self.died}; {len(lost)} trials lost ({names}{more}) and "
                f"{len(self.refused) + not_started} not started{hint}; finished trials are "
                f"kept in {trials_file}; rerun the same command to resume")
        if self.bad_plugin:
            task, err = next(iter(self.bad_plugin.values()))
            skipped = len(self.not_run) + len(self.bad_plugin)
            names = ", ".join(self.bad_plugin)
            raise GuideSimError(
                f"{task.label()}: {err} (at least {skipped} trials of {names} not recorded; "
                f"the other trials are in {trials_file})")
        if self.failed:
            task, err = self.failed[0]
            raise RuntimeError(
                f"{len(self.failed)} trials raised an exception (first: {task.label()}: "
                f"{type(err).__name__}: {err}); the others are in {trials_file}") from err


def run_tasks(tasks: list[TrialTask], out: Path, total: int, executor: Executor, *,
              progress: bool, allow_mixed: bool) -> None:
    """Run tasks on the executor, recording each finished trial; stop between trials on a
    signal. At most about twice the executor's slots are in flight at once."""
    from tqdm import tqdm

    trials_file = out / TRIALS_FILE
    log = TrialLog(trials_file)
    bar = tqdm(total=total, initial=total - len(tasks), unit="trial", desc="study",
               file=sys.stderr, disable=not progress, dynamic_ncols=True)
    outcome = _Outcome()
    queue = iter(tasks)
    pending: dict[Any, TrialTask] = {}
    in_flight = max(2, 2 * executor.slots)
    here = (package_version(), source_hash())  # once per study, not per trial

    def fill() -> None:
        while not outcome.crashed and not outcome.refused and len(pending) < in_flight:
            task = next(queue, None)
            if task is None:
                return
            if task.planner in outcome.bad_plugin:
                outcome.not_run.append(task)
                continue
            try:
                pending[executor.submit(task)] = task
            except Exception as e:
                if not executor.is_crash(e):
                    raise
                outcome.refused.append(task)

    def record(finished: set[Any]) -> None:
        for fut in finished:
            task = pending.pop(fut)
            try:
                line, traj = fut.result()
            except KeyboardInterrupt:
                raise
            except BaseException as e:  # a trial's failure must not cost the whole study
                if executor.is_crash(e):
                    if not outcome.crashed and str(e).startswith("a worker process died"):
                        outcome.died = str(e)
                    outcome.crashed.append(task)
                elif isinstance(e, GuideSimError):
                    outcome.bad_plugin.setdefault(task.planner, (task, e))
                else:
                    outcome.failed.append((task, e))
                continue
            try:
                _store(out, task, checked_line(line, task, allow_mixed, here), traj, log)
            except OSError as e:
                raise GuideSimError(f"{trials_file}: cannot record {task.label()}: "
                                    f"{e.strerror or e}; finished trials are kept") from None
            bar.set_postfix_str(task.label(), refresh=False)
            bar.update(1)

    try:
        with DeferredStop() as stop:
            fill()
            while pending and not stop.requested:
                record(executor.wait(pending, POLL_S))
                fill()
            if stop.requested:
                record({f for f in pending if f.done() and not _cancelled(f)})
                raise KeyboardInterrupt(stop.requested)
    except BaseException:
        executor.stop()
        raise
    finally:
        bar.close()
        log.close()
    executor.close()
    rest = list(queue)
    outcome.not_run += [t for t in rest if t.planner in outcome.bad_plugin]
    outcome.raise_for(trials_file, sum(t.planner not in outcome.bad_plugin for t in rest))


def _cancelled(fut: Any) -> bool:
    return bool(getattr(fut, "cancelled", lambda: False)())

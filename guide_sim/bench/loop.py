"""Benchmark group ``loop``: the closed loop against raw physics, recording on against off.

Every figure is a ratio of two measurements taken side by side in the same run, so that the
machine's speed and its load (other processes on a shared machine) cancel: a repeat measures
raw ``mj_step`` (guide_sim.bench.world.physics_rtf) in a scene, then the physics trials of
each planner there, then raw ``mj_step`` again; then the same MCTS trial recorded and not,
alternately. The ratios are taken within each repeat and the median over the repeats is
reported, with every repeat's figures in ``runs``.

Each ratio is given by wall-clock time (the real-time factors of the issue that set the
targets) and by the process's CPU time (``_cpu``): on a machine shared with other work the
wall clock also counts the time other processes held the cores, the CPU time much less so.

``recording_overhead`` is the whole recorded run (plant and planner built, recorder set up
with the static hall, trial, file written) against the whole unrecorded one, the best of
:data:`RECORD_PAIRS` alternating pairs; ``recording_overhead_loop`` only the trial loop's wall
time (the summary's ``wall_time``); ``recording_overhead_cpu`` by the process's CPU time (every
thread: rerun's encoder thread included), ``recording_overhead_main_cpu`` by the CPU time of
the thread that runs the trial (what the run waits for when the encoder thread has a core of
its own, as on an idle machine).

``recording_parts_cpu`` says where the recorded run's extra work goes, by the trial thread's
CPU time (``time.thread_time``, which other processes' load moves far less than the wall
clock) in one more recorded run per repeat, each part a fraction of the unrecorded run's (the
least of the pairs): ``setup`` (``Recorder.__init__``: the stream, its sink, the static
scene), ``running`` (every call into the recorder while the trial runs: the per-tick body
poses, pointing rows and metrics, the buffered decisions), ``close`` (drawing the decisions,
converting and sending the rows, the stream finished and the file written) and their
``total``. (Timed through wrappers that read the thread's clock twice a call, a system call
of ~1-2 us here: hence apart from the pairs, and one read's cost, measured in the same run,
subtracted per call.)

``time_shares`` says where each planner's trial spends its loop in each scene, once after the
repeats: physics (mj_step), the guide's decisions and the rest, as fractions of its wall time
(load-proof where the ratios are not: other processes slow all three alike).
"""

from __future__ import annotations

import contextlib
import functools
import os
import statistics
import tempfile
import time
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from guide_sim.bench.timing import time_shares, timed_trial
from guide_sim.bench.world import physics_rtf
from guide_sim.recording.trial_log import record_trial
from guide_sim.recording.writer import Recorder
from guide_sim.scene import Scene, load_scene
from guide_sim.trial.loop import run_trial

PLANNERS = ("mcts", "apf")
SCENES = ("scene1", "scene3")
"""scene1 is the headline (``closed_loop_rtf``, ``closed_loop_ratio``); every scene's ratios
are under ``closed_loop_ratio_by_scene``."""
REPEATS = 3
RECORD_PAIRS = 3
PHYSICS_SECONDS = 10.0
"""Simulated seconds of each raw-physics measurement (before and after a repeat's trials)."""


_RUNNING = ("log_state", "log_trail", "log_plan", "log_fan", "log_target_path",
            "log_utterance", "log_protective_stop", "log_invalid", "log_pointing",
            "log_scalars", "log_scalar_rows", "later", "log_tick_scalars")
"""The recorder's methods a running trial calls (``running`` of ``recording_parts_cpu``)."""


@contextlib.contextmanager
def _recorder_cpu() -> Iterator[dict[str, float]]:
    """The trial thread's CPU seconds in the Recorder's set-up, its calls while the trial
    runs and its close, while the block runs (only the outermost of nested calls counts:
    the close draws through the same methods)."""
    spent = {"setup": 0.0, "running": 0.0, "close": 0.0}
    depth, calls = [0], dict.fromkeys(spent, 0)

    def timed(method: Callable[..., Any], part: str) -> Callable[..., Any]:
        @functools.wraps(method)
        def call(*args: Any, **kwargs: Any) -> Any:
            depth[0] += 1
            t = time.thread_time()
            try:
                return method(*args, **kwargs)
            finally:
                depth[0] -= 1
                if not depth[0]:
                    spent[part] += time.thread_time() - t
                    calls[part] += 1
        return call

    parts = {"__init__": "setup", "close": "close", **dict.fromkeys(_RUNNING, "running")}
    saved = {name: Recorder.__dict__[name] for name in parts}
    try:
        for name, part in parts.items():
            setattr(Recorder, name, timed(saved[name], part))
        yield spent
    finally:
        for name, method in saved.items():
            setattr(Recorder, name, method)
    clock = _clock_cost()  # what the wrapper's own clock reads added to each call
    for part, n in calls.items():
        spent[part] = max(spent[part] - n * clock, 0.0)


def _clock_cost(n: int = 2000) -> float:
    """Thread CPU seconds of one ``time.thread_time()`` read and the call around it (a system
    call, ~1-2 us: the wrappers of :func:`_recorder_cpu` read it twice per call, and about one
    read's cost falls inside the span they measure)."""
    t = time.thread_time()
    for _ in range(n):
        time.thread_time()
    return (time.thread_time() - t) / n


def _recording(scene: Scene, record_to: Path, seed: int) -> dict[str, float]:
    """The MCTS trial of ``seed`` recorded and not, alternately, whole runs: the best of
    RECORD_PAIRS pairs of each."""
    runs: dict[str, list[tuple[float, float, float, float]]] = {"off": [], "on": []}
    for _ in range(RECORD_PAIRS):
        for key in ("off", "on"):
            wall, cpu, main = time.perf_counter(), time.process_time(), time.thread_time()
            if key == "off":
                loop_s = run_trial(scene, "mcts", seed).summary.wall_time
            else:
                loop_s = record_trial(scene, "mcts", seed, record_to).summary.wall_time
            runs[key].append((time.perf_counter() - wall, time.process_time() - cpu, loop_s,
                              time.thread_time() - main))
    best = {k: [min(r[i] for r in v) for i in range(4)] for k, v in runs.items()}
    with _recorder_cpu() as spent:
        record_trial(scene, "mcts", seed, record_to)
    parts = {k: v / best["off"][3] for k, v in spent.items()}
    parts["total"] = sum(spent.values()) / best["off"][3]
    return {"recording_overhead": best["on"][0] / best["off"][0] - 1.0,
            "recording_overhead_cpu": best["on"][1] / best["off"][1] - 1.0,
            "recording_overhead_loop": best["on"][2] / best["off"][2] - 1.0,
            "recording_overhead_main_cpu": best["on"][3] / best["off"][3] - 1.0,
            "recording_parts_cpu": parts}


def _repeat(scenes: dict[str, Scene], record_to: Path, seed: int) -> dict[str, Any]:
    """One repeat: per scene raw physics, each planner's trial, raw physics again; then the
    recorded MCTS trial of the first scene beside unrecorded ones."""
    out: dict[str, Any] = {k: {} for k in ("physics_rtf", "closed_loop_rtf", "closed_loop_ratio",
                                           "closed_loop_ratio_cpu")}
    for name, scene in scenes.items():
        before = physics_rtf(name, PHYSICS_SECONDS, cpu=True)
        trials = {p: timed_trial(scene, p, seed) for p in PLANNERS}
        after = physics_rtf(name, PHYSICS_SECONDS, cpu=True)
        raw_wall, raw_cpu = 0.5 * (before[0] + after[0]), 0.5 * (before[1] + after[1])
        out["physics_rtf"][name] = raw_wall
        out["closed_loop_rtf"][name] = {p: sim / wall for p, (sim, wall, _) in trials.items()}
        out["closed_loop_ratio"][name] = {p: sim / wall / raw_wall
                                          for p, (sim, wall, _) in trials.items()}
        out["closed_loop_ratio_cpu"][name] = {p: sim / cpu / raw_cpu
                                              for p, (sim, _, cpu) in trials.items()}
    out.update(_recording(scenes[next(iter(scenes))], record_to, seed))
    return out


def run(repeats: int = REPEATS, seed: int = 0) -> dict[str, Any]:
    """The group's figures: medians over ``repeats`` repeats of the physics trials of
    ``seed`` (model visitor, default configuration), and each repeat's figures."""
    load_before = os.getloadavg()[0]
    scenes = {name: load_scene(name) for name in SCENES}
    with tempfile.TemporaryDirectory(prefix="guide-sim-bench-") as tmp:
        record_to = Path(tmp) / "trial.rrd"
        for scene in scenes.values():  # warm up: compiled kernels, per-layout caches
            for planner in PLANNERS:
                run_trial(scene, planner, seed + 1)
        record_trial(scenes[SCENES[0]], "mcts", seed + 1, record_to)
        runs = [_repeat(scenes, record_to, seed) for _ in range(repeats)]
        shares = {name: {p: time_shares(scene, p, seed) for p in PLANNERS}
                  for name, scene in scenes.items()}

    def median(*path: str) -> float:
        values = []
        for r in runs:
            v = r
            for k in path:
                v = v[k]
            values.append(v)
        return float(statistics.median(values))

    head = SCENES[0]
    return {
        "physics_rtf": median("physics_rtf", head),
        "closed_loop_rtf": {p: median("closed_loop_rtf", head, p) for p in PLANNERS},
        "closed_loop_ratio": {p: median("closed_loop_ratio", head, p) for p in PLANNERS},
        "closed_loop_ratio_cpu": {p: median("closed_loop_ratio_cpu", head, p)
                                  for p in PLANNERS},
        "closed_loop_ratio_by_scene": {s: {p: median("closed_loop_ratio", s, p)
                                           for p in PLANNERS} for s in SCENES},
        "recording_overhead": median("recording_overhead"),
        "recording_overhead_cpu": median("recording_overhead_cpu"),
        "recording_overhead_loop": median("recording_overhead_loop"),
        "recording_overhead_main_cpu": median("recording_overhead_main_cpu"),
        "recording_parts_cpu": {k: median("recording_parts_cpu", k)
                                for k in ("setup", "running", "close", "total")},
        "time_shares": shares,
        "repeats": repeats,
        "load_average": [load_before, os.getloadavg()[0]],
        "runs": runs,
    }

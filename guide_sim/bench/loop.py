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

``time_shares`` says where each planner's trial spends its loop in each scene, once after the
repeats: physics (mj_step), the guide's decisions and the rest, as fractions of its wall time
(load-proof where the ratios are not: other processes slow all three alike).
"""

from __future__ import annotations

import os
import statistics
import tempfile
import time
from pathlib import Path
from typing import Any

from guide_sim.bench.timing import time_shares, timed_trial
from guide_sim.bench.world import physics_rtf
from guide_sim.recording.trial_log import record_trial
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
    return {"recording_overhead": best["on"][0] / best["off"][0] - 1.0,
            "recording_overhead_cpu": best["on"][1] / best["off"][1] - 1.0,
            "recording_overhead_loop": best["on"][2] / best["off"][2] - 1.0,
            "recording_overhead_main_cpu": best["on"][3] / best["off"][3] - 1.0}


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
        "time_shares": shares,
        "repeats": repeats,
        "load_average": [load_before, os.getloadavg()[0]],
        "runs": runs,
    }

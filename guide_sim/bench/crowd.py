"""Benchmark group ``crowd``: a physics trial among bystanders against the same trial without.

The MCTS physics trial of scene1 (model visitor, seed 0) with ``CROWD`` bystanders and with
none, alternately, :data:`PAIRS` times; each run's speed is its simulated seconds per second of
its loop (the trials differ in length: the bystanders change the walk), and the figure is the
ratio of the speeds, with bystanders over without, the median over the pairs (wall clock and
the process's CPU time, as in group ``loop``).
"""

from __future__ import annotations

import os
import statistics
from typing import Any

from guide_sim.bench.timing import timed_trial
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.scene import load_scene

CROWD = 8
PAIRS = 3
SCENE, PLANNER = "scene1", "mcts"


def _speed(count: int, seed: int) -> tuple[float, float]:
    """(simulated s per wall s, per CPU s) of the trial's loop with ``count`` bystanders."""
    config = DEFAULT_CONFIG.with_overrides({"bystanders.count": count})
    sim, wall, cpu = timed_trial(load_scene(SCENE), PLANNER, seed, config)
    return sim / wall, sim / cpu


def run(pairs: int = PAIRS, seed: int = 0) -> dict[str, Any]:
    """The group's figures: ``crowd_ratio`` (wall clock), ``crowd_ratio_cpu`` and each pair's
    real-time factors."""
    load_before = os.getloadavg()[0]
    _speed(CROWD, seed + 1)  # warm up: compiled kernels, per-layout caches, navground
    runs = []
    for _ in range(pairs):
        (w0, c0), (w1, c1) = _speed(0, seed), _speed(CROWD, seed)
        runs.append({"rtf_without": w0, "rtf_with": w1, "ratio": w1 / w0, "ratio_cpu": c1 / c0})
    return {"crowd_ratio": float(statistics.median(r["ratio"] for r in runs)),
            "crowd_ratio_cpu": float(statistics.median(r["ratio_cpu"] for r in runs)),
            "bystanders": CROWD, "scene": SCENE, "planner": PLANNER, "pairs": pairs,
            "load_average": [load_before, os.getloadavg()[0]], "runs": runs}

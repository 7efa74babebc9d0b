"""Benchmark axis ``closed_loop_by_group_size`` (group ``growth``): the closed loop's speed
against the size of the group guided (docs/groups.md): the mcts-adaptive and the APF physics
trials of scene1 (seeds :data:`GROUP_SEEDS`) with 1, 3 and 5 visitors, each as a real-time
factor (simulated over wall-clock and CPU seconds, summed over the seeds: one trial's length
and content move with the group's size, so one seed alone says little) and against the same
planner's trials of one visitor measured in the same run. Each figure is the median over
:data:`REPEATS` repeats, a ratio taken within its repeat (the machine's speed drifts between
runs by more than the figures differ)."""

from __future__ import annotations

import statistics
from typing import Any

from guide_sim.bench.timing import timed_trial
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.scene import Scene, load_scene

GROUP_SIZES = (1, 3, 5)
GROUP_SCENE = "scene1"
GROUP_PLANNERS = ("mcts-adaptive", "apf")
GROUP_SEEDS = (0, 1, 2, 3)
REPEATS = 3


def by_group_size(repeats: int = REPEATS) -> dict[str, Any]:
    """Each planner's real-time factor per group size, ``vs_one`` over one visitor's: medians
    over ``repeats`` repeats of every trial."""
    scene = load_scene(GROUP_SCENE)
    configs = {n: DEFAULT_CONFIG.with_overrides({"group.size": n}) for n in GROUP_SIZES}
    for planner in GROUP_PLANNERS:  # warm up: compiled kernels, per-layout caches
        timed_trial(scene, planner, max(GROUP_SEEDS) + 1, configs[max(GROUP_SIZES)])
    figures = [_repeat(scene, configs) for _ in range(repeats)]
    return {str(n): {p: {k: statistics.median(f[n][p][k] for f in figures)
                         for k in figures[0][n][p]}
                     for p in GROUP_PLANNERS}
            for n in GROUP_SIZES}


def _repeat(scene: Scene, configs: dict[int, TrialConfig]
            ) -> dict[int, dict[str, dict[str, float]]]:
    """One repeat: every planner's trials at every size (simulated, wall and CPU seconds
    summed over the seeds; each seed's sizes and planners run back to back, so that the
    machine's drift falls on them alike), the ratios within the repeat."""
    runs = {n: {p: [0.0, 0.0, 0.0] for p in GROUP_PLANNERS} for n in GROUP_SIZES}
    for seed in GROUP_SEEDS:
        for n in GROUP_SIZES:
            for p in GROUP_PLANNERS:
                for k, v in enumerate(timed_trial(scene, p, seed, configs[n])):
                    runs[n][p][k] += v
    one = runs[GROUP_SIZES[0]]
    return {n: {p: {"rtf": sim / wall, "rtf_cpu": sim / cpu,
                    "vs_one": (sim / wall) / (one[p][0] / one[p][1]),
                    "vs_one_cpu": (sim / cpu) / (one[p][0] / one[p][2])}
                for p, (sim, wall, cpu) in trials.items()}
            for n, trials in runs.items()}

"""Benchmark axis ``closed_loop_by_group_size`` (group ``growth``): the closed loop's speed
against the size of the group guided (docs/groups.md): the mcts-adaptive and the APF physics
trial of scene1 (seed 0) with 1, 3 and 5 visitors, each as a real-time factor (simulated over
wall-clock and CPU seconds) and against the same planner's trial of one visitor measured in the
same run (the trials differ in length: a group walks otherwise). Each figure is the median
over :data:`REPEATS` repeats, a ratio taken within its repeat (the machine's speed drifts
between runs by more than the figures differ)."""

from __future__ import annotations

import statistics
from typing import Any

from guide_sim.bench.timing import timed_trial
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.scene import Scene, load_scene

GROUP_SIZES = (1, 3, 5)
GROUP_SCENE = "scene1"
GROUP_PLANNERS = ("mcts-adaptive", "apf")
REPEATS = 3


def by_group_size(repeats: int = REPEATS) -> dict[str, Any]:
    """Each planner's real-time factor per group size, ``vs_one`` over one visitor's: medians
    over ``repeats`` repeats of every trial."""
    scene = load_scene(GROUP_SCENE)
    configs = {n: DEFAULT_CONFIG.with_overrides({"group.size": n}) for n in GROUP_SIZES}
    for planner in GROUP_PLANNERS:  # warm up: compiled kernels, per-layout caches
        timed_trial(scene, planner, 1, configs[max(GROUP_SIZES)])
    figures = [_repeat(scene, configs) for _ in range(repeats)]
    return {str(n): {p: {k: statistics.median(f[n][p][k] for f in figures)
                         for k in figures[0][n][p]}
                     for p in GROUP_PLANNERS}
            for n in GROUP_SIZES}


def _repeat(scene: Scene, configs: dict[int, TrialConfig]
            ) -> dict[int, dict[str, dict[str, float]]]:
    """One repeat: every planner's trial at every size, the ratios within the repeat."""
    runs = {n: {p: timed_trial(scene, p, 0, configs[n]) for p in GROUP_PLANNERS}
            for n in GROUP_SIZES}
    one = runs[GROUP_SIZES[0]]
    return {n: {p: {"rtf": sim / wall, "rtf_cpu": sim / cpu,
                    "vs_one": (sim / wall) / (one[p][0] / one[p][1]),
                    "vs_one_cpu": (sim / cpu) / (one[p][0] / one[p][2])}
                for p, (sim, wall, cpu) in trials.items()}
            for n, trials in runs.items()}

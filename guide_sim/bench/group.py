"""Benchmark axes of group ``growth`` on the size of the group guided (docs/groups.md).

``closed_loop_by_group_size``: the closed loop's speed: the mcts-adaptive and the APF physics
trials of scene1 (seeds :data:`GROUP_SEEDS`) with 1, 3 and 5 visitors, each as a real-time
factor (simulated over wall-clock and CPU seconds, summed over the seeds: one trial's length
and content move with the group's size, so one seed alone says little) and against the same
planner's trials of one visitor measured in the same run. Each figure is the median over
:data:`REPEATS` repeats, a ratio taken within its repeat (the machine's speed drifts between
runs by more than the figures differ).

``decision_latency_by_group_size``: what one mcts-adaptive decision costs with the group's
search (planner/group_search.py) at the default budget: the decisions of a kinematic APF
trial of scene1 guiding :data:`GROUP_SIZES`'s largest group, each made with the visitor alone,
with the first members beside it and with all of them (the same states: only the members
the search predicts differ), the sizes alternated state by state.
"""

from __future__ import annotations

import dataclasses
import statistics
import time
from typing import Any

import numpy as np

from guide_sim.bench.timing import timed_trial
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.scene import Scene, load_scene
from guide_sim.trial.guides import make_guide
from guide_sim.trial.loop import ClosedLoop
from planner.guide import Observation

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


def decision_latency_by_group_size() -> dict[str, Any]:
    """Per group size, mcts-adaptive's decision latency [ms] through ``command()`` (the
    belief's update and the group's state included) at the default budget: mean, p95, the
    decisions timed and ``mean_vs_one``, the mean over the visitor alone's on the same
    states."""
    scene = load_scene(GROUP_SCENE)
    largest = max(GROUP_SIZES)
    config = DEFAULT_CONFIG.with_overrides({"group.size": largest})
    states = _group_states(scene, config)
    guides = {n: make_guide("mcts-adaptive", scene, config if n > 1 else DEFAULT_CONFIG)
              for n in GROUP_SIZES}  # each built with its group's search compiled
    spent: dict[int, list[float]] = {n: [] for n in GROUP_SIZES}
    for obs in states:
        for n, guide in guides.items():
            members = None if n == 1 else obs.members_history_xy[:n - 1]
            t = time.perf_counter()
            guide.command(dataclasses.replace(obs, members_history_xy=members))
            spent[n].append((time.perf_counter() - t) * 1e3)
    one = float(np.mean(spent[GROUP_SIZES[0]]))
    return {str(n): {"mean_ms": float(np.mean(v)), "p95_ms": float(np.percentile(v, 95)),
                     "decisions": len(v), "mean_vs_one": float(np.mean(v)) / one}
            for n, v in spent.items()}


def _group_states(scene: Scene, config: TrialConfig) -> list[Observation]:
    """The observation at every decision of the kinematic APF trial of ``config``'s group
    (seed 0): a guided walk's spread of the visitor's, the members' and the robot's
    positions."""
    guide = make_guide("apf", scene, config)
    loop = ClosedLoop(scene, 0, config=config, kinematic=True, scene_hash="bench")
    states = []
    while not loop.done:
        obs = loop.observe()
        states.append(obs)
        loop.step(guide.command(obs))
    return states

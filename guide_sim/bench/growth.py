"""Benchmark group ``growth``: how a decision's cost grows with the hall and the search budget.

Each axis is one function in :data:`AXES` measuring the MCTS decision latency over the states
of a guided walk (a kinematic APF trial of the hall: a realistic spread of visitor and robot
positions), one state per second after the first two, at most :data:`MAX_STATES`:

- ``by_area``: the shipped halls (16 x 12 m) and :func:`generated_hall` halls of 30 x 20 m
  and 60 x 40 m (written here), at the default budget; also what building the planner costs
  there (layout, value iteration, guiding fields: paid once per trial).
- ``by_iterations``: scene1 at budgets of 30, 100, 300 and 1000 iterations.
- ``by_bystanders``: the closed loop's speed against the number of bodies in the hall: the
  MCTS and the APF physics trial of scene1 (seed 0) with 0, 4, 8, 16 and 32 bystanders, each
  against raw physics of the hall measured in the same run (before and after the trials) and
  against the same planner's trial without bystanders.
- ``by_group_size`` (guide_sim.bench.group): the closed loop's speed with groups of 1, 3 and 5;
  ``decision_latency_by_group_size``: mcts-adaptive's decision latency with them.

A new axis is one function and one entry in :data:`AXES`.
"""

from __future__ import annotations

import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from guide_sim.bench.group import by_group_size, decision_latency_by_group_size
from guide_sim.bench.timing import timed_trial
from guide_sim.bench.world import physics_rtf
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.scene import BUILTIN_SCENES, Scene, load_scene
from guide_sim.trial.guides import make_guide
from guide_sim.trial.loop import run_trial
from planner.mcts_guide import MCTSPlanner

ITERATIONS = (30, 100, 300, 1000)
BYSTANDER_COUNTS = (0, 4, 8, 16, 32)
BODIES_SCENE = "scene1"
BODIES_PLANNERS = ("mcts", "apf")
PHYSICS_SECONDS = 10.0
"""Simulated seconds of each raw-physics measurement of ``by_bystanders``."""
MAX_STATES = 40
GENERATED_SIZES = ((30.0, 20.0), (60.0, 40.0))
WARM_UP_SIZE = (20.0, 12.0)


def generated_hall(size: tuple[float, float]) -> str:
    """A scene file's text: a ``size`` [m] hall with rows of display cases (boxes and
    cylinders) every 8 m leaving 3 m aisles, a wet-floor area on the direct route and four
    boards, the destination on the far wall."""
    w, h = size
    lines = ['name = "generated"', 'description = "a large generated hall (bench growth)"',
             "", "[hall]", f"size = [{w}, {h}]", ""]
    for i, x in enumerate(np.arange(8.0, w - 6.0, 8.0)):
        for j, y in enumerate(np.arange(6.0, h - 4.0, 8.0)):
            if (i + j) % 2:
                lines += ["[[obstacles]]", 'shape = "cylinder"', f"center = [{x}, {y}]",
                          "radius = 0.5", "height = 1.1", ""]
            else:
                lines += ["[[obstacles]]", 'shape = "box"', f"center = [{x}, {y}]",
                          "size = [2.4, 0.8]", "height = 1.0", ""]
    boards = {"A": ((w / 4, h - 0.15), (w / 4, h - 1.2)),
              "B": ((3 * w / 4, h - 0.15), (3 * w / 4, h - 1.2)),
              "C": ((w - 0.15, h / 2 + 2.0), (w - 1.3, h / 2 + 2.0)),
              "D": ((w / 2, 0.15), (w / 2, 1.2))}
    for name, (pos, view) in boards.items():
        lines += ["[[boards]]", f'name = "{name}"', f"position = [{pos[0]}, {pos[1]}]",
                  f"view_point = [{view[0]}, {view[1]}]", ""]
    lines += ["[[avoid]]", 'label = "wet floor"', 'shape = "box"',
              f"center = [{w / 2 + 2.0}, {h / 2 + 2.0}]", "size = [3.0, 6.0]", "",
              "[task]", 'destination = "C"', f"human_start = [1.5, {h / 2}]",
              f"robot_start = [2.5, {h / 2 - 1.0}]", "human_heading = 0.0",
              "robot_heading = 0.0", f"time_limit = {4.0 * (w + h)}", "arrival_radius = 0.8"]
    return "\n".join(lines) + "\n"


def _states(scene: Scene) -> list[tuple[np.ndarray, np.ndarray]]:
    """(visitor history (3, 2), robot (2,)) once per second of a kinematic APF trial."""
    traj = run_trial(scene, "apf", 0, kinematic=True, scene_hash="bench").trajectory
    idx = np.arange(100, len(traj.t), 50)
    if len(idx) > MAX_STATES:
        idx = idx[np.linspace(0, len(idx) - 1, MAX_STATES).round().astype(int)]
    return [(traj.visitor_xy[[i - 100, i - 50, i]], traj.robot_xy[i]) for i in idx]


def _latency(planner: MCTSPlanner, states: list[tuple[np.ndarray, np.ndarray]],
             iterations: int | None = None) -> dict[str, float]:
    latencies = []
    for k, (history, robot) in enumerate(states):
        t = time.perf_counter()
        planner.plan(history, robot, seed=k, iterations=iterations)
        latencies.append((time.perf_counter() - t) * 1e3)
    lat = np.array(latencies)
    return {"mean_ms": float(lat.mean()), "p95_ms": float(np.percentile(lat, 95)),
            "decisions": len(lat)}


def _planner(scene: Scene) -> tuple[MCTSPlanner, float]:
    """The trial's MCTS planner and the seconds spent building it."""
    t = time.perf_counter()
    planner = make_guide("mcts", scene, DEFAULT_CONFIG)
    assert isinstance(planner, MCTSPlanner)
    return planner, time.perf_counter() - t


def by_area() -> dict[str, Any]:
    """Decision latency at the default budget and planner build time per hall."""
    out: dict[str, Any] = {}
    with tempfile.TemporaryDirectory(prefix="guide-sim-bench-") as tmp:
        warm = Path(tmp) / "warm-up.toml"
        warm.write_text(generated_hall(WARM_UP_SIZE))
        # The compiled kernels loaded outside the figures, in a hall of its own: the planner's
        # per-layout caches (keyed by the layout's contents) stay cold for every hall measured.
        _planner(load_scene(warm))
        halls = {name: load_scene(name) for name in BUILTIN_SCENES}
        for w, h in GENERATED_SIZES:
            path = Path(tmp) / f"generated_{w:g}x{h:g}.toml"
            path.write_text(generated_hall((w, h)))
            halls[path.stem] = load_scene(path)
        for name, scene in halls.items():
            planner, build = _planner(scene)
            w, h = scene.hall_size
            out[name] = {"area_m2": w * h, "cells": scene.layout.n_cells,
                         "planner_build_s": build, **_latency(planner, _states(scene))}
    return _relative(out)


def by_iterations() -> dict[str, Any]:
    """Decision latency in scene1 at each budget of ITERATIONS."""
    scene = load_scene("scene1")
    planner, _ = _planner(scene)
    states = _states(scene)
    _latency(planner, states[:3])  # warm-up
    return _relative({str(n): _latency(planner, states, n) for n in ITERATIONS})


def by_bystanders() -> dict[str, Any]:
    """Each planner's closed-loop real-time factor with each count of BYSTANDER_COUNTS, by
    wall clock and CPU time: ``vs_raw_physics`` divides it by raw physics' (the hall without
    bystanders, the mean of before and after), ``vs_none`` by the same planner's trial
    without bystanders (the trials differ in length: the bystanders change the walk)."""
    scene = load_scene(BODIES_SCENE)
    configs = {n: DEFAULT_CONFIG.with_overrides({"bystanders.count": n})
               for n in BYSTANDER_COUNTS}
    for planner in BODIES_PLANNERS:  # warm up: compiled kernels, per-layout caches, navground
        timed_trial(scene, planner, 1, configs[max(BYSTANDER_COUNTS)])
    before = physics_rtf(BODIES_SCENE, PHYSICS_SECONDS, cpu=True)
    runs = {n: {p: timed_trial(scene, p, 0, configs[n]) for p in BODIES_PLANNERS}
            for n in BYSTANDER_COUNTS}
    after = physics_rtf(BODIES_SCENE, PHYSICS_SECONDS, cpu=True)
    raw_wall, raw_cpu = 0.5 * (before[0] + after[0]), 0.5 * (before[1] + after[1])
    out: dict[str, Any] = {"physics_rtf": raw_wall, "physics_rtf_cpu": raw_cpu}
    none = runs[BYSTANDER_COUNTS[0]]
    for n, trials in runs.items():
        out[str(n)] = {p: {"rtf": sim / wall, "vs_raw_physics": sim / wall / raw_wall,
                           "vs_raw_physics_cpu": sim / cpu / raw_cpu,
                           "vs_none": (sim / wall) / (none[p][0] / none[p][1]),
                           "vs_none_cpu": (sim / cpu) / (none[p][0] / none[p][2])}
                       for p, (sim, wall, cpu) in trials.items()}
    return out


def _relative(rows: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
    """Each row with ``mean_vs_first``: its mean latency over the first row's, measured in
    the same run (the machine's speed cancels)."""
    first = next(iter(rows.values()))["mean_ms"]
    return {k: {**v, "mean_vs_first": v["mean_ms"] / first} for k, v in rows.items()}


AXES: dict[str, Callable[[], dict[str, Any]]] = {
    "decision_latency_by_area": by_area,
    "decision_latency_by_iterations": by_iterations,
    "closed_loop_by_bystanders": by_bystanders,
    "closed_loop_by_group_size": by_group_size,
    "decision_latency_by_group_size": decision_latency_by_group_size,
}


def run() -> dict[str, Any]:
    return {name: axis() for name, axis in AXES.items()}

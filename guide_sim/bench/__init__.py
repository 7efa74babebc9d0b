"""`guide-sim bench`: performance figures measured on this machine (BENCHMARKS.md)."""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from guide_sim.common.errors import GuideSimError
from guide_sim.scene import BUILTIN_SCENES, load_scene
from planner.behaviors import POINTING
from planner.geometry import Box
from planner.layout import Obstacle2D, build_layout
from planner.mdp import MotionModel, make_actions, make_transitions, rewards, solve_goals
from planner.mdp import value_iteration as vi_numpy
from planner.prediction import HumanMotionPredictor


def _best_of(fn: Callable[[], Any], repeats: int) -> float:
    best = np.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return float(best)


def bench_prediction() -> dict[str, Any]:
    """Value iteration per scene, batched predictions/s at the default K, pymdptoolbox ratio."""
    out: dict[str, Any] = {"value_iteration_s": {}}
    model = MotionModel()
    for name in BUILTIN_SCENES:
        layout = load_scene(name).layout
        out["value_iteration_s"][name] = _best_of(lambda layout=layout: solve_goals(layout, model),
                                                  3)
    layout = load_scene("scene1").layout
    predictor = HumanMotionPredictor(layout)
    rng = np.random.default_rng(0)
    B = 512
    free = np.flatnonzero(layout.free_human.reshape(-1))
    cur = rng.choice(free, B)
    robot = layout.flat_centers()[cur] + [1.0, 1.0]
    xi, radius = np.full(B, POINTING.legibility_gain), np.full(B, POINTING.sample_radius)
    t = _best_of(lambda: predictor.sample_batch(rng, cur, cur, cur, robot, xi, radius), 5)
    out["predictions_per_s"] = B / t
    out["prediction_k"] = predictor.params.samples
    out["prediction_batch"] = B
    single = _best_of(lambda: predictor.sample_batch(rng, cur[:1], cur[:1], cur[:1], robot[:1],
                                                     xi[:1], radius[:1]), 50)
    out["predictions_per_s_unbatched"] = 1.0 / single
    out.update(_pymdptoolbox_comparison())
    return out


def _pymdptoolbox_comparison() -> dict[str, Any]:
    """Our value iteration vs pymdptoolbox's ValueIteration on one 40 x 30 grid MDP."""
    import warnings

    import scipy.sparse as sp

    warnings.filterwarnings("ignore", category=DeprecationWarning)
    import mdptoolbox.mdp

    cell = 0.2
    layout = build_layout(size=(8.0, 6.0), obstacles=(Obstacle2D(Box((4.0, 3.0), (0.4, 3.0)),
                                                                 1.0),),
                          avoid=(), goal_names=("G",), goal_xy=np.array([[7.0, 3.0]]),
                          destination=0, cell=cell)
    model = MotionModel(gamma=0.9)  # the paper's discount: pymdptoolbox's VI assumes gamma < 1
    actions = make_actions(model, cell)
    tr = make_transitions(layout, model, actions)
    goal = np.linalg.norm(layout.flat_centers() - [7.0, 3.0], axis=1) <= model.goal_radius
    R = rewards(tr, model, goal)
    free = layout.free_human.reshape(-1)
    states = np.flatnonzero(free)
    index = -np.ones(free.size, dtype=int)
    index[states] = np.arange(states.size)
    n = states.size
    nxt = index[tr.next_cell[states]]  # (n, n_a); moves from free cells end in free cells
    nxt = np.where(goal[states][:, None], np.arange(n)[:, None], nxt)  # goal absorbing
    P = [sp.csr_matrix((np.ones(n), (np.arange(n), nxt[:, a])), shape=(n, n))
         for a in range(actions.n)]
    Rs = R[states]

    def ours() -> np.ndarray:
        return vi_numpy(tr.next_cell, R, goal, free, model.gamma)[0]

    def theirs() -> np.ndarray:
        vi = mdptoolbox.mdp.ValueIteration(P, Rs, model.gamma, epsilon=1e-9, max_iter=100_000)
        vi.run()
        return np.asarray(vi.V)

    t_ours = _best_of(ours, 5)
    t_theirs = _best_of(theirs, 1)
    diff = float(np.max(np.abs(ours()[states] - theirs())))
    return {"pymdptoolbox_speedup": t_theirs / t_ours, "pymdptoolbox_max_abs_diff": diff,
            "pymdptoolbox_grid": [40, 30], "pymdptoolbox_gamma": model.gamma,
            "pymdptoolbox_s": t_theirs, "ours_s": t_ours}


def bench_planner() -> dict[str, Any]:
    """MCTS iterations per second and decision latency at the default budget, one core (and
    mcts-adaptive's decision latency, its belief update included).

    States are those of a kinematic APF trial in scene1 (a realistic spread of visitor and
    robot positions along a guided walk).
    """
    from guide_sim.config.trial_config import DEFAULT_CONFIG
    from guide_sim.trial.guides import make_guide
    from guide_sim.trial.loop import run_trial
    from planner.mcts_guide import MCTSPlanner

    scene = load_scene("scene1")
    traj = run_trial(scene, "apf", 0, kinematic=True).trajectory
    planner = make_guide("mcts", scene, DEFAULT_CONFIG)
    assert isinstance(planner, MCTSPlanner)
    idx = np.arange(100, len(traj.t), 50)  # one state per second after the first two
    latencies, rates = [], []
    for k, i in enumerate(idx):
        history = traj.visitor_xy[[i - 100, i - 50, i]]
        t = time.perf_counter()
        plan = planner.plan(history, traj.robot_xy[i], seed=k)
        latencies.append((time.perf_counter() - t) * 1e3)
        rates.append(plan.stats.iterations / plan.stats.wall_time)
    lat = np.array(latencies)
    # mcts-adaptive on the same states, through command(): its belief update included.
    from planner.guide import Observation

    adaptive = make_guide("mcts-adaptive", scene, DEFAULT_CONFIG)
    adaptive_ms = []
    for k, i in enumerate(idx):
        obs = Observation(float(traj.t[i]), traj.visitor_xy[[i - 100, i - 50, i]],
                          traj.robot_xy[i], k)
        t = time.perf_counter()
        adaptive.command(obs)
        adaptive_ms.append((time.perf_counter() - t) * 1e3)
    ada = np.array(adaptive_ms)
    return {
        "numba_compile_s": _numba_compile_s(),
        "adaptive_decision_latency_ms": {"mean": float(ada.mean()),
                                         "p95": float(np.percentile(ada, 95))},
        "mcts_iterations_per_s": float(np.median(rates)),
        "decision_latency_ms": {"mean": float(lat.mean()), "p95": float(np.percentile(lat, 95))},
        "default_iterations": planner.params.iterations,
        "max_depth": planner.params.max_depth,
        "decisions": len(idx),
    }


def _numba_compile_s() -> dict[str, float]:
    """Seconds a fresh process spends compiling the planner's kernels (an empty numba cache)
    and loading them (the cache filled): what a user pays once, and per process after."""
    import os
    import subprocess
    import sys
    import tempfile

    code = ("import time; from guide_sim.scene import load_scene; "
            "from planner.mcts_guide import MCTSPlanner; "
            "layout = load_scene('scene1').layout; "
            "MCTSPlanner.__init__.__globals__; t = time.perf_counter(); "
            "MCTSPlanner(layout); print(time.perf_counter() - t)")
    out: dict[str, float] = {}
    with tempfile.TemporaryDirectory() as cache:
        env = {**os.environ, "NUMBA_CACHE_DIR": cache}
        for key in ("cold", "cached"):
            run = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                                 text=True, check=True)
            out[key] = float(run.stdout.strip().splitlines()[-1])
    return out


def bench_world() -> dict[str, Any]:
    from guide_sim.bench import world

    return world.run()


def bench_loop() -> dict[str, Any]:
    from guide_sim.bench import loop

    return loop.run()


def bench_crowd() -> dict[str, Any]:
    from guide_sim.bench import crowd

    return crowd.run()


def bench_growth() -> dict[str, Any]:
    from guide_sim.bench import growth

    return growth.run()


def bench_workers() -> dict[str, Any]:
    from guide_sim.bench import workers

    return workers.run()


def bench_study() -> dict[str, Any]:
    from guide_sim.bench.study import study_wall_time

    return study_wall_time()


GROUPS: dict[str, Callable[[], dict[str, Any]]] = {
    "prediction": bench_prediction,
    "planner": bench_planner,
    "world": bench_world,
    "loop": bench_loop,
    "crowd": bench_crowd,
    "growth": bench_growth,
    "workers": bench_workers,
    "study": bench_study,
}

SLOW_GROUPS = ("workers", "study")
"""Run only when asked (``--only``): tens of seconds to minutes of studies."""


EXTRAS: dict[str, tuple[tuple[str, str, str], ...]] = {
    "prediction": (("mdptoolbox", "pymdptoolbox", "bench"),),
    "crowd": (("navground", "navground", "sfm"),),
    "growth": (("navground", "navground", "sfm"),),
}
"""group -> (module, distribution, guide-sim extra) of each optional library it needs."""


def check_extras(names: list[str]) -> None:
    """Refuse, before anything is measured, groups whose optional libraries are missing:
    one line naming the group and the extra that installs them."""
    import importlib

    for name in names:
        for module, dist, extra in EXTRAS.get(name, ()):
            try:
                importlib.import_module(module)
            except ImportError:
                what = "bench" if len(names) > 1 else f"bench --only {name}"
                raise GuideSimError(
                    f"{what}: the {name} group needs {dist} (pip install 'guide-sim[{extra}]'"
                    + ("; or choose a group with --only" if len(names) > 1 else "")
                    + ")") from None


def run(only: str | None = None) -> dict[str, Any]:
    """Run the benchmark groups (all but SLOW_GROUPS unless asked) and return their figures."""
    if only is not None and only not in GROUPS:
        raise GuideSimError(f"--only: unknown group {only!r} (choose {', '.join(GROUPS)})")
    names = [only] if only else [g for g in GROUPS if g not in SLOW_GROUPS]
    check_extras(names)
    return {name: GROUPS[name]() for name in names}

"""One physics trial's loop timed by the wall clock and by the process's CPU time: what the
groups ``loop``, ``crowd`` and ``growth`` compare (the guide and the plant are built before the
clocks start: a study pays them once per trial, the loop every control period)."""

from __future__ import annotations

import time

from guide_sim.scene import Scene
from guide_sim.trial.config import DEFAULT_CONFIG, TrialConfig
from guide_sim.trial.guides import make_guide
from guide_sim.trial.loop import ClosedLoop


def timed_trial(scene: Scene, planner: str, seed: int,
                config: TrialConfig = DEFAULT_CONFIG) -> tuple[float, float, float]:
    """(simulated s, wall s, CPU s) of the physics trial's loop (model visitor)."""
    guide = make_guide(planner, scene, config)
    loop = ClosedLoop(scene, seed, config=config)
    wall, cpu = time.perf_counter(), time.process_time()
    while not loop.done:
        obs = loop.observe()
        t = time.perf_counter()
        cmd = guide.command(obs)
        loop.step(cmd, (time.perf_counter() - t) * 1000.0)
    return loop.plant.sim_time, time.perf_counter() - wall, time.process_time() - cpu

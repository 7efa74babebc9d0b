"""One physics trial's loop timed by the wall clock and by the process's CPU time: what the
groups ``loop``, ``crowd`` and ``growth`` compare (the guide and the plant are built before the
clocks start: a study pays them once per trial, the loop every control period)."""

from __future__ import annotations

import contextlib
import time
from collections.abc import Iterator

import mujoco

from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.scene import Scene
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


@contextlib.contextmanager
def physics_timer() -> Iterator[list[float]]:
    """Wall seconds spent in ``mujoco.mj_step`` while the block runs (the list's one element):
    the plant looks mj_step up every control period, so the timing wrapper sees every step
    (it adds two clock reads, ~0.1 us, to each)."""
    spent = [0.0]
    step, clock = mujoco.mj_step, time.perf_counter

    def timed(model: mujoco.MjModel, data: mujoco.MjData) -> None:
        t = clock()
        step(model, data)
        spent[0] += clock() - t

    mujoco.mj_step = timed
    try:
        yield spent
    finally:
        mujoco.mj_step = step


def time_shares(scene: Scene, planner: str, seed: int,
                config: TrialConfig = DEFAULT_CONFIG) -> dict[str, float]:
    """Where the physics trial's loop spends its wall time: ``physics`` (mj_step),
    ``decisions`` (the guide's commands) and ``rest`` (everything else of the loop: the
    controllers, perception, the visitor, bookkeeping) as fractions, and the rest per control
    period [us]."""
    guide = make_guide(planner, scene, config)
    loop = ClosedLoop(scene, seed, config=config)
    decisions = 0.0
    with physics_timer() as physics:
        wall = time.perf_counter()
        while not loop.done:
            obs = loop.observe()
            t = time.perf_counter()
            cmd = guide.command(obs)
            decisions += time.perf_counter() - t
            loop.step(cmd, 0.0)
        wall = time.perf_counter() - wall
    rest = wall - physics[0] - decisions
    return {"physics": physics[0] / wall, "decisions": decisions / wall, "rest": rest / wall,
            "rest_per_period_us": rest / max(loop.tick, 1) * 1e6}

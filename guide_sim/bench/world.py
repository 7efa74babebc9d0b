"""Benchmark group ``world``: raw physics speed, pointing-IK latency and the separation
monitor's cost per control period."""

from __future__ import annotations

import math
import time
from typing import Literal, overload

import mujoco
import numpy as np

from guide_sim.scene import load_scene
from guide_sim.sim.arm.gestures import GestureSolver
from guide_sim.sim.plants.mujoco_plant import MujocoPlant
from guide_sim.sim.robot import RobotHandle, VisitorHandle
from guide_sim.sim.world import build_model, make_data


@overload
def physics_rtf(scene_name: str = ..., sim_seconds: float = ...,
                cpu: Literal[False] = ...) -> float: ...


@overload
def physics_rtf(scene_name: str = ..., sim_seconds: float = ..., *,
                cpu: Literal[True]) -> tuple[float, float]: ...


def physics_rtf(scene_name: str = "scene1", sim_seconds: float = 20.0,
                cpu: bool = False) -> float | tuple[float, float]:
    """Simulated seconds per wall second of raw mj_step on a scene (robot and visitor
    walking, so the actuators and the broad phase do real work); with ``cpu``, (per wall
    second, per second of the process's CPU time)."""
    model = build_model(load_scene(scene_name))
    data = make_data(model)
    data.ctrl[:] = 0.0
    # gentle constant commands: base and visitor drift at 0.3 m/s, away from the walls
    RobotHandle(model).set_base_velocity(data, 0.3, 0.0, 0.1)
    VisitorHandle(model).set_velocity(data, 0.3, 0.0)
    steps = round(sim_seconds / model.opt.timestep)
    for _ in range(100):  # warm-up
        mujoco.mj_step(model, data)
    t0, c0 = time.perf_counter(), time.process_time()
    for _ in range(steps):
        mujoco.mj_step(model, data)
    wall, used = time.perf_counter() - t0, time.process_time() - c0
    simulated = steps * model.opt.timestep
    return (simulated / wall, simulated / used) if cpu else simulated / wall


def ik_solve_ms(scene_name: str = "scene1", n: int = 200, seed: int = 0) -> dict[str, float]:
    """Latency [ms] of one pointing solve, warm-started from the previous gesture's pose, for
    random targets in the front hemisphere at 2-15 m."""
    model = build_model(load_scene(scene_name))
    data = make_data(model)
    solver = GestureSolver(model)
    x0, y0, yaw0 = solver.robot.base_pose(data)
    rng = np.random.default_rng(seed)
    q = data.qpos.copy()
    times = []
    for _ in range(n):
        az = yaw0 + rng.uniform(-0.48 * math.pi, 0.48 * math.pi)
        r = rng.uniform(2.0, 15.0)
        target = np.array([x0 + r * math.cos(az), y0 + r * math.sin(az), rng.uniform(0.3, 3.0)])
        t0 = time.perf_counter()
        g = solver.solve_pointing(q, target)
        times.append((time.perf_counter() - t0) * 1e3)
        q[solver.robot.arm_qpos_adr(g.arm)] = g.q_arm
    return {"median": float(np.median(times)), "p95": float(np.percentile(times, 95))}


def separation_cost(scene_name: str = "scene1", bystanders: int = 8, periods: int = 500,
                    seed: int = 0) -> dict[str, float]:
    """The separation monitor's work per control period (its ``limit`` and ``enforce`` for the
    visitor and ``bystanders`` people near the robot, the base driving at them) against one
    physics control period of the same plant (``MujocoPlant.advance``, which includes it),
    in one run (the median of five interleaved rounds): {"monitor_us", "period_us"
    [microseconds], "share" of the period's wall time, "share_of_control_dt" of the simulated
    control period}."""
    plant = MujocoPlant(load_scene(scene_name), bystanders=bystanders)
    rng = np.random.default_rng(seed)
    x, y = (float(c) for c in plant.robot_xy())
    people = np.c_[rng.normal([x, y], 1.2, (bystanders + 1, 2)),
                   rng.normal(0.0, 0.8, (bystanders + 1, 2))]
    plant.place_bystanders(people[1:, :2], people[1:, 2:])
    plant.drive(np.array([[x + 3.0, y]]), 1.0)
    for _ in range(20):  # warm-up (and the compiled kernels loaded)
        plant.advance()
    monitor = plant.separation

    def monitor_period() -> float:
        t0 = time.perf_counter()
        for k in range(periods):
            vx, vy = monitor.limit(0.0, x, y, 1.0, 0.2, 0.8, 0.1 * (k % 3), people)
            monitor.enforce(x, y, vx, vy, 0.8, 0.1, people)
        return (time.perf_counter() - t0) / periods

    def plant_period() -> float:
        t0 = time.perf_counter()
        for _ in range(periods // 5):
            plant.advance()
        return (time.perf_counter() - t0) / (periods // 5)

    rounds = [(monitor_period(), plant_period()) for _ in range(5)]  # interleaved: one load
    monitor_s = float(np.median([m for m, _ in rounds]))
    period_s = float(np.median([p for _, p in rounds]))
    return {"monitor_us": monitor_s * 1e6, "period_us": period_s * 1e6,
            "share": float(np.median([m / p for m, p in rounds])),
            "share_of_control_dt": monitor_s / plant.control_dt}


def run() -> dict:
    """{"physics_rtf": float, "ik_solve_ms": {"median": float, "p95": float},
    "separation": {"monitor_us", "period_us", "share", "share_of_control_dt"}}, measured
    now."""
    return {"physics_rtf": physics_rtf(), "ik_solve_ms": ik_solve_ms(),
            "separation": separation_cost()}


if __name__ == "__main__":
    import json
    import sys

    from guide_sim.common.streams import module_main

    sys.exit(module_main("python -m guide_sim.bench.world",
                         "it prints the world benchmark as JSON; guide-sim bench --only world "
                         "is the command", lambda: print(json.dumps(run()))))

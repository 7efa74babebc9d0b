"""Closed-loop guided trials: guide replanned every t_per_step from the measured state.

Schedule (both plants): at t = k T the guide observes the measured visitor history and robot
position and commands a behavior and a base target; the visitor then picks its next cell,
reacting to the behavior and to where the robot is visibly heading (its measured position
moved towards the target at the behavior's speed for one step: the robot model the planner
predicts with), and walks there over T; controllers run every control period, where metrics
are sampled.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from guide_sim.errors import GuideSimError
from guide_sim.human import StochasticVisitor, visitor_profile
from guide_sim.metrics import compute_metrics
from guide_sim.plants import GestureCommand, KinematicPlant, Plant
from guide_sim.results import Trajectory, TrialResult, TrialSummary
from guide_sim.scene import Scene
from planner.apf import APFGuide
from planner.behaviors import LEADING, Behavior
from planner.cost import GuidingMap
from planner.guide import Command, Guide, Observation
from planner.mcts_guide import MCTSParams, MCTSPlanner, move_toward
from planner.paths import truncate

PLANNERS = ("mcts", "mcts-leading", "apf")
POINT_HEIGHT = 0.9
"""Height [m] of the point a gesture aims at when it points at a floor waypoint."""
BOARD_HEIGHT = 1.5
"""Height [m] of a board's centre, aimed at when the gesture points at the destination."""
HEAD_HEIGHT = 1.6
"""Height [m] of the visitor's eyes, where the robot looks."""
GESTURE_DRIVE_SPEED = LEADING.speed
"""A gesture step drives to its spot at this speed [m/s], then the base stops for the gesture
(it covers no more ground than the behavior's own speed allows in a step)."""


def make_guide(name: str, scene: Scene) -> Guide:
    """A guide by planner name for a scene."""
    layout = scene.layout
    arrival = scene.task.arrival_radius
    if name == "mcts":
        return MCTSPlanner(layout, MCTSParams(arrival_radius=arrival), name="mcts")
    if name == "mcts-leading":
        return MCTSPlanner(layout, MCTSParams(arrival_radius=arrival, behaviors=(LEADING,)),
                           name="mcts-leading")
    if name == "apf":
        return APFGuide(layout)
    raise GuideSimError(f"--planner: unknown {name!r} (choose {', '.join(PLANNERS)})")


def perceived_robot_position(robot_xy: np.ndarray, goal_xy: np.ndarray,
                             behavior: Behavior | None, t_per_step: float = 1.0) -> np.ndarray:
    """Where the visitor sees the robot for this step: heading to its goal at the behavior's
    speed, the point it reaches by the end of the step (the planner's robot model)."""
    if behavior is None:
        return robot_xy
    return move_toward(robot_xy, goal_xy, behavior.speed * t_per_step)


def decision_seed(seed: int, step: int) -> int:
    return int(np.random.SeedSequence([seed, step]).generate_state(1)[0])


@dataclass
class TrialHooks:
    """Optional observers of a running trial (recording)."""

    on_tick: Callable[[Plant], None] | None = None
    on_decision: Callable[[Plant, Command, np.ndarray, float], None] | None = None
    on_utterance: Callable[[float, str], None] | None = None


def run_trial(
    scene: Scene,
    planner: str,
    seed: int,
    *,
    visitor: str = "model",
    kinematic: bool = False,
    plant: Plant | None = None,
    hooks: TrialHooks | None = None,
) -> TrialResult:
    """One guided trial; a kinematic plant unless a (physics) plant is passed in."""
    guide = make_guide(planner, scene)
    profile = visitor_profile(visitor)
    layout = scene.layout
    guiding = guide.guiding if hasattr(guide, "guiding") else GuidingMap(layout)
    task = scene.task
    if plant is None:
        if not kinematic:
            from guide_sim.physics import MujocoPlant

            plant = MujocoPlant(scene)
        else:
            plant = KinematicPlant(np.array(task.robot_start), np.array(task.human_start))
    hooks = hooks or TrialHooks()
    person = StochasticVisitor(layout, profile, seed, np.array(task.human_start))
    T = person.step_duration
    steps_per_decision = round(T / plant.control_dt)
    l = person.model.params.history
    history = [plant.visitor_xy()] * (l + 1)
    dest = np.asarray(scene.destination.view_point)
    board = np.array([*scene.destination.position, BOARD_HEIGHT])

    t_log, v_log, r_log, b_log = [], [], [], []
    latencies, iterations, capped = [], [], 0
    utterances: list[tuple[float, str]] = []
    behavior = None
    wall0 = time.perf_counter()
    tick = 0
    arrived = False
    max_ticks = round(task.time_limit / plant.control_dt)
    while tick < max_ticks and not arrived:
        k, phase = divmod(tick, steps_per_decision)
        if phase == 0:
            if k > 0:
                history = history[1:] + [plant.visitor_xy()]
            obs = Observation(plant.sim_time, np.array(history), plant.robot_xy(),
                              decision_seed(seed, k))
            t0 = time.perf_counter()
            cmd = guide.command(obs)
            latencies.append((time.perf_counter() - t0) * 1000.0)
            if cmd.plan is not None:
                iterations.append(cmd.plan.stats.iterations)
                capped += int(cmd.plan.stats.time_capped)
            if cmd.utterance and (behavior is None or not behavior.gestures
                                  or not utterances or utterances[-1][1] != cmd.utterance):
                utterances.append((plant.sim_time, cmd.utterance))
                if hooks.on_utterance:
                    hooks.on_utterance(plant.sim_time, cmd.utterance)
            behavior = cmd.behavior
            waypoints = _base_waypoints(guiding, plant.robot_xy(), cmd.target_xy)
            drive_speed = cmd.behavior.speed
            if cmd.behavior.gestures:
                # Reach this step's spot (as far as the behavior's speed allows in a step) at
                # the base's full speed, then stop and point.
                here = plant.robot_xy()[None]
                reach = truncate(np.vstack([here, waypoints]), cmd.behavior.speed * T)[1:]
                waypoints, drive_speed = reach, GESTURE_DRIVE_SPEED
            gesture = None
            spot = waypoints[-1] if len(waypoints) else plant.robot_xy()
            room = float(layout.lookup(layout.clearance, spot)) >= cmd.behavior.clearance
            if cmd.behavior.gestures and cmd.point_at_xy is not None and room:
                # (No room for an arm out at the spot: speak and look, keep the arms down.)
                at_board = np.linalg.norm(cmd.point_at_xy - dest) < 1e-6
                target = board if at_board else np.array([*cmd.point_at_xy, POINT_HEIGHT])
                gesture = GestureCommand(target, np.array([*plant.visitor_xy(), HEAD_HEIGHT]))
            plant.command_robot(waypoints, drive_speed, gesture)
            if hooks.on_decision:
                hooks.on_decision(plant, cmd, np.array(history), latencies[-1])
            seen = perceived_robot_position(plant.robot_xy(), cmd.target_xy, behavior, T)
            target = person.decide(plant.visitor_xy(), seen, behavior)
            plant.command_visitor(target, float(np.linalg.norm(target - plant.visitor_xy())) / T)
        plant.advance()
        tick += 1
        vxy = plant.visitor_xy()
        t_log.append(plant.sim_time)
        v_log.append(vxy)
        r_log.append(plant.robot_xy())
        b_log.append(behavior.name if behavior else "none")
        if hooks.on_tick:
            hooks.on_tick(plant)
        arrived = bool(np.linalg.norm(vxy - dest) <= task.arrival_radius)
    wall = time.perf_counter() - wall0
    traj = Trajectory(np.array(t_log), np.array(v_log), np.array(r_log), tuple(b_log))
    m = compute_metrics(scene, traj, plant.control_dt)
    lat = np.array(latencies) if latencies else np.zeros(1)
    summary = TrialSummary(
        scene=scene.name, planner=planner, seed=seed, visitor=visitor,
        kinematic=isinstance(plant, KinematicPlant),
        success=m.success, arrival_time=m.arrival_time, duration=m.duration,
        time_limit=task.time_limit, ambiguity_ratio=m.ambiguity_ratio,
        discomfort_intimate_ratio=m.discomfort_intimate_ratio,
        discomfort_personal_ratio=m.discomfort_personal_ratio,
        behavior_time=m.behavior_time, decisions=len(latencies),
        plan_latency_ms={"mean": float(lat.mean()), "p95": float(np.percentile(lat, 95))},
        mcts_iterations=float(np.mean(iterations)) if iterations else None,
        collisions=plant.collisions(), sim_time=float(plant.sim_time), wall_time=wall,
        min_distance=m.min_distance, path_length=m.path_length,
        time_not_moving=m.time_not_moving,
        extra={"time_capped_decisions": capped, "utterances": len(utterances)},
    )
    return TrialResult(summary, traj, tuple(utterances))


def _base_waypoints(guiding: GuidingMap, robot_xy: np.ndarray, target_xy: np.ndarray
                    ) -> np.ndarray:
    """A collision-free base path to the target (straight when clear)."""
    layout = guiding.layout
    target = np.asarray(target_xy, float)
    if not layout.lookup(layout.free_robot, target):
        return np.zeros((0, 2))  # never drive into an obstacle: hold position
    if layout.segment_clear(robot_xy, target, layout.free_robot):
        return target[None]
    return guiding.robot_path(robot_xy, target)[1:]

"""Closed-loop guided trials: the guide replanned every decision period from the measured state.

Schedule (both plants): at t = k T the guide observes the measured visitor history and robot
position and commands a behavior and a base target; the behavior executor turns it into plant
commands; the visitor then picks its next target, reacting to the behavior and to where the
robot is visibly heading (its measured position moved towards the target at the behavior's
speed for one step: the robot model the planner predicts with), and walks there over T;
controllers run every control period, where metrics are sampled. The trial ends at arrival
or the time limit.

:class:`ClosedLoop` is that schedule one decision period at a time (the Gymnasium environment
steps it); :func:`run_trial` drives it with a guide from the registry.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from guide_sim.common.errors import GuideSimError
from guide_sim.common.planar import norm
from guide_sim.common.provenance import file_sha256, package_version, source_hash
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.perception.percept import Perceiver
from guide_sim.scene import Scene
from guide_sim.sim.plants.kinematic_plant import KinematicPlant
from guide_sim.sim.plants.plant import Plant
from guide_sim.sim.plants.separation import min_separation
from guide_sim.sim.plants.stability import PhysicsDivergedError
from guide_sim.summary.metrics import compute_metrics, trial_collisions, walk_cost
from guide_sim.summary.results import Trajectory, TrajectoryBuffer, TrialResult, TrialSummary
from guide_sim.trial.crowd import TrialCrowd, make_crowd
from guide_sim.trial.execution import Execution
from guide_sim.trial.group import TrialGroup, group_size
from guide_sim.trial.guides import make_guide
from guide_sim.trial.kinds import BehaviorExecutor
from guide_sim.trial.pointing import PointingMonitor, PointingSample
from guide_sim.trial.visitors import make_visitor
from guide_sim.trial.warm import compile_world
from guide_sim.visitors.base import RobotCue, watches
from guide_sim.visitors.bystanders import effective_count
from planner.behaviors import Behavior
from planner.guide import Command, Observation
from planner.mcts_guide import move_toward


def perceived_behavior(config: TrialConfig, behavior: Behavior) -> Behavior:
    """The configuration's record of the behavior a command names: what a visitor perceives
    and reacts to is the configured behavior (its xi, radius, speed, kind), whatever numbers
    the guide's Command carries."""
    try:
        return config.behaviors[behavior.name]
    except (KeyError, AttributeError):
        names = ", ".join(config.behaviors)
        raise GuideSimError(f"Command.behavior: {getattr(behavior, 'name', behavior)!r} is not "
                            f"a behavior of the configuration ({names}; a new one is "
                            "listed in planner.behaviors.BEHAVIORS)") from None


def perceived_robot_position(robot_xy: np.ndarray, goal_xy: np.ndarray,
                             behavior: Behavior | None, t_per_step: float = 1.0) -> np.ndarray:
    """Where the visitor sees the robot for this step: heading to its goal at the behavior's
    speed, the point it reaches by the end of the step (the planner's robot model)."""
    if behavior is None:
        return robot_xy
    return move_toward(robot_xy, goal_xy, behavior.speed * t_per_step)


def decision_seed(seed: int, step: int) -> int:
    """The seed of decision ``step`` of trial ``seed`` (independent streams)."""
    return int(np.random.SeedSequence([seed, step]).generate_state(1)[0])


@dataclass
class TrialHooks:
    """Optional observers of a running trial (recording, video)."""

    on_tick: Callable[[Plant], None] | None = None
    on_decision: Callable[[Plant, Command, np.ndarray, float], None] | None = None
    on_utterance: Callable[[float, str], None] | None = None
    on_pointing: Callable[[float, PointingSample | None, Perceiver | None], None] | None = None
    """Every control period of a gesture step: (time, the executed ray and its error, the
    visitor's perceiver, to read where the ray lands with its own bias, ``reading(ray,
    noise=False)``, when the hook likes); once with None when the gesture ends."""


class Speech:
    """The robot's utterances: a gesture step repeats its sentence only after a change."""

    def __init__(self, on_utterance: Callable[[float, str], None] | None = None) -> None:
        self.said: list[tuple[float, str]] = []
        self._on_utterance = on_utterance

    def say(self, t: float, text: str | None, continuing_gesture: bool) -> None:
        """Say ``text`` at ``t`` unless the previous step gestured and said the same."""
        if not text or (continuing_gesture and self.said and self.said[-1][1] == text):
            return
        self.said.append((t, text))
        if self._on_utterance:
            self._on_utterance(t, text)


def trial_scene(scene: Scene, config: TrialConfig) -> Scene:
    """The scene as a trial of ``config`` sees it: its walls and boards built as
    ``config.world.hall`` (the aim at a board, the arm's room, the model and the recording all
    read the scene's)."""
    return scene.with_hall(config.world.hall)


def make_plant(scene: Scene, config: TrialConfig, *, kinematic: bool) -> Plant:
    """The MuJoCo plant (with a body for each bystander of the trial and each member of its
    group beside the visitor: those first), or the kinematic one."""
    if kinematic:
        return KinematicPlant(np.array(scene.task.robot_start), np.array(scene.task.human_start),
                              config.execution.control_dt, config.base,
                              scene=trial_scene(scene, config), world=config.world,
                              separation=config.separation)
    from guide_sim.sim.plants.mujoco_plant import MujocoPlant

    return MujocoPlant(trial_scene(scene, config), control_dt=config.execution.control_dt,
                       world=config.world, gesture=config.gesture, base=config.base,
                       visitor_body=config.visitor_body, separation=config.separation,
                       bystanders=effective_count(scene, config.bystanders)
                       + group_size(scene, config) - 1)


class ClosedLoop:
    """One trial's closed loop: ``observe`` at a decision, ``step`` through its period.

    Args:
        visitor: A name from the visitor registry.
        seed: The trial seed: the visitor's randomness and each decision's seed derive from it.
        plant: A plant to drive (default: the MuJoCo plant, or the kinematic one).
        scene_hash: The summary's ``scene_hash`` (default: the hash of the file at
            ``scene.path``; a study passes the hash of the bytes it sent to the worker).
    """

    def __init__(self, scene: Scene, seed: int, *, visitor: str = "model",
                 config: TrialConfig = DEFAULT_CONFIG, kinematic: bool = False,
                 plant: Plant | None = None, hooks: TrialHooks | None = None,
                 scene_hash: str | None = None) -> None:
        scene = trial_scene(scene, config)
        self.scene, self.seed, self.visitor_name, self.config = scene, seed, visitor, config
        self.visitor = make_visitor(visitor, scene, config, seed)
        crowd = make_crowd(scene, config, seed)
        self.plant = plant if plant is not None else make_plant(scene, config,
                                                                kinematic=kinematic)
        # the control periods' kernels, before any clock starts
        compile_world(physics=not isinstance(self.plant, KinematicPlant))
        self.group: TrialGroup | None = None if group_size(scene, config) == 1 else \
            TrialGroup(scene, config, seed, visitor, self.visitor, self.plant)
        """The visitors guided with the visitor (None: it is guided alone)."""
        extra = 0 if self.group is None else self.group.extra
        self.crowd: TrialCrowd | None = None if crowd is None else TrialCrowd(
            crowd, self.plant, self.visitor, members=extra)
        """The bystanders and what they do in the hall (None: the hall holds none)."""
        if self.group is not None:
            members = (self.group.others_xy(), self.group.velocity())
            if self.crowd is not None:
                self.crowd.members = members
                self.crowd.place()
            else:
                self.plant.place_bystanders(*members)
        self.hooks = hooks or TrialHooks()
        self.executor = BehaviorExecutor(scene, config)
        self.speech = Speech(self.hooks.on_utterance)
        self.period = config.decision_period
        self.ticks_per_decision = round(self.period / self.plant.control_dt)
        self.max_ticks = round(scene.task.time_limit / self.plant.control_dt)
        self.history = [self.plant.visitor_xy()] * (config.prediction.history + 1)
        self.log = TrajectoryBuffer()
        self.latencies: list[float] = []
        self.iterations: list[int] = []
        self.capped = 0
        self.beliefs: list[float] = []
        """p(follower) per decision of a guide that keeps a belief over the visitor's kind."""
        self.behavior: Behavior | None = None
        self.execution: Execution | None = None
        """What the robot did in the last decision period (the executor's account)."""
        self.decisions = 0
        self.tick = 0
        self.arrived = False
        self.invalid_reason: str | None = None if self.plant.unusable is None else \
            f"{self.plant.unusable}; the trial is not run"
        """Set when the plant's physics diverged (the trial stopped there) or the plant is
        unusable (no step runs): not a result."""
        self._stopped_at: float | None = None
        self._destination = tuple(float(c) for c in scene.destination.view_point)
        self._arrival_radius = scene.task.arrival_radius
        self._wall = 0.0
        self._start = (self.plant.visitor_xy(), self.plant.robot_xy())
        self._scene_hash = scene_hash if scene_hash is not None else file_sha256(scene.path)
        self._human_contacts = 0
        self._human_contact_samples: list[int] = []
        self._watch: tuple[np.ndarray, Behavior, float] | None = None
        """(visible heading, behavior, end) of a step whose gesture the visitor watches."""
        self.pointing = PointingMonitor()
        """How well the arm points (physics: the summary's pointing fields)."""
        self._pointing_shown = False

    @property
    def done(self) -> bool:
        """Arrived, at the time limit, or stopped because the physics diverged."""
        return self.arrived or self.tick >= self.max_ticks or self.invalid_reason is not None

    def observe(self) -> Observation:
        """The measured state for the next decision (arrays of the guide's own: a plant hands
        out read-only ones, which compiled code would type apart)."""
        return Observation(self.plant.sim_time, np.array(self.history),
                           np.array(self.plant.robot_xy()),
                           decision_seed(self.seed, self.decisions),
                           None if self.group is None else self.group.history())

    def step(self, cmd: Command, latency_ms: float = 0.0) -> None:
        """Execute one decision: command the robot and the visitor, then run control periods
        until the next decision, arrival or the time limit."""
        wall0 = time.perf_counter()
        plant, hooks = self.plant, self.hooks
        self.latencies.append(latency_ms)
        if cmd.plan is not None:
            self.iterations.append(cmd.plan.iterations)
            self.capped += int(cmd.plan.time_capped)
            if cmd.plan.visitor_type_belief is not None:
                self.beliefs.append(cmd.plan.visitor_type_belief)
        perceived = perceived_behavior(self.config, cmd.behavior)
        continuing = self.execution is not None and self.execution.gesturing
        self.behavior = cmd.behavior
        self.execution = execution = self.executor.start(plant, cmd)
        self.pointing.start_step(plant.sim_time, execution.aim_xyz if execution.arm else None)
        self.speech.say(plant.sim_time, execution.utterance, continuing)
        if hooks.on_decision:
            hooks.on_decision(plant, cmd, np.array(self.history), latency_ms)
        seen = perceived_robot_position(plant.robot_xy(), cmd.target_xy, perceived,
                                        self.period)
        cue = RobotCue(seen, perceived, plant.posed_bodies(), execution.utterance,
                       execution.aim_xyz)
        target = self.visitor.decide(plant.visitor_xy(), cue)
        self._command_visitor(target, self.period)
        if self.group is not None:
            self.group.decide(cue, plant.sim_time, self.period)
        self._watch = (seen, perceived, plant.sim_time + self.period) if execution.arm and \
            hasattr(self.visitor, "reconsider") else None
        self.decisions += 1
        for _ in range(self.ticks_per_decision):
            if self.done:
                break
            try:
                self._control_period()
            except PhysicsDivergedError as e:
                self.invalid_reason = f"physics diverged: {e}"
                self._stopped_at = e.sim_time
        if not self.done:
            self.history = self.history[1:] + [plant.visitor_xy()]
        self._wall += time.perf_counter() - wall0

    def _command_visitor(self, target: np.ndarray, duration: float) -> None:
        """Command the visitor's body (and tell its group where it walks)."""
        self.plant.command_visitor(target, duration)
        if self.group is not None:
            self.group.lead(target, duration, self.plant.sim_time)

    def _control_period(self) -> None:
        plant = self.plant
        if self._watch is not None:
            self._reconsider()
        self.executor.tick(plant)
        crowd = self.crowd
        if crowd is not None:
            crowd.before_steer()
        steer = self.visitor.steer(plant.sim_time, plant.visitor_xy(), plant.robot_xy())
        if steer is not None:
            self._command_visitor(*steer)
        group = self.group
        if group is not None:
            group.advance(plant.sim_time, plant.robot_xy())
            if crowd is not None:
                crowd.members = (group.others_xy(), group.velocity())
            else:
                plant.place_bystanders(group.others_xy(), group.velocity())
        if crowd is not None:
            crowd.advance()
        plant.advance()
        self.tick += 1
        if group is not None:
            group.after(plant.sim_time, self.tick - 1)
        vxy = plant.visitor_xy()
        self.log.append(plant.sim_time, vxy, plant.robot_xy(), self.behavior.name,
                        None if crowd is None else crowd.crowd.xy.copy())
        if self.pointing.active:
            self._note_pointing()
        elif self._pointing_shown and self.hooks.on_pointing:
            self.hooks.on_pointing(plant.sim_time, None, None)
            self._pointing_shown = False
        self._note_contacts()
        if self.hooks.on_tick:
            self.hooks.on_tick(plant)
        dx, dy = self._destination
        self.arrived = norm(float(vxy[0]) - dx, float(vxy[1]) - dy) <= self._arrival_radius \
            if group is None else group.all_arrived

    def _reconsider(self) -> None:
        """Show the visitor the gesture of this step as it is now; a visitor that changes its
        mind walks to its new target in the rest of the step."""
        assert self._watch is not None and self.execution is not None
        seen, behavior, end = self._watch
        plant, execution, group = self.plant, self.execution, self.group
        visitor_watches = watches(self.visitor)
        if not (visitor_watches or (group is not None and group.watching)):
            return  # nobody would change its mind: no cue to build
        remaining = end - plant.sim_time
        cue = RobotCue(seen, behavior, plant.posed_bodies(), execution.utterance,
                       execution.aim_xyz)
        if visitor_watches:
            target = self.visitor.reconsider(plant.visitor_xy(), cue, remaining)
            if target is not None:
                self._command_visitor(target, remaining)
        if group is not None:
            group.reconsider(cue, plant.sim_time, remaining)

    def _note_pointing(self) -> None:
        """Measure the gesture of this control period; show it (with where the visitor reads
        it to land) to a hook that wants it."""
        sample = self.pointing.tick(self.plant.posed_bodies())
        if sample is None or self.hooks.on_pointing is None:
            return
        self.hooks.on_pointing(sample.time, sample, getattr(self.visitor, "perceiver", None))
        self._pointing_shown = True

    def _note_contacts(self) -> None:
        """Remember the sample of each new robot-visitor contact onset (who moved into whom is
        decided from the velocities there)."""
        counts = self.plant.collisions()
        n = counts.get("robot_human", 0) if counts else 0
        if n > self._human_contacts:
            self._human_contact_samples += [self.tick - 1] * (n - self._human_contacts)
            self._human_contacts = n
        if self.crowd is not None:
            self.crowd.note_contacts(self.tick - 1)

    def result(self, planner: str, wall_time: float | None = None) -> TrialResult:
        """The trial's summary, trajectory and utterances (call once done)."""
        traj = self.log.trajectory()
        dt = self.plant.control_dt
        m = compute_metrics(self.scene, traj, dt, self.config.metrics, start=self._start)
        lat = np.array(self.latencies) if self.latencies else np.zeros(1)
        errors = self.plant.visitor_tracking_errors()
        tracking = None if errors is None or not errors.size else {
            "mean": float(errors.mean()), "p90": float(np.percentile(errors, 90)),
            "max": float(errors.max())}
        # Every metric goes into the summary under its own name; an invalid trial never succeeds.
        metrics = {f.name: getattr(m, f.name) for f in fields(m)}
        if self.invalid_reason is not None:
            metrics.update(success=False, arrival_time=None)
        crowd = {} if self.crowd is None else self.crowd.summary(traj, dt, self.config.metrics)
        collisions = trial_collisions(self.scene, traj, dt, self.plant.collisions(),
                                      self._human_contact_samples, self._start)
        collisions.pop("robot_bystander", None)  # the plant's count: the crowd's says the same
        collisions |= crowd.pop("collisions", {})
        group = {} if self.group is None else self.group.summary(
            traj.t, traj.robot_xy, dt, self.config, self.scene.task.time_limit, self._start[1])
        collisions |= group.pop("collisions", {})
        if group:
            metrics["success"] = group.pop("success") and self.invalid_reason is None
        summary = TrialSummary(
            scene=self.scene.name, planner=planner, seed=self.seed, visitor=self.visitor_name,
            kinematic=isinstance(self.plant, KinematicPlant),
            time_limit=self.scene.task.time_limit, decisions=self.decisions,
            plan_latency_ms={"mean": float(lat.mean()), "p95": float(np.percentile(lat, 95))},
            mcts_iterations=float(np.mean(self.iterations)) if self.iterations else None,
            collisions=collisions,
            sim_time=float(self.plant.sim_time if self._stopped_at is None else self._stopped_at),
            wall_time=self._wall if wall_time is None else wall_time,
            **metrics,
            guide_cost=walk_cost(self.scene, self.config, traj, self.ticks_per_decision),
            code_version=package_version(), source_hash=source_hash(),
            config_digest=self.config.digest(), scene_hash=self._scene_hash,
            config=self.config.to_dict(),
            time_capped_decisions=self.capped, utterances=len(self.speech.said),
            visitor_tracking_m=tracking, **self.pointing.summary(),
            visitor_sample=self.visitor.sampled,
            valid=self.invalid_reason is None, invalid_reason=self.invalid_reason,
            visitor_type_belief=None if not self.beliefs else {
                "final": self.beliefs[-1], "mean": float(np.mean(self.beliefs))},
            **crowd, **self._separation(traj), **group,
        )
        return TrialResult(summary, traj, tuple(self.speech.said))


    def _separation(self, traj: Trajectory) -> dict[str, Any]:
        """The summary's ``protective_stops`` (the plant's separation monitor's; 0 for a
        plant without one) and ``min_separation_m`` (from the trajectory)."""
        monitor = getattr(self.plant, "separation", None)
        people = traj.visitor_xy[:, None, :]
        if traj.bystanders_xy is not None:
            people = np.concatenate([people, traj.bystanders_xy], axis=1)
        if self.group is not None:
            people = np.concatenate([people, self.group.trajectory()[:, 1:]], axis=1)
        layout = self.scene.layout
        return {"protective_stops": 0 if monitor is None else monitor.protective_stops,
                "min_separation_m": min_separation(traj.robot_xy, people,
                                                   layout.robot_radius + layout.human_radius)}


def run_trial(
    scene: Scene,
    planner: str,
    seed: int,
    *,
    visitor: str = "model",
    config: TrialConfig = DEFAULT_CONFIG,
    kinematic: bool = False,
    plant: Plant | None = None,
    hooks: TrialHooks | None = None,
    scene_hash: str | None = None,
) -> TrialResult:
    """One guided trial with the guide ``planner`` from the registry (a plug-in's process is
    ended with the trial)."""
    guide = make_guide(planner, scene, config)
    try:
        loop = ClosedLoop(scene, seed, visitor=visitor, config=config, kinematic=kinematic,
                          plant=plant, hooks=hooks, scene_hash=scene_hash)
        wall0 = time.perf_counter()
        while not loop.done:
            obs = loop.observe()
            t0 = time.perf_counter()
            cmd = guide.command(obs)
            loop.step(cmd, (time.perf_counter() - t0) * 1000.0)
        return loop.result(planner, wall_time=time.perf_counter() - wall0)
    finally:
        close = getattr(guide, "close", None)
        if callable(close):
            close()

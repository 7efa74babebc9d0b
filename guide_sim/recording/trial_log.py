"""What a physics trial logs: to rerun (body poses every tick, each decision's plan and
modality-impact fan, speech; buffered and sent as columns, guide_sim.recording.columns; what a
decision draws is worked out when the rows are sent, the per-tick distance from the finished
trial's trajectory, so that the loop itself does little more than copy) and to a video
(frames at the video's rate, captioned)."""

from __future__ import annotations

import contextlib
import functools
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numba
import numpy as np

from guide_sim.common.planar import norm
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.perception.percept import Perceiver
from guide_sim.perception.pointing import Ray
from guide_sim.recording.group_drawing import colour_members, group_decision_hook
from guide_sim.recording.video import DEFAULT_VIDEO, SimVideo, VideoParams, open_video
from guide_sim.recording.writer import Recorder
from guide_sim.scene import Scene
from guide_sim.sim.plants.mujoco_plant import MujocoPlant
from guide_sim.summary.results import TrialResult
from guide_sim.trial.group import group_size
from guide_sim.trial.loop import TrialHooks, make_plant, run_trial
from guide_sim.trial.pointing import PointingSample
from planner.guide import Command
from planner.layout import Layout
from planner.per_layout import per_layout
from planner.prediction import Guidance, HumanMotionPredictor, PredictionParams


def _reader(perceiver: Perceiver) -> Callable[[Ray], Ray]:
    """The ray as ``perceiver``'s visitor reads it, with its own bias alone (no fresh noise:
    nothing is drawn, so the recording reads it when it sends its rows); where that ray
    lands in the trial's scene is ``perceiver.reading(ray, noise=False)``."""
    return functools.partial(perceiver.observer.read, noise=False)


def _predictor(layout: Layout, params: PredictionParams) -> HumanMotionPredictor:
    """The prediction model of ``layout`` (a few ms to build; it holds no state between
    calls), one per layout object and parameters in a process."""
    return per_layout(layout, ("recording-predictor", params),
                      lambda: HumanMotionPredictor(layout, params))


@numba.njit(numba.float64[::1](numba.float64[:, ::1], numba.float64[:, ::1]), cache=True)
def _distances(visitor_xy: np.ndarray, robot_xy: np.ndarray) -> np.ndarray:
    """norm(visitor - robot) of each row, (n, 2) each [m] (the per-tick distance)."""
    out = np.empty(visitor_xy.shape[0])
    for i in range(out.size):
        out[i] = norm(visitor_xy[i, 0] - robot_xy[i, 0], visitor_xy[i, 1] - robot_xy[i, 1])
    return out


def recording_hooks(recorder: Recorder, plant: MujocoPlant,
                    config: TrialConfig = DEFAULT_CONFIG
                    ) -> tuple[TrialHooks, Callable[[TrialResult], None]]:
    """Hooks that log a running trial into ``recorder``, and what logs the rest from its
    result once it ran: the visitor-robot distance of every tick, from the trajectory (the
    same positions at the same times the hooks saw; not read every tick)."""
    predictor = _predictor(plant.scene.layout, config.prediction)
    dest = plant.scene.layout.destination
    theta_m = config.prediction.theta_m
    trail: list[np.ndarray] = []
    ticks: list[float] = []

    def on_tick(p: MujocoPlant) -> None:
        t = p.sim_time
        ticks.append(t)
        recorder.log_state(t, p.data)

    def draw_decision(t: float, cmd: Command, history: np.ndarray, latency_ms: float,
                      n_trail: int, visitor_xy: np.ndarray, robot_xy: np.ndarray) -> None:
        recorder.log_trail(t, np.array(trail[:n_trail]))
        guidance = Guidance(cmd.behavior, (float(robot_xy[0]), float(robot_xy[1])))
        p_dest = float(predictor.goal_probabilities(history, guidance)[dest])
        scalars = {"p_destination": p_dest, "plan_latency_ms": latency_ms}
        recorder.log_fan(t, visitor_xy=visitor_xy, robot_xy=robot_xy, theta_m=theta_m,
                         behavior=cmd.behavior.name if cmd.behavior is not None else None)
        plan = cmd.plan
        if plan is not None and len(plan.behaviors):
            recorder.log_plan(t, robot_xy=plan.robot_path, visitor_xy=plan.visitor_path,
                              behaviors=plan.behaviors)
            recorder.log_target_path(t, plan.target_path)
            scalars["plan_cost"] = float(plan.expected_cost)
        if plan is not None and plan.visitor_type_belief is not None:
            scalars["p_follower"] = float(plan.visitor_type_belief)
        recorder.log_scalars(t, scalars)

    def on_decision(p: MujocoPlant, cmd: Command, history: np.ndarray, latency_ms: float
                    ) -> None:
        # Drawn when the rows are next sent (Recorder.later): what the decision saw, kept.
        trail.append(history[-1])
        recorder.later(functools.partial(draw_decision, p.sim_time, cmd, history, latency_ms,
                                         len(trail), p.visitor_xy(), p.robot_xy()))

    def finish(result: TrialResult) -> None:
        traj = result.trajectory
        if not np.array_equal(np.asarray(ticks), traj.t):
            raise RuntimeError(f"{recorder.path}: the trajectory's {len(traj.t)} samples are "
                               f"not the {len(ticks)} ticks recorded")
        recorder.log_scalar_rows("distance", traj.t, _distances(
            np.ascontiguousarray(traj.visitor_xy, float),
            np.ascontiguousarray(traj.robot_xy, float)))
        for t in plant.separation.stop_times:
            recorder.log_protective_stop(t)

    def on_utterance(t: float, text: str) -> None:
        recorder.log_utterance(t, text, plant.robot.speaker_position(plant.data))

    def on_pointing(t: float, sample: PointingSample | None,
                    perceiver: Perceiver | None) -> None:
        if sample is None:  # the gesture ended: clear it, and break the error's line
            recorder.log_pointing(t)
            recorder.log_tick_scalars(t, {"pointing_error_deg": math.nan})
            return
        recorder.log_tick_scalars(t, {"pointing_error_deg": sample.error_deg})
        recorder.log_pointing(t, sample.ray, sample.aim_xyz,
                              None if perceiver is None else _reader(perceiver))

    return TrialHooks(on_tick=on_tick, on_decision=on_decision, on_utterance=on_utterance,
                      on_pointing=on_pointing), finish


def video_hooks(video: SimVideo) -> TrialHooks:
    """Hooks that film a running trial: a frame whenever one is due, the caption following
    the commanded behavior and the robot's latest utterance."""

    def on_tick(p: MujocoPlant) -> None:
        video.observe(p.sim_time, p.data)

    def on_decision(p: MujocoPlant, cmd: Command, history: np.ndarray, latency_ms: float
                    ) -> None:
        video.caption.behavior = cmd.behavior.name if cmd.behavior is not None else "none"

    def on_utterance(t: float, text: str) -> None:
        video.caption.utterance, video.caption.utterance_time = text, t

    return TrialHooks(on_tick=on_tick, on_decision=on_decision, on_utterance=on_utterance)


def combine_hooks(*hooks: TrialHooks) -> TrialHooks:
    """One TrialHooks calling each of ``hooks`` in turn (recording and video together)."""

    def chain(name: str) -> Callable[..., None] | None:
        calls = [getattr(h, name) for h in hooks if getattr(h, name) is not None]
        if len(calls) <= 1:
            return calls[0] if calls else None

        def call(*args: Any) -> None:
            for c in calls:
                c(*args)

        return call

    return TrialHooks(on_tick=chain("on_tick"), on_decision=chain("on_decision"),
                      on_utterance=chain("on_utterance"), on_pointing=chain("on_pointing"))


def observed_trial(scene: Scene, planner: str, seed: int, *, record: str | Path | None = None,
                   video: str | Path | None = None,
                   stills: Mapping[float, str | Path] | None = None, visitor: str = "model",
                   config: TrialConfig = DEFAULT_CONFIG,
                   video_params: VideoParams = DEFAULT_VIDEO) -> TrialResult:
    """One physics trial recorded to ``record`` (.rrd) and/or filmed to ``video`` (.mp4) and
    ``stills`` (time [s] -> .png). Each file appears whole, or none does if the trial fails;
    observing never changes the trial (same seed, same summary)."""
    plant = make_plant(scene, config, kinematic=False)
    assert isinstance(plant, MujocoPlant)
    colour_members(plant.model, group_size(scene, config) - 1)
    with contextlib.ExitStack() as stack:
        hooks = []
        if video is not None or stills:
            film = stack.enter_context(open_video(plant.model, video, stills, video_params))
            film.caption.title = f"{scene.name} | {planner} | seed {seed}"
            hooks.append(video_hooks(film))
        finish = None
        if record is not None:
            recorder = stack.enter_context(Recorder(record, plant.model, plant.scene))
            recording, finish = recording_hooks(recorder, plant, config)
            hooks.append(recording)
            members = group_size(scene, config) - 1
            if members:
                hooks.append(TrialHooks(on_decision=group_decision_hook(recorder, members)))
        result = run_trial(scene, planner, seed, visitor=visitor, config=config, plant=plant,
                           hooks=combine_hooks(*hooks))
        if finish is not None:
            finish(result)
        return result


def record_trial(scene: Scene, planner: str, seed: int, path: str | Path, *,
                 visitor: str = "model", config: TrialConfig = DEFAULT_CONFIG) -> TrialResult:
    """One physics trial recorded to ``path`` (.rrd), which appears whole or not at all."""
    return observed_trial(scene, planner, seed, record=path, visitor=visitor, config=config)

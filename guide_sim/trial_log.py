"""What a physics trial logs to rerun: body poses every tick, each decision's plan, speech."""

from __future__ import annotations

import numpy as np

from guide_sim.loop import TrialHooks
from guide_sim.physics import MujocoPlant
from guide_sim.recording import Recorder
from planner.behaviors import Behavior
from planner.guide import Command
from planner.prediction import Guidance, HumanMotionPredictor


def recording_hooks(recorder: Recorder, plant: MujocoPlant) -> TrialHooks:
    """Hooks that log a running trial into ``recorder``."""
    predictor = HumanMotionPredictor(plant.scene.layout)
    dest = plant.scene.layout.destination
    trail: list[np.ndarray] = []
    rng = np.random.default_rng(0)  # only for the displayed samples; the trial is unaffected

    def on_tick(p: MujocoPlant) -> None:
        recorder.log_state(p.sim_time, p.data)
        gap = float(np.linalg.norm(p.visitor_xy() - p.robot_xy()))
        recorder.log_scalars(p.sim_time, {"distance": gap})

    def on_decision(p: MujocoPlant, cmd: Command, history: np.ndarray, latency_ms: float
                    ) -> None:
        t = p.sim_time
        trail.append(history[-1])
        recorder.log_trail(t, np.array(trail))
        behavior: Behavior = cmd.behavior
        guidance = Guidance(behavior, (float(p.robot_xy()[0]), float(p.robot_xy()[1])))
        p_dest = float(predictor.predict(history, guidance, rng).goal_probabilities[dest])
        scalars = {"p_destination": p_dest, "plan_latency_ms": latency_ms}
        if cmd.plan is not None and len(cmd.plan.behaviors):
            recorder.log_plan(t, robot_xy=cmd.plan.robot_path, visitor_xy=cmd.plan.visitor_path,
                              behaviors=cmd.plan.behaviors)
            recorder.log_target_path(t, cmd.plan.target.points)
            scalars["plan_cost"] = float(cmd.plan.expected_cost)
        recorder.log_scalars(t, scalars)

    return TrialHooks(on_tick=on_tick, on_decision=on_decision,
                      on_utterance=lambda t, text: recorder.log_utterance(t, text))

"""The `predict` command's work: the prediction model alone on a scene (docs/cli.md)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.scene import Scene
from planner.prediction import Guidance, HumanMotionPredictor, Prediction

MAX_STEPS = 1000
"""Most prediction steps of one query (each is one prediction, its path printed)."""
MAX_SAMPLES = 100_000
"""Most sampler draws K per step (each costs a row of action probabilities, 264 bytes, and
a printed sample)."""


@dataclass(frozen=True)
class PredictQuery:
    """Inputs of one `predict` call; None positions come from the scene's task."""

    human: tuple[float, float] | None = None
    previous: tuple[float, float] | None = None
    robot: tuple[float, float] | None = None
    behavior: str = "leading"
    steps: int = 1
    samples: int | None = None
    seed: int = 0


def run_predict(scene: Scene, q: PredictQuery) -> tuple[dict[str, Any], list[Prediction]]:
    """Predict ``q.steps`` steps; return the JSON record and the per-step Predictions."""
    layout = scene.layout
    human = q.human if q.human is not None else scene.task.human_start
    previous = q.previous if q.previous is not None else human
    robot = q.robot if q.robot is not None else scene.task.robot_start
    for key, xy in (("--human", human), ("--previous", previous), ("--robot", robot)):
        if not all(np.isfinite(xy)):
            raise GuideSimError(f"{key}: must be finite, got ({xy[0]}, {xy[1]})")
    if not bool(layout.inside_hall(np.array(robot))):
        w, h = scene.hall_size
        raise GuideSimError(f"{scene.path}: --robot: ({robot[0]}, {robot[1]}) is outside the "
                            f"hall [0, {w:g}] x [0, {h:g}]")
    for key, xy in (("--human", human), ("--previous", previous)):
        if not bool(layout.inside_hall(np.array(xy))) or not bool(
                layout.lookup(layout.free_human, np.array(xy))):
            raise GuideSimError(f"{scene.path}: {key}: ({xy[0]}, {xy[1]}) is not a free cell "
                                "for the visitor (inside an obstacle, a wall or outside the hall)")
    if not 1 <= q.steps <= MAX_STEPS:
        raise GuideSimError(f"--steps: must be in [1, {MAX_STEPS}], got {q.steps}")
    if q.samples is not None and not 1 <= q.samples <= MAX_SAMPLES:
        raise GuideSimError(f"--samples: must be in [1, {MAX_SAMPLES:,}], got {q.samples}")
    if q.seed < 0:
        raise GuideSimError(f"--seed: must be >= 0, got {q.seed}")
    if q.behavior == "none":
        guidance = None
    elif q.behavior in (behaviors := DEFAULT_CONFIG.behaviors):
        guidance = Guidance(behaviors[q.behavior], (float(robot[0]), float(robot[1])))
    else:
        raise GuideSimError(f"--behavior: unknown {q.behavior!r} "
                            f"(choose none, {', '.join(behaviors)})")
    predictor = HumanMotionPredictor(layout)
    rng = np.random.default_rng(q.seed)
    l = predictor.params.history
    history = [np.array(previous, float)] * l + [np.array(human, float)]
    predictions = []
    for _ in range(q.steps):
        pr = predictor.predict(np.array(history[-(l + 1):]), guidance, rng, samples=q.samples)
        predictions.append(pr)
        history.append(pr.final_xy)
    first = predictions[0]
    record = {
        "goal_probabilities": {n: float(p) for n, p in
                               zip(layout.goal_names, first.goal_probabilities, strict=True)},
        "next_position": {
            "mean": [float(v) for v in first.mean_xy],
            "distribution": [[float(x), float(y), float(p)] for (x, y), p in
                             zip(first.next_xy, first.next_probabilities, strict=True) if p > 0],
        },
        "samples": [[float(x), float(y)] for x, y in first.samples_xy],
        "path": [[float(x), float(y)] for x, y in (p.final_xy for p in predictions)],
        "human": [float(human[0]), float(human[1])],
        "robot": None if guidance is None else [float(robot[0]), float(robot[1])],
        "behavior": q.behavior,
    }
    return record, predictions

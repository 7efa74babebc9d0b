"""A trial's metrics of the robot among bystanders (docs/metrics.md#bystanders).

From the robot's and the bystanders' positions at the control rate: the closest the robot came
to any bystander, the share of the trial with a bystander inside the robot's personal distance
d_p, the onsets of those intrusions that the robot made (it moved in faster than the
bystander: the who-moved-into-whom rule of the visitor's contacts, HuNavSim / SEAN 2.0), and
the robot-bystander contact onsets split the same way (MuJoCo's contacts in physics, overlaps
of the body discs in kinematic trials).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from guide_sim.config.trial_config import MetricParams
from guide_sim.scene import Scene
from guide_sim.summary.metrics import onsets, velocities


@dataclass(frozen=True)
class CrowdMetrics:
    """What :func:`crowd_metrics` measures (the summary's bystander fields)."""

    min_bystander_distance: float | None
    bystander_personal_ratio: float
    bystander_intrusions: int
    collisions: dict[str, int]
    """``robot_bystander``, ``robot_into_bystander``, ``bystander_into_robot``."""


def _robot_moved_in(robot_xy: np.ndarray, robot_v: np.ndarray, other_xy: np.ndarray,
                    other_v: np.ndarray) -> np.ndarray:
    """(k,) whether the robot approached faster than the other body along the line between
    them (ties count against the robot)."""
    line = other_xy - robot_xy
    unit = line / np.maximum(np.linalg.norm(line, axis=1, keepdims=True), 1e-12)
    robot = np.einsum("ij,ij->i", robot_v, unit)
    other = -np.einsum("ij,ij->i", other_v, unit)
    return robot >= other


def crowd_metrics(scene: Scene, robot_xy: np.ndarray, bystanders_xy: np.ndarray, dt: float,
                  params: MetricParams, *, robot_start: np.ndarray,
                  bystanders_start: np.ndarray,
                  contact_samples: Sequence[tuple[int, int]] | None) -> CrowdMetrics:
    """The metrics of a trial with bystanders.

    Args:
        robot_xy: (n, 2) the robot's base centre at each sample [m].
        bystanders_xy: (n, k, 2) the bystanders' centres at each sample [m].
        robot_start, bystanders_start: (2,) and (k, 2) the positions at t = 0.
        contact_samples: (sample, bystander) of each robot-bystander contact onset of a plant
            with contacts; None: onsets are overlaps of the planner's body discs.
    """
    r = np.asarray(robot_xy, float).reshape(-1, 2)
    b = np.asarray(bystanders_xy, float).reshape(len(r), -1, 2)
    n, k = b.shape[:2]
    v_r = velocities(r, robot_start, dt)
    v_b = np.stack([velocities(b[:, j], bystanders_start[j], dt) for j in range(k)], axis=1) \
        if n else np.zeros((0, k, 2))
    gap = np.linalg.norm(b - r[:, None, :], axis=2) if n else np.zeros((0, k))
    layout = scene.layout
    if contact_samples is None:
        touch = gap < layout.robot_radius + layout.human_radius
        contact_samples = [(int(i), j) for j in range(k) for i in onsets(touch[:, j])]
    intrusions = 0
    for j in range(k):
        idx = onsets(gap[:, j] < params.d_personal)
        intrusions += int(_robot_moved_in(r[idx], v_r[idx], b[idx, j], v_b[idx, j]).sum())
    idx = np.array([i for i, _ in contact_samples], int)
    who = np.array([j for _, j in contact_samples], int)
    robot = _robot_moved_in(r[idx], v_r[idx], b[idx, who], v_b[idx, who]) if idx.size else \
        np.zeros(0, bool)
    return CrowdMetrics(
        min_bystander_distance=float(gap.min()) if gap.size else None,
        bystander_personal_ratio=float((gap < params.d_personal).any(axis=1).mean()) if n
        else 0.0,
        bystander_intrusions=intrusions,
        collisions={"robot_bystander": int(idx.size),
                    "robot_into_bystander": int(robot.sum()),
                    "bystander_into_robot": int((~robot).sum())})

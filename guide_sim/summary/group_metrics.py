"""A group trial's metrics (docs/groups.md#metrics): every member's arrival, ambiguity and
personal-space ratio (the paper's metrics per member and for the worst one), the group's
spread (mean distance of the members to their centre), the members left behind (farther than
``group.left_behind_distance`` from every other member for longer than
``group.left_behind_time``, the issue's definition) and the robot's contacts with members 1..
(split by who moved into whom as for bystanders: guide_sim.summary.crowd_metrics)."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from guide_sim.config.trial_config import TrialConfig
from guide_sim.scene import Scene
from guide_sim.summary.crowd_metrics import crowd_metrics
from guide_sim.summary.metrics import longest_run


def spread(members_xy: np.ndarray) -> np.ndarray:
    """(k,) [m] the mean distance of the members (k, n, 2) to their centre at each sample."""
    m = np.asarray(members_xy, float)
    if not m.size:
        return np.zeros(0)
    centre = m.mean(axis=1, keepdims=True)
    return np.linalg.norm(m - centre, axis=2).mean(axis=1)


def left_behind(members_xy: np.ndarray, dt: float, distance: float, time: float) -> int:
    """How many members were, at some point, farther than ``distance`` [m] from every other
    member for longer than ``time`` [s] (continuously)."""
    m = np.asarray(members_xy, float)
    k, n = m.shape[:2]
    if n < 2 or not k:
        return 0
    gaps = np.linalg.norm(m[:, :, None, :] - m[:, None, :, :], axis=3)
    gaps[:, np.arange(n), np.arange(n)] = np.inf
    alone = gaps.min(axis=2) > distance  # (k, n)
    return int(sum(longest_run(alone[:, j]) * dt > time for j in range(n)))


def pair_geometry(pair_xy: np.ndarray, dt: float, moving: float = 0.5
                  ) -> tuple[float, float, float] | None:
    """A dyad's median spacing [m], angle [deg] between the line joining them and their
    heading (90: abreast) and speed [m/s] over the samples where their centre moves faster
    than ``moving`` [m/s] (the ETH dyads' definition, Pellegrini et al. 2009); None: they
    never did. ``pair_xy``: (k, 2, 2)."""
    m = np.asarray(pair_xy, float)
    centre = m.mean(axis=1)
    v = np.diff(centre, axis=0) / dt
    speed = np.hypot(v[:, 0], v[:, 1])
    keep = speed > moving
    if not keep.any():
        return None
    line = (m[1:, 1] - m[1:, 0])[keep]
    gap = np.hypot(line[:, 0], line[:, 1])
    cos = np.abs(np.einsum("ij,ij->i", line, v[keep])) / np.maximum(gap * speed[keep], 1e-12)
    angle = np.degrees(np.arccos(np.clip(cos, 0.0, 1.0)))
    return float(np.median(gap)), float(np.median(angle)), float(np.median(speed[keep]))


def group_metrics(scene: Scene, t: np.ndarray, members_xy: np.ndarray, robot_xy: np.ndarray,
                  dt: float, config: TrialConfig, arrival: Sequence[float | None],
                  time_limit: float, starts: np.ndarray, robot_start: np.ndarray,
                  contact_samples: Sequence[tuple[int, int]] | None) -> dict[str, Any]:
    """The summary's group fields and the member parts of its ``collisions``.

    Args:
        members_xy: (k, n, 2) every member at every sample (member 0 the guided visitor).
        arrival: Each member's first arrival [s] (None: it never arrived).
        starts, robot_start: (n, 2) where the members started, (2,) where the robot did.
        contact_samples: (sample, member - 1) of each robot contact onset with members 1..
            (physics); None: onsets are overlaps of the body discs.
    """
    m = np.asarray(members_xy, float)
    k, n = m.shape[:2]
    r = np.asarray(robot_xy, float).reshape(-1, 2)
    d_p = config.metrics.d_personal
    amb = [float(scene.in_avoid(m[:, j]).mean()) if k else 0.0 for j in range(n)]
    gap = np.linalg.norm(m - r[:, None, :], axis=2) if k else np.zeros((0, n))
    t_dp = [float((gap[:, j] < d_p).mean()) if k else 0.0 for j in range(n)]
    arrived = [a is not None and a <= time_limit for a in arrival]
    s = spread(m)
    p = config.group
    others = crowd_metrics(scene, r, m[:, 1:], dt, config.metrics, robot_start=robot_start,
                           bystanders_start=starts[1:], contact_samples=contact_samples)
    c = others.collisions
    return {
        "group_size": n,
        "members_arrived": int(sum(arrived)),
        "last_arrival_time": float(max(a for a in arrival if a is not None))
        if all(arrived) else None,
        "member_ambiguity_ratio": {str(j): a for j, a in enumerate(amb)},
        "worst_ambiguity_ratio": max(amb),
        "member_discomfort_personal_ratio": {str(j): x for j, x in enumerate(t_dp)},
        "worst_discomfort_personal_ratio": max(t_dp),
        "group_spread_m": {"mean": float(s.mean()) if s.size else 0.0,
                           "max": float(s.max()) if s.size else 0.0},
        "members_left_behind": left_behind(m, dt, p.left_behind_distance, p.left_behind_time),
        "min_member_distance": others.min_bystander_distance,
        "collisions": {"robot_member": c["robot_bystander"],
                       "robot_into_member": c["robot_into_bystander"],
                       "member_into_robot": c["bystander_into_robot"]},
        "success": bool(all(arrived)),
    }

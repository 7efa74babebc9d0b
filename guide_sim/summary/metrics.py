"""A trial's metrics from positions sampled at the control rate (docs/metrics.md).

The paper's (section IV): success, context-ambiguity ratio, discomfort ratios t_di / t_dp.
The social-navigation community's, each with its source in docs/metrics.md: path efficiency
(SocNavBench), mean robot-visitor distance and social-space ratio (HuNavSim's evaluator),
minimum time to collision, robot jerk and stalled time (Francis et al. 2023), who moved into
whom at a contact (HuNavSim / SEAN 2.0), the share of time the visitor had lost the robot
(Rio, Dachner & Warren 2018), and the paper's own cost C_final of the real walk.

Velocities are backward differences over one control period, starting from the bodies'
initial positions (the sample at t = 0 that the trajectory does not hold).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from guide_sim.config.trial_config import DEFAULT_CONFIG, MetricParams, TrialConfig
from guide_sim.scene import Scene
from guide_sim.summary.guide_cost import GuideCost
from guide_sim.summary.results import Trajectory, TrialMetrics
from planner.paths import distance_field, grid_graph


def _length(xy: np.ndarray) -> float:
    return float(np.linalg.norm(np.diff(xy, axis=0), axis=1).sum()) if len(xy) > 1 else 0.0


def _with_start(xy: np.ndarray, start: np.ndarray) -> np.ndarray:
    """(n + 1, 2): the initial position, then the samples."""
    return np.vstack([np.asarray(start, float).reshape(1, 2), np.asarray(xy, float).reshape(-1, 2)])


def velocities(xy: np.ndarray, start: np.ndarray, dt: float) -> np.ndarray:
    """(n, 2) backward-difference velocity [m/s] over the control period ending at each sample."""
    return np.diff(_with_start(xy, start), axis=0) / dt


def shortest_path_length(scene: Scene, start_xy: np.ndarray) -> float | None:
    """Length [m] of the shortest collision-free path for the visitor's body from ``start_xy``
    into the arrival disc of the destination's view point; None if there is none.

    8-connected Dijkstra over the cells where the visitor's body fits, string-pulled to
    straight segments that keep the body clear, cut where it first enters the disc (the
    walk ends there too).
    """
    layout = scene.layout
    free = layout.free_human
    goal = np.asarray(scene.destination.view_point, float)
    field = distance_field(layout, grid_graph(layout, free, np.ones(layout.shape)), goal)
    start = np.asarray(start_xy, float)
    if not np.isfinite(field.dist[int(layout.to_cell(start))]):
        return None
    pts = field.path_from(start, goal, free)
    return _length_to_disc(pts, goal, scene.task.arrival_radius)


def _length_to_disc(pts: np.ndarray, center: np.ndarray, radius: float) -> float:
    """Arc length of a polyline up to its first point within ``radius`` of ``center``."""
    seg_len = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    walked = 0.0
    for a, b, n in zip(pts[:-1], pts[1:], seg_len, strict=True):
        # first s in [0, 1] with |a + s (b - a) - c| <= r
        d, f = b - a, a - center
        qa, qb, qc = float(d @ d), float(2 * f @ d), float(f @ f - radius * radius)
        if qc <= 0.0:
            return walked
        disc = qb * qb - 4 * qa * qc
        if qa > 0.0 and disc >= 0.0:
            s = (-qb - np.sqrt(disc)) / (2 * qa)
            if 0.0 <= s <= 1.0:
                return walked + float(s * n)
        walked += float(n)
    return walked


def time_to_collision(p_rel: np.ndarray, v_rel: np.ndarray, radius: float) -> np.ndarray:
    """(n,) time [s] until two discs touch (centre distance ``radius``) if both keep their
    velocities; 0 where they overlap, inf where they never touch.

    ``p_rel`` (n, 2) is one body's position relative to the other, ``v_rel`` its relative
    velocity: the smallest t >= 0 with |p + v t| = radius.
    """
    p, v = np.asarray(p_rel, float), np.asarray(v_rel, float)
    a = np.einsum("ij,ij->i", v, v)
    b = 2.0 * np.einsum("ij,ij->i", p, v)
    c = np.einsum("ij,ij->i", p, p) - radius * radius
    disc = b * b - 4.0 * a * c
    closing = (a > 0.0) & (b < 0.0) & (disc >= 0.0)
    with np.errstate(invalid="ignore", divide="ignore"):
        t = np.where(closing, (-b - np.sqrt(np.maximum(disc, 0.0))) / (2.0 * np.where(a > 0, a, 1)),
                     np.inf)
    return np.where(c <= 0.0, 0.0, t)


def jerk_magnitudes(xy: np.ndarray, start: np.ndarray, dt: float) -> np.ndarray:
    """(n - 2,) |third difference| / dt^3 [m/s^3] of a path sampled every ``dt``."""
    pts = _with_start(xy, start)
    if len(pts) < 4:
        return np.zeros(0)
    return np.linalg.norm(np.diff(pts, n=3, axis=0), axis=1) / dt**3


def compute_metrics(scene: Scene, traj: Trajectory, dt: float,
                    params: MetricParams = DEFAULT_CONFIG.metrics, *,
                    start: tuple[np.ndarray, np.ndarray] | None = None) -> TrialMetrics:
    """Each sample stands for ``dt`` seconds of the trial (which ends at arrival or limit).

    A trajectory without a sample (a trial stopped in its first control period) has null
    distances, the ratios and times 0.

    Args:
        start: The (visitor, robot) positions at t = 0 (default: the scene's task starts).
    """
    n = len(traj.t)
    visitor0, robot0 = (np.asarray(scene.task.human_start, float),
                        np.asarray(scene.task.robot_start, float)) if start is None else start
    duration = n * dt
    dest = np.asarray(scene.destination.view_point)
    to_dest = np.linalg.norm(traj.visitor_xy - dest, axis=1)
    arrived = to_dest <= scene.task.arrival_radius
    arrival_time = float(traj.t[np.argmax(arrived)]) if arrived.any() else None
    success = arrival_time is not None and arrival_time <= scene.task.time_limit
    gap = np.linalg.norm(traj.visitor_xy - traj.robot_xy, axis=1)
    behavior_time: dict[str, float] = {}
    for name in sorted(set(traj.behavior)):
        behavior_time[name] = float(sum(1 for b in traj.behavior if b == name) * dt)

    speed = np.linalg.norm(np.diff(traj.visitor_xy, axis=0), axis=1) / dt if n > 1 else np.zeros(0)
    v_vis = velocities(traj.visitor_xy, visitor0, dt)
    v_rob = velocities(traj.robot_xy, robot0, dt)
    walked = _length(_with_start(traj.visitor_xy, visitor0))
    efficiency = None
    if arrival_time is not None and walked > 0.0:
        shortest = shortest_path_length(scene, visitor0)
        if shortest is not None:
            efficiency = float(min(1.0, shortest / walked))
    radius = scene.layout.robot_radius + scene.layout.human_radius
    ttc = time_to_collision(traj.visitor_xy - traj.robot_xy, v_vis - v_rob, radius)
    jerk = jerk_magnitudes(traj.robot_xy, robot0, dt)
    robot_still = np.linalg.norm(v_rob, axis=1) < params.still_speed
    lost = visitor_lost(scene, traj, params.lost_distance)
    return TrialMetrics(
        success=bool(success),
        arrival_time=arrival_time,
        duration=float(duration),
        ambiguity_ratio=float(scene.in_avoid(traj.visitor_xy).mean()) if n else 0.0,
        discomfort_intimate_ratio=float((gap < params.d_intimate).mean()) if n else 0.0,
        discomfort_personal_ratio=float((gap < params.d_personal).mean()) if n else 0.0,
        behavior_time=behavior_time,
        min_distance=float(gap.min()) if n else None,
        path_length={"visitor": _length(traj.visitor_xy), "robot": _length(traj.robot_xy)},
        time_not_moving=float((speed < params.still_speed).sum() * dt),
        path_efficiency=efficiency,
        mean_distance=float(gap.mean()) if n else None,
        social_space_ratio=float((gap < params.d_social).mean()) if n else 0.0,
        min_time_to_collision=float(ttc.min()) if n and np.isfinite(ttc.min()) else None,
        robot_jerk={"mean": float(jerk.mean()) if jerk.size else 0.0,
                    "max": float(jerk.max()) if jerk.size else 0.0},
        stalled_time=float((robot_still & ~arrived).sum() * dt),
        visitor_lost_ratio=float(lost.mean()) if n else 0.0,
        longest_standstill_s=longest_run(
            robot_still & (np.linalg.norm(v_vis, axis=1) < params.still_speed)) * dt,
    )


def longest_run(flags: np.ndarray) -> int:
    """The length of the longest run of True in ``flags`` (n,) (0 without one)."""
    f = np.concatenate([[False], np.asarray(flags, bool), [False]])
    edges = np.flatnonzero(np.diff(f.astype(np.int8)))
    return int((edges[1::2] - edges[::2]).max()) if edges.size else 0


def visitor_lost(scene: Scene, traj: Trajectory, lost_distance: float) -> np.ndarray:
    """(n,) whether the visitor had lost the robot at each sample: no line of sight between
    their base centres (sight-blocking obstacles, the layout's), or farther apart than
    ``lost_distance`` [m]."""
    if not len(traj.t):
        return np.zeros(0, bool)
    gap = np.linalg.norm(traj.visitor_xy - traj.robot_xy, axis=1)
    sight = scene.layout.line_of_sight(traj.visitor_xy, traj.robot_xy)
    return (gap > lost_distance) | ~sight


# --- contacts ---------------------------------------------------------------------------------


def onsets(touching: np.ndarray) -> np.ndarray:
    """Sample indices where ``touching`` becomes true (after false, or at the first sample)."""
    t = np.asarray(touching, bool)
    before = np.concatenate([[False], t[:-1]])
    return np.flatnonzero(t & ~before)


def overlap_collisions(scene: Scene, traj: Trajectory) -> dict[str, np.ndarray]:
    """Contact onsets of a plant without contacts (the kinematic one), from body overlaps:
    the robot's base disc with an obstacle or wall, and with the visitor's disc (planner radii).

    Returns sample indices per kind (``robot_obstacle``, ``robot_human``).
    """
    layout = scene.layout
    r_robot, r_human = layout.robot_radius, layout.human_radius
    xy = np.asarray(traj.robot_xy, float).reshape(-1, 2)
    w, h = scene.hall_size
    clearance = np.minimum.reduce([xy[:, 0], xy[:, 1], w - xy[:, 0], h - xy[:, 1]])
    for ob in scene.obstacles:
        clearance = np.minimum(clearance, ob.footprint.signed_distance(xy))
    gap = np.linalg.norm(traj.visitor_xy - traj.robot_xy, axis=1)
    return {"robot_obstacle": onsets(clearance < r_robot),
            "robot_human": onsets(gap < r_robot + r_human)}


def who_moved(traj: Trajectory, contact_samples: Sequence[int], dt: float,
              start: tuple[np.ndarray, np.ndarray]) -> dict[str, int]:
    """Classify robot-visitor contact onsets by who moved into whom.

    At each onset the bodies' velocities over the control period ending there are projected
    on the line from the robot to the visitor; the body approaching faster moved into the
    other (ties, e.g. both bases still while an arm touches, count against the robot).
    """
    idx = np.asarray(contact_samples, int)
    out = {"robot_into_visitor": 0, "visitor_into_robot": 0}
    if idx.size == 0:
        return out
    v_vis = velocities(traj.visitor_xy, start[0], dt)[idx]
    v_rob = velocities(traj.robot_xy, start[1], dt)[idx]
    line = traj.visitor_xy[idx] - traj.robot_xy[idx]
    unit = line / np.maximum(np.linalg.norm(line, axis=1, keepdims=True), 1e-12)
    robot_approach = np.einsum("ij,ij->i", v_rob, unit)
    visitor_approach = -np.einsum("ij,ij->i", v_vis, unit)
    robot = robot_approach >= visitor_approach
    out["robot_into_visitor"] = int(robot.sum())
    out["visitor_into_robot"] = int((~robot).sum())
    return out


def trial_collisions(scene: Scene, traj: Trajectory, dt: float,
                     plant_counts: dict[str, int] | None, human_contact_samples: Sequence[int],
                     start: tuple[np.ndarray, np.ndarray]) -> dict[str, int]:
    """The summary's ``collisions``: contact onsets per kind and who moved into whom.

    A plant with contacts (MuJoCo) gives its onset counts and the samples of its robot-visitor
    onsets; without (``plant_counts`` None, the kinematic plant) onsets are body overlaps.
    """
    if plant_counts is None:
        found = overlap_collisions(scene, traj)
        counts = {k: int(v.size) for k, v in found.items()}
        human = found["robot_human"]
    else:
        counts = {k: int(v) for k, v in plant_counts.items()}
        human = np.asarray(human_contact_samples, int)
    return counts | who_moved(traj, human, dt, start)


# --- the paper's cost of the real walk --------------------------------------------------------


def period_end_positions(traj: Trajectory, ticks_per_decision: int) -> np.ndarray:
    """(L, 2) the visitor's position at the end of each decision period (the last one may
    be cut short by arrival or the time limit)."""
    n = len(traj.t)
    if n == 0:
        return np.zeros((0, 2))
    idx = np.arange(ticks_per_decision - 1, n, ticks_per_decision)
    if idx.size == 0 or idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return np.asarray(traj.visitor_xy, float)[idx]


def walk_cost(scene: Scene, config: TrialConfig, traj: Trajectory,
              ticks_per_decision: int) -> dict[str, float]:
    """The summary's ``guide_cost``: C_dist, C_time, C_aff and C_final (paper eq. 1-10) of the
    visitor's walk, one position per decision period (guide_sim.summary.guide_cost)."""
    t = GuideCost(scene, config).terms(period_end_positions(traj, ticks_per_decision))
    return {"distance": t.distance, "time": t.time, "affordance": t.affordance, "final": t.final}

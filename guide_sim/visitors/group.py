"""A group of visitors walking together: the group forces of Moussaid et al. 2010 (PLoS ONE
5(4):e10047) added to each member's own walk.

Each member walks where its own visitor model says (its own draw, its own perception: it may
stop at a board or misread a gesture the others read right); its velocity relaxes towards that
walking velocity over ``group.tau`` and three group forces act on it:

- gaze: a member that must turn its head by alpha beyond its vision field (half-angle
  ``group.vision_half_angle``) to see the group's centre is slowed, f_vis = -beta_1 alpha V;
- coherence: a member farther than (n - 1) / 2 m from the group's centre is pulled towards it
  with beta_2;
- repulsion: members closer than d0 push each other apart with beta_3 each.

Abreast at low density and a V as the room narrows emerge from these (Moussaid et al. 2010,
figure 4); nothing here knows the guide.
"""

from __future__ import annotations

import math

import numpy as np

from guide_sim.visitors.group_params import GroupParams


def group_forces(xy: np.ndarray, velocity: np.ndarray, params: GroupParams) -> np.ndarray:
    """(n, 2) [m/s^2] the group forces on each member at ``xy`` (n, 2) [m] walking at
    ``velocity`` (n, 2) [m/s] (Moussaid et al. 2010, equations 3-5). On plain floats: a
    group is at most five, and this runs every control period."""
    pts = np.asarray(xy, float).tolist()
    vel = np.asarray(velocity, float).tolist()
    return np.array(forces_on(pts, vel, params)).reshape(len(pts), 2)


def forces_on(pts: list[list[float]], vel: list[list[float]], params: GroupParams
              ) -> list[list[float]]:
    """:func:`group_forces` on lists of [x, y] (the per-tick caller's floats)."""
    n = len(pts)
    out = [[0.0, 0.0] for _ in range(n)]
    if n < 2:
        return out
    cx = sum(p[0] for p in pts) / n
    cy = sum(p[1] for p in pts) / n
    half = math.radians(params.vision_half_angle)
    b1, b2, b3, d0 = params.beta_gaze, params.beta_coherence, params.beta_repulsion, params.d0
    reach = (n - 1) / 2.0
    for i, ((x, y), (vx, vy)) in enumerate(zip(pts, vel, strict=True)):
        f = out[i]
        tx, ty = cx - x, cy - y
        dist = math.hypot(tx, ty)
        speed = math.hypot(vx, vy)
        if speed > 1e-6 and dist > 1e-9:
            cos = (vx * tx + vy * ty) / (speed * dist)
            alpha = max(0.0, math.acos(min(1.0, max(-1.0, cos))) - half)
            f[0] -= b1 * alpha * vx
            f[1] -= b1 * alpha * vy
        if dist > reach:
            f[0] += b2 * tx / dist
            f[1] += b2 * ty / dist
        for k, (ox, oy) in enumerate(pts):
            if k == i:
                continue
            ax, ay = x - ox, y - oy
            gap = math.hypot(ax, ay)
            if 1e-9 < gap < d0:
                f[0] += b3 * ax / gap
                f[1] += b3 * ay / gap
    return out


def member_velocity(v: list[float], wanted: tuple[float, float], force: list[float],
                    xy: list[float], robot: tuple[float, float], gap: float, dt: float,
                    params: GroupParams) -> list[float]:
    """One member's velocity ``v`` [m/s] after ``dt`` [s]: relaxed towards its ``wanted``
    walking velocity over tau, the group ``force`` added, at most ``max_speed``; then without
    its part towards the robot at ``robot`` if it would end the period closer than ``gap``
    [m] to the robot's centre (a visitor keeps its personal distance from the robot,
    docs/visitors.md: the group forces never push a member in). On floats: every member,
    every control period."""
    vx = v[0] + dt * ((wanted[0] - v[0]) / params.tau + force[0])
    vy = v[1] + dt * ((wanted[1] - v[1]) / params.tau + force[1])
    speed = math.hypot(vx, vy)
    if speed > params.max_speed:
        vx, vy = vx * params.max_speed / speed, vy * params.max_speed / speed
    ax, ay = xy[0] - robot[0], xy[1] - robot[1]
    dist = max(math.hypot(ax, ay), 1e-9)
    ux, uy = ax / dist, ay / dist
    towards = vx * ux + vy * uy
    if towards < 0.0 and math.hypot(ax + vx * dt, ay + vy * dt) < gap:
        vx, vy = vx - towards * ux, vy - towards * uy
    return [vx, vy]


def start_positions(start_xy: np.ndarray, heading: float, n: int, free, params: GroupParams,
                    robot_xy: np.ndarray, body_gap: float) -> np.ndarray | None:
    """(n, 2) [m] where a group of ``n`` starts: member 0 at ``start_xy``, the others abreast
    at d0 beside it (alternately left and right), then in rows behind, each place one where
    ``free(xy)`` holds, at least ``body_gap`` from every member placed and
    ``group.start_clearance`` from the robot's start; None when they do not fit within
    3 d0 rows."""
    start = np.asarray(start_xy, float)
    fwd = np.array([math.cos(heading), math.sin(heading)])
    left = np.array([-fwd[1], fwd[0]])
    d = params.d0
    candidates = []
    for row in range(4):
        for k in range(1, 2 * n + 1):
            side = (k + 1) // 2 * (1 if k % 2 else -1)
            candidates.append(start - row * d * fwd + side * d * left)
        if row:
            candidates.insert(len(candidates) - 2 * n, start - row * d * fwd)
    placed = [start]
    for c in candidates:
        if len(placed) == n:
            break
        if not free(c) or float(np.hypot(*(c - robot_xy))) < params.start_clearance:
            continue
        if min(float(np.hypot(*(c - p))) for p in placed) < body_gap:
            continue
        placed.append(c)
    return np.array(placed) if len(placed) == n else None

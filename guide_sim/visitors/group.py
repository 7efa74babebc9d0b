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
figure 4); nothing here knows the guide. The forces act between members who see each other
(the model keeps members in each other's view; it is written for open ground): the centre a
member turns to and walks towards is that of itself and the members it sees past the hall's
sight-blocking walls and obstacles (:func:`in_view_of_each_other`), and a member is pushed off
by those only. A member the others cannot see walks its own way: it does not walk into a
partition towards friends behind it (in open space every member sees every other and the
forces are the model's, bit for bit).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from guide_sim.visitors.group_params import GroupParams
from planner.layout import SEGMENT_SAMPLES, Layout, grid_index, segment_clear_xy

SIGHT_T = np.linspace(0.0, 1.0, SEGMENT_SAMPLES)
"""The points sampled along the segment between two members (planner.layout's count)."""


def group_forces(xy: np.ndarray, velocity: np.ndarray, params: GroupParams,
                 seen: np.ndarray | None = None) -> np.ndarray:
    """(n, 2) [m/s^2] the group forces on each member at ``xy`` (n, 2) [m] walking at
    ``velocity`` (n, 2) [m/s] (Moussaid et al. 2010, equations 3-5) among the members each
    sees (``seen`` (n, n) bool, :func:`in_view_of_each_other`; None: open ground, all)."""
    pts = np.ascontiguousarray(xy, float).reshape(-1, 2)
    out = np.zeros_like(pts)
    if seen is None:
        seen = np.ones((len(pts), len(pts)), np.bool_)
    _forces(pts, np.ascontiguousarray(velocity, float).reshape(-1, 2),
            np.ascontiguousarray(seen, np.bool_), *force_constants(params), out)
    return out


def in_view_of_each_other(xy: np.ndarray, layout: Layout) -> np.ndarray:
    """(n, n) bool: whether members at ``xy`` (n, 2) [m] see each other past ``layout``'s
    sight-blocking walls and obstacles (Layout.line_of_sight's test; each sees itself)."""
    pts = np.ascontiguousarray(xy, float).reshape(-1, 2)
    seen = np.ones((len(pts), len(pts)), np.bool_)
    ny, nx = layout.shape
    _in_view(pts, layout.sight_free, SIGHT_T, nx, ny, float(layout.cell),
             float(layout.size[0]), float(layout.size[1]), seen)
    return seen


@numba.njit(cache=True)
def _in_view(xy, sight, ts, nx, ny, cell, size_x, size_y, seen):  # pragma: no cover
    """:func:`in_view_of_each_other` into ``seen`` (n, n), compiled (every control period)."""
    n = xy.shape[0]
    for i in range(n):
        seen[i, i] = True
        for k in range(i + 1, n):
            clear = segment_clear_xy(xy[i, 0], xy[i, 1], xy[k, 0], xy[k, 1], ts, sight, nx, ny,
                                     cell, size_x, size_y)
            seen[i, k] = seen[k, i] = clear


def force_constants(params: GroupParams) -> tuple[float, float, float, float, float]:
    """(vision half-angle [rad], beta_1, beta_2, beta_3, d0) as the kernels take them."""
    return (math.radians(params.vision_half_angle), params.beta_gaze, params.beta_coherence,
            params.beta_repulsion, params.d0)


@numba.njit(cache=True)
def _forces(xy, vel, seen, half, b1, b2, b3, d0, out):  # pragma: no cover
    """:func:`group_forces` into ``out`` (n, 2), compiled (every control period): each
    member's centre, reach and pushes from the members it sees (``seen`` (n, n))."""
    n = xy.shape[0]
    for i in range(n):
        out[i, 0] = out[i, 1] = 0.0
    if n < 2:
        return
    for i in range(n):
        cx, cy, m = 0.0, 0.0, 0
        for k in range(n):
            if seen[i, k]:
                cx += xy[k, 0]
                cy += xy[k, 1]
                m += 1
        if m < 2:
            continue  # it sees nobody of its group: its own walk alone
        cx, cy = cx / m, cy / m
        reach = (m - 1) / 2.0
        x, y, vx, vy = xy[i, 0], xy[i, 1], vel[i, 0], vel[i, 1]
        tx, ty = cx - x, cy - y
        dist = math.hypot(tx, ty)
        speed = math.hypot(vx, vy)
        if speed > 1e-6 and dist > 1e-9:
            cos = (vx * tx + vy * ty) / (speed * dist)
            alpha = max(0.0, math.acos(min(1.0, max(-1.0, cos))) - half)
            out[i, 0] -= b1 * alpha * vx
            out[i, 1] -= b1 * alpha * vy
        if dist > reach:
            out[i, 0] += b2 * tx / dist
            out[i, 1] += b2 * ty / dist
        for k in range(n):
            if k == i or not seen[i, k]:
                continue
            ax, ay = x - xy[k, 0], y - xy[k, 1]
            gap = math.hypot(ax, ay)
            if 1e-9 < gap < d0:
                out[i, 0] += b3 * ax / gap
                out[i, 1] += b3 * ay / gap


def member_velocity(v: list[float], wanted: tuple[float, float], force: list[float],
                    xy: list[float], robot: tuple[float, float], gap: float, dt: float,
                    params: GroupParams) -> list[float]:
    """One member's velocity ``v`` [m/s] after ``dt`` [s]: relaxed towards its ``wanted``
    walking velocity over tau, the group ``force`` added, at most ``max_speed``; then without
    its part towards the robot at ``robot`` if it would end the period closer than ``gap``
    [m] to the robot's centre (a visitor keeps its personal distance from the robot,
    docs/visitors.md: the group forces never push a member in)."""
    vx, vy = _relaxed(v[0], v[1], wanted[0], wanted[1], force[0], force[1], dt, params.tau,
                      params.max_speed)
    return list(_keep_off(vx, vy, xy[0], xy[1], robot[0], robot[1], gap, dt))


@numba.njit(cache=True, inline="always")
def _relaxed(vx, vy, wx, wy, fx, fy, dt, tau, max_speed):  # pragma: no cover
    """The velocity (vx, vy) after ``dt``: relaxed towards (wx, wy) over ``tau``, the force
    (fx, fy) added, at most ``max_speed`` (:func:`member_velocity`'s first part)."""
    vx = vx + dt * ((wx - vx) / tau + fx)
    vy = vy + dt * ((wy - vy) / tau + fy)
    speed = math.hypot(vx, vy)
    if speed > max_speed:
        vx, vy = vx * max_speed / speed, vy * max_speed / speed
    return vx, vy


@numba.njit(cache=True, inline="always")
def _keep_off(vx, vy, x, y, ox, oy, gap, dt):  # pragma: no cover
    """The velocity (vx, vy) of a body at (x, y) without its part towards (ox, oy) if it
    would end ``dt`` closer than ``gap`` [m] to it (its sidestep kept)."""
    ax, ay = x - ox, y - oy
    dist = max(math.hypot(ax, ay), 1e-9)
    ux, uy = ax / dist, ay / dist
    towards = vx * ux + vy * uy
    if towards < 0.0 and math.hypot(ax + vx * dt, ay + vy * dt) < gap:
        vx, vy = vx - towards * ux, vy - towards * uy
    return vx, vy


@numba.njit(cache=True)
def walk_members(xy, vel, targets, ends, now, dt, factor, rx, ry, gap, body_gap, half, b1, b2,
                 b3, d0, tau, max_speed, free, nx, ny, cell, size_x, size_y, sight, ts, seen,
                 force):  # pragma: no cover
    """Every member of a group through one control period of ``dt`` [s] from ``now``, in
    place: each velocity ``vel`` (n, 2) relaxed towards the walk to its target ``targets``
    (n, 2) due at ``ends`` (n,) at ``factor`` of its speed, the group forces among the
    members each sees past the flat grid ``sight`` (cells that do not block sight, sampled at
    ``ts`` along each segment; ``seen`` (n, n) and ``force`` (n, 2): scratch), without its
    part towards another member it would end closer to than ``body_gap`` [m] (bodies do not
    walk into each other: the members' mocap bodies would shove member 0's) and
    :func:`member_velocity`'s limits with the robot at (rx, ry); then
    members 1.. (member 0 is the plant's body) moved, sliding along a wall they would walk
    into: a place off the free cells of the flat grid ``free`` (``ny`` x ``nx`` cells of
    ``cell`` [m]) or outside the hall (0, size_x) x (0, size_y) keeps that axis's coordinate
    and drops its velocity."""
    n = xy.shape[0]
    _in_view(xy, sight, ts, nx, ny, cell, size_x, size_y, seen)
    _forces(xy, vel, seen, half, b1, b2, b3, d0, force)
    for j in range(n):
        left = max(ends[j] - now, dt)
        wx = (targets[j, 0] - xy[j, 0]) / left * factor
        wy = (targets[j, 1] - xy[j, 1]) / left * factor
        vx, vy = _relaxed(vel[j, 0], vel[j, 1], wx, wy, force[j, 0], force[j, 1], dt, tau,
                          max_speed)
        for k in range(n):
            if k != j:
                vx, vy = _keep_off(vx, vy, xy[j, 0], xy[j, 1], xy[k, 0], xy[k, 1], body_gap, dt)
        vel[j, 0], vel[j, 1] = _keep_off(vx, vy, xy[j, 0], xy[j, 1], rx, ry, gap, dt)
    for j in range(1, n):
        x, y, vx, vy = xy[j, 0], xy[j, 1], vel[j, 0], vel[j, 1]
        x1, y1 = x + vx * dt, y + vy * dt
        if _free(x1, y1, free, nx, ny, cell, size_x, size_y):
            xy[j, 0], xy[j, 1] = x1, y1
        elif _free(x1, y, free, nx, ny, cell, size_x, size_y):
            xy[j, 0], vel[j, 1] = x1, 0.0
        elif _free(x, y1, free, nx, ny, cell, size_x, size_y):
            xy[j, 1], vel[j, 0] = y1, 0.0
        else:
            vel[j, 0] = vel[j, 1] = 0.0


@numba.njit(cache=True, inline="always")
def _free(x, y, free, nx, ny, cell, size_x, size_y):  # pragma: no cover
    """Whether (x, y) [m] is inside the hall and on a free cell of the flat grid ``free``
    (planner.layout.Layout.cell_index's cell)."""
    if not (0.0 < x < size_x and 0.0 < y < size_y):
        return False
    return free[grid_index(y / cell, ny) * nx + grid_index(x / cell, nx)]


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

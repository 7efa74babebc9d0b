"""The adaptive guide's simulations, compiled: planner/rollouts.py's steps with what the visitor
perceives of the robot and with the kind of visitor drawn per simulation.

Each simulation is a walker or a follower (``follower[b]``, with its gap and delay
``pairs[b]``, drawn from the belief at the root: POMCP's root sampling, Silver & Veness 2010).
The robot moves as in planner/rollouts.py. A walker's next cell is drawn from the prediction
model's mixture with the legibility gain xi * q, q the share of the behavior it perceives
(planner.visitor_model.perceived_quality: line of sight, field of view, earshot, the gesture's
readable share of the step). A follower's next cell is drawn from
planner.visitor_model.follower_probabilities, matching the robot's displacement one delay
earlier and keeping its gap; but once shown the way by a pointing it perceives (q > 0) it walks
as the walker does until a gesture it perceives calls it to follow again (beckoning), and with
the destination's view point in sight within ``goal_distance`` it walks there as the walker
does. Costs are the paper's C_final, as in
planner/rollouts.py.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from planner.layout import segment_clear_xy
from planner.rollouts import (
    action_at,
    cut_cost,
    mixture,
    robot_step,
    scratch,
    start_simulation,
    visitor_step,
)
from planner.visitor_model import delayed_lead, follower_probabilities, perceived_quality


@numba.njit(cache=True)
def simulate(paths, lengths, behavior_draws, uniforms, follower, pairs, lead_xy, shown, history,
             robot_xy, target_points, centers, clearance, lookahead, avoid, steps_to_go, V,
             reachable, E, adv, dirs, offsets, moving, blocked, next_cell, arc, radius, clear,
             speed, xi, destination_xy, arc_xy, arc_ok, arrived, scalars, gestures, shows,
             sense, sight_free, sight_room, ts, cost, trace, robot_trace, visitor_trace
             ):  # pragma: no cover
    """planner.rollouts.simulate with perception and the visitor's kind: ``follower`` (B,)
    marks the follower simulations, ``pairs`` (B, 2) their (gap [m], delay over the step in
    [0, 1]), ``lead_xy`` (2,) the robot's step before the root, ``shown`` whether the
    follower has been shown the way at the root;
    ``gestures`` (n_b,) whether each behavior gestures and speaks, ``shows`` (n_b,) whether
    it shows the way (pointing); ``sense`` = (cos of half the
    field of view, earshot [m], readable share of a gesture step, follower gap [m], gain,
    largest step [m], spread [m], distance [m] within which it walks to the destination);
    ``sight_free``, ``sight_room``, ``ts``: the layout's sight mask, its sight shortcut
    (Layout.sight_room) and segment samples."""
    t_step, spacing = scalars[9], scalars[10]
    w_t = scalars[13]
    cell, nx, ny = scalars[16], int(scalars[17]), int(scalars[18])
    size_x, size_y = scalars[19], scalars[20]
    cos_fov, earshot, readable = sense[0], sense[1], sense[2]
    gain, max_step, spread, goal_near = sense[4], sense[5], sense[6], sense[7]
    B, D = paths.shape[0], paths.shape[1]
    n_off = arc.shape[0]
    n_g = target_points.shape[0] - 1
    L = history.shape[0]
    hist = np.empty(L, np.int64)
    n_a = offsets.shape[0]
    probs, kind, pg, fan_w, first, first_done, f_iso = scratch(offsets, V, arc_ok, arc, radius,
                                                               scalars, 1)
    for b in range(B):
        rx, ry, c, active = start_simulation(hist, history, robot_xy)
        plx, ply = lead_xy[0], lead_xy[1]  # the robot's previous step
        on_its_way = shown  # a follower shown the way walks it
        for i in range(D):
            a = action_at(paths, lengths, behavior_draws, b, i, n_off)
            beh = a // n_off
            cur = hist[L - 1]
            ox, oy = rx, ry
            rx, ry = robot_step(cur, a, beh, rx, ry, arc_ok, arc_xy, speed)
            vx, vy = centers[cur, 0], centers[cur, 1]
            prev = hist[L - 2]
            q = -1.0  # computed when needed (a line-of-sight test)
            walks = True  # as the paper's walker
            if follower[b]:
                if gestures[beh]:
                    q = perceived_quality(vx, vy, vx - centers[prev, 0], vy - centers[prev, 1],
                                          rx, ry, True, cos_fov, earshot, readable, sight_free,
                                          sight_room[cur], ts, nx, ny, cell, size_x, size_y)
                    if q > 0.0:  # pointing shows the way; another gesture calls it to follow
                        on_its_way = shows[beh]
                if not on_its_way and not (
                        math.hypot(vx - destination_xy[0], vy - destination_xy[1]) <= goal_near
                        and segment_clear_xy(vx, vy, destination_xy[0], destination_xy[1], ts,
                                             sight_free, nx, ny, cell, size_x, size_y)):
                    lx, ly = delayed_lead(pairs[b, 1], plx, ply, rx - ox, ry - oy)
                    follower_probabilities(cur, centers, offsets, blocked, ox, oy, lx, ly,
                                           pairs[b, 0], gain, max_step, spread, probs)
                    walks = False
            if walks and (i > 0 or not first_done[0, a]) and q < 0.0:
                q = perceived_quality(vx, vy, vx - centers[prev, 0], vy - centers[prev, 1], rx,
                                      ry, gestures[beh], cos_fov, earshot, readable, sight_free,
                                      sight_room[cur], ts, nx, ny, cell, size_x, size_y)
            if walks and (i > 0 or not first_done[0, a]):
                mixture(cur, hist[0], prev, rx, ry, xi[beh] * q, radius[beh], f_iso[beh],
                        centers, V, reachable, E, adv, dirs, offsets, moving, blocked, arc,
                        destination_xy, scalars, kind, pg, fan_w, probs)
                if i == 0:  # every walker's first step starts from the same state
                    first_done[0, a] = True
                    for k in range(n_a):
                        first[0, a, k] = probs[k]
            elif walks:
                for k in range(n_a):
                    probs[k] = first[0, a, k]
            plx, ply = rx - ox, ry - oy
            c, active = visitor_step(c, b, i, cur, probs, uniforms, next_cell, centers,
                                     target_points, avoid, scalars, hist, rx, ry, trace,
                                     robot_trace, visitor_trace, arrived)
            if not active:
                break  # arrived
        if active:  # cut before arrival
            c = cut_cost(c, steps_to_go[hist[L - 1]], spacing, D, n_g, w_t, t_step)
        cost[b] = c

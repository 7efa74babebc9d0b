"""The adaptive guide's simulations of a whole group, compiled: planner/adaptive_rollouts.py's
steps for every member at once, about one robot.

Each simulation moves the robot as in planner/rollouts.py, its spots about the cell of one
member (``anchor``: the member with the most steps to go, planner/group.py), and then moves
every member that has not arrived: each from its own history, with its own draw and its own
perception of the behavior (the share q it sees from where it stands and walks:
planner.visitor_model.perceived_quality), so a member that cannot see a gesture gains nothing
from it. The members are of one kind (a simulation's ``follower``, drawn from the belief:
the members of a group are visitors of the same kind; so are its follower's gap and delay,
``pairs[b]``). Each member carries its own "shown the way" (a pointing it perceives sends it on
the walker's way until a gesture it perceives calls it to follow again), starting from the
planner's ``shown`` at the root. Each member's cost is the paper's
C_final of its own steps against its own target path (its ambiguity: its steps in avoid areas;
its time: the steps it still needs when the simulation is cut) plus its discomfort
(planner.rollouts.discomfort_cost: each step it ends with the robot in its personal zone), and
the simulation's cost is the members' mean: a member left behind or crowded costs the robot as
much as the guided one.

Every member is simulated to the search's depth if ``member_steps`` is 0
(planner.group.GroupModelParams); with k > 0 the member the robot's spots are about
(``anchor``) is, and every other member for its first k steps only: from then on it walks on
with the anchor, at its offset from it after those steps (the group keeps together), charged
its own step costs and discomfort there (its own target path; the avoid cell and the robot's
nearness where it then is) and arriving when the anchor does or where its place is the
destination; cut before that, it is charged the steps it still needs from that place (from
the anchor's where the offset puts it into a wall or an obstacle). The anchor is moved first
in every step, so the others walk on with where it is then.
"""

from __future__ import annotations

import math

import numba
import numpy as np

from planner.layout import _SEGMENT_T, grid_index, segment_clear_xy
from planner.rollouts import (
    _draw,
    action_at,
    cut_cost,
    discomfort_cost,
    mixture,
    robot_step,
    scratch,
    step_cost,
)
from planner.visitor_model import delayed_lead, follower_probabilities, perceived_quality


@numba.njit(cache=True)
def simulate_group(paths, lengths, behavior_draws, uniforms, follower, pairs, lead_xy, shown,
                   histories, anchor, member_steps, robot_xy, targets, n_goals, centers,
                   clearance, lookahead, avoid, steps_to_go, V, reachable, E, adv, dirs,
                   offsets, moving, blocked, next_cell, arc, radius, clear, speed, xi,
                   destination_xy, arc_xy, arc_ok, arrived, scalars, gestures, shows, sense,
                   sight_free, sight_room, ts, cost, trace, robot_trace, visitor_trace
                   ):  # pragma: no cover
    """planner.adaptive_rollouts.simulate for M members (its arguments up to ``shown``, then
    the group's): ``histories`` (M, l + 1) their cells,
    ``uniforms`` (B, M, D) one draw per member and step, ``targets`` (M, n, 2) each member's
    target path, its first ``n_goals[j] + 1`` points used; the robot's spots about member
    ``anchor``, whose positions the trace holds; every other member simulated for
    ``member_steps`` steps at most (0: to the depth), then walking on with the anchor."""
    t_step, spacing = scalars[9], scalars[10]
    w_d, k_d, w_t, w_aff, C_0 = scalars[11], scalars[12], scalars[13], scalars[14], scalars[15]
    w_disc, zone = scalars[22], scalars[23]
    cell, nx, ny = scalars[16], int(scalars[17]), int(scalars[18])
    size_x, size_y = scalars[19], scalars[20]
    cos_fov, earshot, readable = sense[0], sense[1], sense[2]
    gain, max_step, spread, goal_near = sense[4], sense[5], sense[6], sense[7]
    B, D = paths.shape[0], paths.shape[1]
    M, L = histories.shape[0], histories.shape[1]
    n_off = arc.shape[0]
    hist = np.empty((M, L), np.int64)
    member_cost = np.empty(M)
    walking = np.empty(M, np.bool_)
    on_its_way = np.empty(M, np.bool_)
    with_group = np.empty(M, np.bool_)  # its prediction ended: it walks on with the anchor
    off = np.zeros((M, 2))  # its offset from the anchor then [m]
    at = np.empty(M, np.int64)  # the cell it walks on with the group
    order = np.empty(M, np.int64)  # the anchor first: the others may walk on with it
    order[0] = anchor
    for j in range(M):
        if j != anchor:
            order[j + 1 if j < anchor else j] = j
    n_a = offsets.shape[0]
    probs, kind, pg, fan_w, first, first_done, f_iso = scratch(offsets, V, arc_ok, arc, radius,
                                                               scalars, M)
    for b in range(B):
        for j in range(M):
            for k in range(L):
                hist[j, k] = histories[j, k]
            member_cost[j] = 0.0
            walking[j] = True
            on_its_way[j] = shown
            with_group[j] = False
        rx, ry = robot_xy[0], robot_xy[1]
        plx, ply = lead_xy[0], lead_xy[1]  # the robot's previous step
        left = M
        for i in range(D):
            a = action_at(paths, lengths, behavior_draws, b, i, n_off)
            beh = a // n_off
            ox, oy = rx, ry
            rx, ry = robot_step(hist[anchor, L - 1], a, beh, rx, ry, arc_ok, arc_xy, speed)
            lx, ly = 0.0, 0.0
            if follower[b]:  # what a delayed follower matches this step
                lx, ly = delayed_lead(pairs[b, 1], plx, ply, rx - ox, ry - oy)
            plx, ply = rx - ox, ry - oy
            if trace:
                robot_trace[b, i, 0], robot_trace[b, i, 1] = rx, ry
            anchor_before = hist[anchor, L - 1]  # where the anchor ended the last step
            for o in range(M):
                j = order[o]
                if not walking[j]:
                    continue
                if 0 < member_steps <= i and j != anchor:  # its prediction has ended
                    here = centers[hist[anchor, L - 1]]
                    if not with_group[j]:  # from now on its offset from the anchor holds
                        with_group[j] = True
                        off[j, 0] = centers[hist[j, L - 1], 0] - centers[anchor_before, 0]
                        off[j, 1] = centers[hist[j, L - 1], 1] - centers[anchor_before, 1]
                    qx, qy = here[0] + off[j, 0], here[1] + off[j, 1]
                    at[j] = grid_index(qy / cell, ny) * nx + grid_index(qx / cell, nx)
                    member_cost[j] = step_cost(member_cost[j], i, qx, qy,
                                               targets[j, :n_goals[j] + 1], avoid[at[j]], w_d,
                                               k_d, w_t, w_aff, C_0, t_step)
                    member_cost[j] = discomfort_cost(member_cost[j], qx, qy, rx, ry, zone,
                                                     w_disc, t_step)
                    if arrived[at[j]] or not walking[anchor]:  # the group arrives together
                        walking[j] = False
                        left -= 1
                    continue
                cur = hist[j, L - 1]
                vx, vy = centers[cur, 0], centers[cur, 1]
                prev = hist[j, L - 2]
                q = -1.0
                walks = True
                if follower[b]:
                    if gestures[beh]:
                        q = perceived_quality(vx, vy, vx - centers[prev, 0],
                                              vy - centers[prev, 1], rx, ry, True, cos_fov,
                                              earshot, readable, sight_free,
                                              sight_room[cur], ts, nx, ny, cell, size_x,
                                              size_y)
                        if q > 0.0:  # pointing shows the way; another gesture: follow
                            on_its_way[j] = shows[beh]
                    if not on_its_way[j] and not (
                            math.hypot(vx - destination_xy[0], vy - destination_xy[1])
                            <= goal_near
                            and segment_clear_xy(vx, vy, destination_xy[0], destination_xy[1],
                                                 ts, sight_free, nx, ny, cell, size_x,
                                                 size_y)):
                        follower_probabilities(cur, centers, offsets, blocked, ox, oy, lx,
                                               ly, pairs[b, 0], gain, max_step, spread, probs)
                        walks = False
                if walks and (i > 0 or not first_done[j, a]):
                    if q < 0.0:
                        q = perceived_quality(vx, vy, vx - centers[prev, 0],
                                              vy - centers[prev, 1], rx, ry, gestures[beh],
                                              cos_fov, earshot, readable, sight_free,
                                              sight_room[cur], ts, nx, ny, cell, size_x,
                                              size_y)
                    mixture(cur, hist[j, 0], prev, rx, ry, xi[beh] * q, radius[beh],
                            f_iso[beh], centers, V, reachable, E, adv, dirs, offsets, moving,
                            blocked, arc, destination_xy, scalars, kind, pg, fan_w, probs)
                    if i == 0:
                        first_done[j, a] = True
                        for k in range(n_a):
                            first[j, a, k] = probs[k]
                elif walks:
                    for k in range(n_a):
                        probs[k] = first[j, a, k]
                nxt = next_cell[cur, _draw(probs, uniforms[b, j, i])]
                qx, qy = centers[nxt, 0], centers[nxt, 1]
                member_cost[j] = step_cost(member_cost[j], i, qx, qy,
                                           targets[j, :n_goals[j] + 1], avoid[nxt], w_d, k_d,
                                           w_t, w_aff, C_0, t_step)
                member_cost[j] = discomfort_cost(member_cost[j], qx, qy, rx, ry, zone, w_disc,
                                                 t_step)
                for k in range(L - 1):
                    hist[j, k] = hist[j, k + 1]
                hist[j, L - 1] = nxt
                if trace and j == anchor:
                    visitor_trace[b, i, 0], visitor_trace[b, i, 1] = qx, qy
                if arrived[nxt]:
                    walking[j] = False
                    left -= 1
            if left == 0:
                break
        total = 0.0
        for j in range(M):
            if walking[j]:
                last = hist[j, L - 1]
                if with_group[j]:  # its place with the group, or the anchor's where that is
                    # no walkable cell (an offset into a wall or an obstacle)
                    last = at[j] if math.isfinite(steps_to_go[at[j]]) else hist[anchor, L - 1]
                member_cost[j] = cut_cost(member_cost[j], steps_to_go[last], spacing, D,
                                          n_goals[j], w_t, t_step)
            total += member_cost[j]
        cost[b] = total / M


def warm_up(planner) -> None:
    """Compile (or load from numba's cache) :func:`simulate_group` for ``planner`` (an
    AdaptivePlanner after its own warm-up): two members at the destination, one step."""
    dest = planner.layout.destination_xy
    cell = int(planner.predictor.snap(planner.layout.to_cell(dest)))
    L = planner.predictor.params.history + 1
    one = np.zeros((1, 1), np.int64)
    simulate_group(one, np.ones(1, np.int64), one, np.zeros((1, 2, 1)), np.zeros(1, np.bool_),
                   np.ascontiguousarray(planner.pair_shares[:1]), np.zeros(2), False,
                   np.full((2, L), cell, np.int64), 0, 1, np.asarray(dest, float),
                   np.repeat(np.asarray(dest, float)[None, None], 2, axis=0),
                   np.zeros(2, np.int64), *planner.rollout_model.arrays(), planner.gestures,
                   planner.shows, planner.sense, planner.sight_free,
                   planner.layout.sight_room, _SEGMENT_T, np.zeros(1),
                   False, np.full((1, 1, 2), np.nan), np.full((1, 1, 2), np.nan))

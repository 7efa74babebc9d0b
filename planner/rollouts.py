"""The guide's simulations, compiled: the search model's rollouts as one numba kernel.

Each simulation walks the same steps as the numpy reference (planner/prediction.py for the
visitor, planner/mcts_guide.py for the robot and planner/cost.py for the cost): the robot moves
towards its action's arc position at the behavior's speed; the visitor's next cell is drawn from
the prediction model's mixture sum_g p(g) pi_g(a | s) under that behavior and robot position;
the step's share of C_final is added; until arrival or the depth limit, where the target-path
steps still to go are charged as time cost. Random numbers are drawn by numpy beforehand
(rollout behaviors and one uniform per step), so a seed fixes the result, and the per-step
distribution is the reference's (tests/test_rollouts.py checks both).

Why compiled: at the batch sizes of the search (32 leaves), numpy spends its time in call
overhead, not arithmetic; the kernel also skips the exponentials of moves outside the
modality-impact fan by precomputing exp(beta_a * A) per cell.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np


@dataclass(frozen=True)
class RolloutModel:
    """Everything a simulation reads, as flat arrays (built once per planner and layout).

    Attributes (cells are flat grid indices, n_a actions, G goals, n_b behaviors):
        centers: (n_cells, 2) cell centres [m].
        clearance: (n_cells,) distance to obstacles [m].
        lookahead: (n_cells,) the cell further along the target path (the arcs' axis).
        avoid: (n_cells,) inside an avoid area.
        steps_to_go: (n_cells,) target-path length still to walk [m].
        V: (G, n_cells) goal values, finite.
        reachable: (G, n_cells).
        E: (n_cells, G, n_a) exp(beta_a * advantage) (0 where undefined).
        adv: (n_cells, G, n_a) advantages Q~ - V.
        dirs: (n_a, 2) unit move directions; offsets: (n_a, 2) moves [m]; moving: (n_a,).
        blocked: (n_cells, n_a); next_cell: (n_cells, n_a).
        arc: (n_off,) arc offsets [rad]; radius, clear, speed, xi: (n_b,) per behavior.
        arc_xy, arc_ok, arrived: :func:`spot_table` of the above.
        scalars: see :func:`pack_scalars`.
    """

    centers: np.ndarray
    clearance: np.ndarray
    lookahead: np.ndarray
    avoid: np.ndarray
    steps_to_go: np.ndarray
    V: np.ndarray
    reachable: np.ndarray
    E: np.ndarray
    adv: np.ndarray
    dirs: np.ndarray
    offsets: np.ndarray
    moving: np.ndarray
    blocked: np.ndarray
    next_cell: np.ndarray
    arc: np.ndarray
    radius: np.ndarray
    clear: np.ndarray
    speed: np.ndarray
    xi: np.ndarray
    destination_xy: np.ndarray
    arc_xy: np.ndarray
    arc_ok: np.ndarray
    arrived: np.ndarray
    scalars: np.ndarray

    def arrays(self) -> tuple[np.ndarray, ...]:
        return (self.centers, self.clearance, self.lookahead, self.avoid, self.steps_to_go,
                self.V, self.reachable, self.E, self.adv, self.dirs, self.offsets, self.moving,
                self.blocked, self.next_cell, self.arc, self.radius, self.clear, self.speed,
                self.xi, self.destination_xy, self.arc_xy, self.arc_ok, self.arrived,
                self.scalars)


SCALARS = ("beta_g", "beta_a", "cos_half_fan", "keep_away", "d_social", "k_n", "lambda_",
           "destination", "arrival_radius", "t_step", "spacing", "w_d", "k_d", "w_t", "w_aff",
           "C_0", "cell", "nx", "ny", "size_x", "size_y", "keep_free", "w_disc", "personal_zone")
"""The order of RolloutModel.scalars."""


def pack_scalars(**values: float) -> np.ndarray:
    """The scalars in the kernel's order; every name in SCALARS is required."""
    missing = set(SCALARS) - set(values)
    if missing:
        raise ValueError(f"missing rollout scalars: {sorted(missing)}")
    return np.array([float(values[k]) for k in SCALARS])


@numba.njit(cache=True, fastmath=False, inline="always")
def _legibility(vx, vy, hx, hy, rx, ry, xi, radius, arc, dest_x, dest_y, d_social, k_n,
                lam, f_iso):  # pragma: no cover
    """kappa = max(xi (1 + share), 1) of planner.prediction.HumanMotionPredictor.legibility;
    ``f_iso`` is :func:`isotropic_sum` of ``radius``."""
    if xi <= 0.0:
        return 1.0
    dx, dy = rx - vx, ry - vy
    d = math.sqrt(dx * dx + dy * dy)
    f_i = math.exp((d_social - d) / k_n)
    hn = math.sqrt(hx * hx + hy * hy)
    if lam == 1.0:
        f_sum = f_iso
    else:
        cos_phi = (hx * dx + hy * dy) / max(hn * d, 1e-12) if hn > 1e-9 and d > 1e-9 else 1.0
        f_i *= lam + (1.0 - lam) * (1.0 + cos_phi) / 2.0
        axis = math.atan2(dest_y - vy, dest_x - vx)
        f_sum = 0.0
        for k in range(arc.shape[0]):
            ax = radius * math.cos(axis + arc[k])
            ay = radius * math.sin(axis + arc[k])
            da = math.sqrt(ax * ax + ay * ay)
            mag = math.exp((d_social - da) / k_n)
            c = (hx * ax + hy * ay) / max(hn * da, 1e-12) if hn > 1e-9 and da > 1e-9 else 1.0
            f_sum += mag * (lam + (1.0 - lam) * (1.0 + c) / 2.0)
    share = min(f_i / max(f_sum, 1e-300), 1.0)
    return max(xi * (1.0 + share), 1.0)


@numba.njit(cache=True, inline="always")
def isotropic_sum(arc, radius, scalars):  # pragma: no cover
    """The social forces' sum over the arc when they are isotropic (lambda = 1): every arc
    position is ``radius`` away. A behavior's constant, computed once per call."""
    return arc.shape[0] * math.exp((scalars[4] - radius) / scalars[5])


@numba.njit(cache=True, inline="always")
def mixture(cur, past, prev, rx, ry, xi, radius, f_iso, centers, V, reachable, E, adv, dirs,
            offsets, moving, blocked, arc, destination_xy, scalars, kind, pg, fan_w, out
            ):  # pragma: no cover
    """Next-action probabilities ``out`` (n_a,) of a visitor in ``cur`` (``past`` l steps ago,
    ``prev`` one step ago) with the robot at (rx, ry) behaving with (xi, radius; ``f_iso`` its
    :func:`isotropic_sum`); ``kind`` is
    (n_a,) int scratch. Returns kappa."""
    beta_g, beta_a, cos_half, keep = scalars[0], scalars[1], scalars[2], scalars[3]
    d_social, k_n, lam, dest = scalars[4], scalars[5], scalars[6], int(scalars[7])
    G, n_a = V.shape[0], offsets.shape[0]
    vx, vy = centers[cur, 0], centers[cur, 1]
    kappa = _legibility(vx, vy, vx - centers[prev, 0], vy - centers[prev, 1], rx, ry, xi,
                        radius, arc, destination_xy[0], destination_xy[1], d_social, k_n, lam,
                        f_iso)
    log_kappa = math.log(kappa)
    # Each move once: 0 plain, 1 inside the modality-impact fan, 2 ending within the personal
    # distance of the robot (probability 0).
    tx, ty = rx - vx, ry - vy
    tn = max(math.sqrt(tx * tx + ty * ty), 1e-12)
    tx, ty = tx / tn, ty / tn
    ex, ey = vx - rx, vy - ry
    base = ex * ex + ey * ey
    keep2 = keep * keep
    for a in range(n_a):
        kind[a] = 0
        if moving[a] and not blocked[cur, a]:
            ox, oy = offsets[a, 0], offsets[a, 1]
            if base + 2.0 * (ex * ox + ey * oy) + ox * ox + oy * oy < keep2:
                kind[a] = 2
            elif dirs[a, 0] * tx + dirs[a, 1] * ty >= cos_half:
                kind[a] = 1
        out[a] = 0.0
    # Goal prediction (eq. 5): p(g) ∝ exp(beta_g [V_g(s_l) - V_g(s_0)]), times kappa for the
    # destination.
    top = -math.inf
    for g in range(G):
        if reachable[g, cur]:
            lg = beta_g * (V[g, cur] - V[g, past]) + (log_kappa if g == dest else 0.0)
            top = max(top, lg)
    pg_sum = 0.0
    for g in range(G):
        pg[g] = 0.0
        if reachable[g, cur]:
            pg[g] = math.exp(beta_g * (V[g, cur] - V[g, past])
                             + (log_kappa if g == dest else 0.0) - top)
            pg_sum += pg[g]
    # Position prediction (eq. 6-7): exp(beta_a A) outside the fan, kappa exp(beta_a A / kappa)
    # inside it. Each move's weight w (0 within the personal distance) is kept in ``fan_w``
    # and added to the normaliser in the moves' order, then every move's share in one
    # branchless pass: the same sums and products as adding the allowed moves alone (a zero
    # weight adds +0.0 to a sum that is >= 0, and scale * 0 is +0 where scale is finite; a
    # normaliser of 0, where scale is not, takes the allowed moves alone).
    for g in range(G):
        if pg[g] == 0.0:
            continue
        zg = 0.0
        for a in range(n_a):
            k = kind[a]
            w = 0.0
            if k == 0:
                w = E[cur, g, a]
            elif k == 1:
                w = kappa * math.exp(beta_a * adv[cur, g, a] / kappa) \
                    if E[cur, g, a] > 0.0 else 0.0
            fan_w[a] = w
            zg += w
        scale = pg[g] / pg_sum / zg
        if zg > 0.0:
            for a in range(n_a):
                out[a] += scale * fan_w[a]
        else:
            for a in range(n_a):
                if kind[a] != 2:
                    out[a] += scale * fan_w[a]
    return kappa


@numba.njit(cache=True, inline="always")
def _draw(p, u):  # pragma: no cover
    """Inverse-CDF draw of one index from probabilities ``p`` with the uniform ``u`` in [0, 1)
    (planner.prediction.categorical's rule)."""
    n = p.shape[0]
    total = 0.0
    for a in range(n):
        total += p[a]
    target = u * total
    acc = 0.0
    for a in range(n):
        acc += p[a]
        if not acc < target:
            return a
    return n - 1


@numba.njit(cache=True, inline="always")
def step_cost(c, i, qx, qy, target_points, avoided, w_d, k_d, w_t, w_aff, C_0, t_step
              ):  # pragma: no cover
    """``c`` plus the paper's C_final terms of the visitor's step ``i`` to (qx, qy): its
    distance from the target human path's point one step on (over k_d), the time charged past
    the path's end, and the avoid-area cost if ``avoided`` (eq. 1-4); the adds in this order
    (both simulations share it, bit for bit)."""
    n_g = target_points.shape[0] - 1
    tp = min(i + 1, n_g)
    c += w_d * math.hypot(qx - target_points[tp, 0], qy - target_points[tp, 1]) / k_d
    if i + 1 > n_g:
        c += w_t * t_step
    if avoided:
        c += w_aff * C_0
    return c


@numba.njit(cache=True, inline="always")
def discomfort_cost(c, qx, qy, rx, ry, zone, w_disc, t_step):  # pragma: no cover
    """``c`` plus the discomfort of a visitor at (qx, qy) with the robot at (rx, ry) at the end
    of a step: ``w_disc * t_step`` (the step's time) if the robot is within ``zone`` of it
    (planner.cost.CostParams.w_disc, personal_zone)."""
    if w_disc > 0.0 and math.hypot(qx - rx, qy - ry) < zone:
        c += w_disc * t_step
    return c


@numba.njit(cache=True, inline="always")
def cut_cost(c, steps_to_go, spacing, D, n_g, w_t, t_step):  # pragma: no cover
    """``c`` plus the time of a simulation cut at depth ``D`` before arrival: the steps still to
    go (``steps_to_go`` [m] along the path at ``spacing`` [m] a step) beyond the path's
    ``n_g`` steps, charged as those past its end are."""
    steps = math.ceil(steps_to_go / spacing)
    extra = max(D + steps - n_g, 0) - max(D - n_g, 0)
    return c + w_t * t_step * extra


@numba.njit(cache=True, inline="always")
def start_simulation(hist, history, robot_xy):  # pragma: no cover
    """A simulation at the root: ``hist`` the visitor's history there, and (robot x, y, cost
    so far, whether the visitor walks on)."""
    for k in range(hist.shape[0]):
        hist[k] = history[k]
    return robot_xy[0], robot_xy[1], 0.0, True


@numba.njit(cache=True, inline="always")
def visitor_step(c, b, i, cur, probs, uniforms, next_cell, centers, target_points, avoid,
                 scalars, hist, rx, ry, trace, robot_trace, visitor_trace,
                 arrived):  # pragma: no cover
    """Simulation ``b``'s visitor at ``cur`` steps to the cell drawn from ``probs`` (its
    uniform ``uniforms[b, i]``): the step's cost added to ``c``, ``hist`` shifted on, both
    positions kept with ``trace``. Returns the cost and whether the visitor walks on (it has
    not arrived)."""
    t_step = scalars[9]
    w_d, k_d, w_t, w_aff, C_0 = scalars[11], scalars[12], scalars[13], scalars[14], scalars[15]
    nxt = next_cell[cur, _draw(probs, uniforms[b, i])]
    qx, qy = centers[nxt, 0], centers[nxt, 1]
    c = step_cost(c, i, qx, qy, target_points, avoid[nxt], w_d, k_d, w_t, w_aff, C_0, t_step)
    L = hist.shape[0]
    for k in range(L - 1):
        hist[k] = hist[k + 1]
    hist[L - 1] = nxt
    if trace:
        robot_trace[b, i, 0], robot_trace[b, i, 1] = rx, ry
        visitor_trace[b, i, 0], visitor_trace[b, i, 1] = qx, qy
    return c, not arrived[nxt]


@numba.njit(cache=True)
def spot_table(centers, clearance, lookahead, arc, radius, clear, destination_xy, scalars
               ):  # pragma: no cover
    """Per cell and action (behavior * n_off + offset), the arc position (n_cells, n_act, 2)
    the robot moves towards and whether it is usable (n_cells, n_act): inside the hall, clear
    enough for the behavior and not too close to the destination's view point; and per cell
    whether a visitor there has arrived (n_cells,). They depend on the layout only, so the
    simulations read them instead of recomputing them every step."""
    arrival, cell, nx, ny = scalars[8], scalars[16], int(scalars[17]), int(scalars[18])
    size_x, size_y, keep_free = scalars[19], scalars[20], scalars[21]
    n_cells, n_off, n_b = centers.shape[0], arc.shape[0], radius.shape[0]
    arc_xy = np.zeros((n_cells, n_b * n_off, 2))
    arc_ok = np.zeros((n_cells, n_b * n_off), np.bool_)
    arrived = np.zeros(n_cells, np.bool_)
    for cur in range(n_cells):
        vx, vy = centers[cur, 0], centers[cur, 1]
        arrived[cur] = math.hypot(vx - destination_xy[0], vy - destination_xy[1]) <= arrival
        la = lookahead[cur]
        ax, ay = centers[la, 0], centers[la, 1]
        if math.hypot(ax - vx, ay - vy) < 1e-6:
            ax, ay = destination_xy[0], destination_xy[1]
            if math.hypot(ax - vx, ay - vy) < 1e-6:
                ax, ay = vx + 1.0, vy
        for beh in range(n_b):
            for j in range(n_off):
                ang = math.atan2(ay - vy, ax - vx) + arc[j]
                px = vx + radius[beh] * math.cos(ang)
                py = vy + radius[beh] * math.sin(ang)
                ok = 0.0 < px < size_x and 0.0 < py < size_y
                if ok:
                    ix = min(max(int(px / cell), 0), nx - 1)
                    iy = min(max(int(py / cell), 0), ny - 1)
                    ok = clearance[iy * nx + ix] > clear[beh] and math.hypot(
                        px - destination_xy[0], py - destination_xy[1]) >= keep_free
                a = beh * n_off + j
                arc_xy[cur, a, 0], arc_xy[cur, a, 1] = px, py
                arc_ok[cur, a] = ok
    return arc_xy, arc_ok, arrived


@numba.njit(cache=True, inline="always")
def scratch(offsets, V, arc_ok, arc, radius, scalars, M):  # pragma: no cover
    """The working arrays every simulation kernel sets up once per call, for ``M`` visitors:
    a step's move probabilities, :func:`mixture`'s scratch (``kind``, ``pg``, ``fan_w``),
    each visitor's first-step probabilities per action (every simulation's first step starts
    from the same state: computed once) and whether they are computed, and each behavior's
    :func:`isotropic_sum`."""
    n_a, n_act = offsets.shape[0], arc_ok.shape[1]
    probs = np.empty(n_a)
    kind = np.empty(n_a, np.int64)
    pg = np.empty(V.shape[0])
    fan_w = np.empty(n_a)
    first = np.empty((M, n_act, n_a))
    first_done = np.zeros((M, n_act), np.bool_)
    f_iso = np.empty(radius.shape[0])
    for beh in range(radius.shape[0]):
        f_iso[beh] = isotropic_sum(arc, radius[beh], scalars)
    return probs, kind, pg, fan_w, first, first_done, f_iso


@numba.njit(cache=True, inline="always")
def action_at(paths, lengths, behavior_draws, b, i, n_off):  # pragma: no cover
    """Simulation ``b``'s action at step ``i``: its path's, then the drawn rollout behavior at
    the centre of its arc."""
    return paths[b, i] if i < lengths[b] else behavior_draws[b, i] * n_off + n_off // 2


@numba.njit(cache=True, inline="always")
def robot_step(cur, a, beh, rx, ry, arc_ok, arc_xy, speed):  # pragma: no cover
    """The robot at (rx, ry) one step on: towards action ``a``'s arc position about the cell
    ``cur`` (staying if it is not usable) at behavior ``beh``'s speed."""
    if arc_ok[cur, a]:
        px, py = arc_xy[cur, a, 0], arc_xy[cur, a, 1]
    else:
        px, py = rx, ry
    dx, dy = px - rx, py - ry
    dn = math.sqrt(dx * dx + dy * dy)
    s = min(1.0, speed[beh] / max(dn, 1e-12))
    return rx + dx * s, ry + dy * s


@numba.njit(cache=True)
def simulate(paths, lengths, behavior_draws, uniforms, history, robot_xy, target_points,
             centers, clearance, lookahead, avoid, steps_to_go, V, reachable, E, adv, dirs,
             offsets, moving, blocked, next_cell, arc, radius, clear, speed, xi,
             destination_xy, arc_xy, arc_ok, arrived, scalars, cost, trace, robot_trace,
             visitor_trace):  # pragma: no cover
    """Run one simulation per row of ``paths`` (-1 padded action sequences): their actions,
    then the drawn rollout behaviors at the centre of their arcs; fill ``cost`` (B,) and, with
    ``trace``, the robot and visitor positions (B, max_depth, 2) per step (NaN after arrival).
    """
    t_step, spacing = scalars[9], scalars[10]
    w_t = scalars[13]
    B, D = paths.shape[0], paths.shape[1]
    n_off, n_a = arc.shape[0], offsets.shape[0]
    n_g = target_points.shape[0] - 1
    L = history.shape[0]
    hist = np.empty(L, np.int64)
    probs, kind, pg, fan_w, first, first_done, f_iso = scratch(offsets, V, arc_ok, arc, radius,
                                                               scalars, 1)
    for b in range(B):
        rx, ry, c, active = start_simulation(hist, history, robot_xy)
        for i in range(D):
            a = action_at(paths, lengths, behavior_draws, b, i, n_off)
            beh = a // n_off
            cur = hist[L - 1]
            rx, ry = robot_step(cur, a, beh, rx, ry, arc_ok, arc_xy, speed)
            if i > 0 or not first_done[0, a]:
                mixture(cur, hist[0], hist[L - 2], rx, ry, xi[beh], radius[beh], f_iso[beh],
                        centers, V, reachable, E, adv, dirs, offsets, moving, blocked, arc,
                        destination_xy, scalars, kind, pg, fan_w, probs)
                if i == 0:  # every simulation's first step starts from the same state
                    first_done[0, a] = True
                    for k in range(n_a):
                        first[0, a, k] = probs[k]
            else:
                for k in range(n_a):
                    probs[k] = first[0, a, k]
            c, active = visitor_step(c, b, i, cur, probs, uniforms, next_cell, centers,
                                     target_points, avoid, scalars, hist, rx, ry, trace,
                                     robot_trace, visitor_trace, arrived)
            if not active:
                break
        cost[b] = cut_cost(c, steps_to_go[hist[L - 1]], spacing, D, n_g, w_t, t_step) \
            if active else c

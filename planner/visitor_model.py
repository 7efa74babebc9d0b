"""The adaptive planner's assumptions about the visitor it guides: what it sees of the robot, how
a follower walks, and how sure the planner is of which kind it guides.

These are the planner's own assumptions (configuration keys ``planner.visitor_model.*``,
``planner.follower.*`` and ``planner.belief.*``), written from the literature, never read from
the world's ``perception.*`` or ``visitor.*`` keys and sharing no code with guide_sim: a study
can test a planner whose assumptions are wrong. ``mcts`` ignores them all (the paper's planner
predicts a visitor that reads every gesture in full and walks to its goal).

**Perception** (:func:`perceived_quality`): the share q in [0, 1] of a behavior's legibility a
visitor gets in one step. It sees the robot when the line of sight on the layout is free and
the robot is inside its field of view about its walking direction, or anywhere when it stands,
or when the behavior speaks and the robot is within earshot (a voice turns the head). A gesture
is readable only once the arm is up: of a step of T seconds the share ``1 - gesture_onset / T``
(a behavior that only drives is read from the base's motion at once). In the rollouts the
legibility gain becomes xi * q.

**The follower** (:func:`follower_probabilities`): a pedestrian following a leader matches
the leader's velocity with a delay and keeps its distance: speed matching (Rio, Rhea & Warren
2014, J. Vision 14(2):4: the follower's acceleration follows the leader's speed change after a
delay of about 0.5-1 s), heading alignment (Dachner & Warren 2014, Transp. Res. Procedia 2:
the follower turns to the leader's heading), and gap keeping (the 1.1-3 m spacings of single
file walking: Jelic et al. 2012, Phys. Rev. E 85:036111; people follow a leader's path or
direction rather than a goal of their own: Gockley, Forlizzi & Simmons 2007, HRI). Per step it
moves by the robot's displacement of one delay earlier plus a share of the gap error towards
where the robot was when the step began, never away from the robot, capped at its walking
speed; its next move is distributed about that point. It ignores avoid areas: it goes where
the robot goes. Its gap and delay are the person's: the planner does not know them, so the
belief holds a weight for each of a few (gap, delay) pairs across the literature's ranges and
learns them with the kind (as Fisac et al., RSS 2018, infer how well their model explains a
person). Two exceptions make it a guided person rather than a pursuer: a pointing gesture it
perceives (q > 0) shows it the way, which it walks as the paper's walker does (both kinds read
a shown way alike), and once the destination's view point is in sight within
``goal_distance`` it walks there as the walker does. A beckoning robot calls it to follow,
which it does as a follower. Where the two kinds walk alike, a step is no evidence either way.

**The belief** (:func:`update_belief`): Bayes' rule on the kinds with the likelihood of the
visitor's observed step, a continuous density: each model's distribution over the grid's moves
blurred by ``planner.belief.step_noise`` (people walk at any speed, the models on a grid at a
few), mixed with the lapse's uniform density over the reach of one step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from planner.layout import SIGHT_EDGE, segment_clear_xy
from planner.params import Checked, param, require

VISITOR_TYPES = ("infer", "walker", "follower")
"""``planner.belief.visitor_type``: infer the kind from the visitor's steps, or assume one."""


def _visitor_types() -> tuple[str, ...]:
    return VISITOR_TYPES


@dataclass(frozen=True)
class VisitorModelParams(Checked):
    """What the planner assumes a visitor perceives of the robot (``planner.visitor_model.*``).

    Attributes:
        field_of_view: Total horizontal angle [rad] about its walking direction in which a
            walking visitor sees the robot: 114 deg, the human binocular visual field, where
            both eyes see and form and motion are read best (Howard & Rogers 1995, "Binocular
            Vision and Stereopsis"; the whole monocular field reaches about 200 deg, but
            peripheral vision reads shapes poorly: Strasburger, Rentschler & Juttner 2011,
            J. Vision 11(5):13).
        earshot: A behavior that speaks is heard within this distance [m], and the visitor
            then turns to the robot whatever its heading: 7.6 m, the near limit of Hall's
            public distance, where a normal voice still carries a sentence (Hall 1966).
        gesture_onset: Time [s] from a gesture step's start until the gesture is readable (the
            robot drives to its spot, then raises the arm): 0.4 s, the median
            ``gesture_onset_s`` (mean per trial) of the physics MCTS trials of
            docs/results when it was set (0.37 s with the model visitor, 0.42 s with the
            follower, 150 trials each; at 91d0f9d 0.41 s over both, 0.37 s and 0.46 s;
            beckoning's wave takes 0.60-0.62 s there, pointing is the behavior both searching
            guides share). A pointing step of T = 1 s is then readable for 0.6 of it.
    """

    field_of_view: float = param(math.radians(114.0), 0.0, 2 * math.pi, low_open=True,
                                 unit="rad")
    earshot: float = param(7.6, 0.0, 100.0, unit="m")
    gesture_onset: float = param(0.4, 0.0, 10.0, unit="s")


@dataclass(frozen=True)
class FollowerParams(Checked):
    """The follower the planner believes it may guide (``planner.follower.*``).

    Attributes:
        gap: The nearest distance [m] it may keep behind the robot: 1.2 m, the outer limit
            of Hall's personal zone (Hall 1966), within the 1-4 m leader distances over which
            Rio, Rhea & Warren (2014) found followers match the leader's speed.
        gap_max: The farthest [m]: 3 m, the far end of the weakly constrained spacings of
            single-file walking (Jelic et al. 2012, Phys. Rev. E 85:036111: 1.1-3 m).
        delay: The shortest delay [s] with which it matches the robot's velocity: 0.5 s, and
        delay_max: the longest, 1 s (Rio, Rhea & Warren 2014: 0.5-1 s; Fehrenbach et al.
            2015).
        hypotheses: How many gaps in [gap, gap_max] and delays in [delay, delay_max], evenly
            spaced, the belief weighs (ours: 3, the ends and the middle of each range; 1: the
            nearest gap and the shortest delay only).
        gain: Share of the gap error (distance - gap) it closes per step on top of matching
            the robot's displacement (ours: a first-order gap controller closing half the
            error a step).
        max_speed: Its fastest walk [m/s]: 1.4 m/s, the comfortable gait speed of adults
            (Bohannon 1997, Age Ageing 26:15-19: 1.27-1.46 m/s).
        spread: Standard deviation [m] of its next position about the pursued point (ours: a
            third of a 1-s step at the walking speed, so that the neighbouring moves of the
            grid keep some probability).
        goal_distance: With the destination's view point in sight within this distance [m], it
            walks there itself (a person led to the exhibit walks up to it): 3.6 m, the far
            limit of Hall's social distance (Hall 1966), within which a board stands "at hand".
    """

    gap: float = param(1.2, 0.0, 10.0, unit="m")
    gap_max: float = param(3.0, 0.0, 10.0, unit="m")
    delay: float = param(0.5, 0.0, 10.0, unit="s")
    delay_max: float = param(1.0, 0.0, 10.0, unit="s")
    hypotheses: int = param(3, 1, 9)
    gain: float = param(0.5, 0.0, 1.0)
    max_speed: float = param(1.4, 0.0, 5.0, low_open=True, unit="m/s")
    spread: float = param(0.45, 0.01, 10.0, unit="m")
    goal_distance: float = param(3.6, 0.0, 100.0, unit="m")

    def _check(self) -> None:
        require(self.gap_max >= self.gap, "gap_max", self.gap_max,
                f"at least gap ({self.gap:g} m)")
        require(self.delay_max >= self.delay, "delay_max", self.delay_max,
                f"at least delay ({self.delay:g} s)")

    def pairs(self) -> np.ndarray:
        """The (gap [m], delay [s]) pairs the belief weighs, (hypotheses**2, 2)."""
        n = self.hypotheses
        gaps = np.linspace(self.gap, self.gap_max, n)
        delays = np.linspace(self.delay, self.delay_max, n)
        return np.array([(g, d) for g in gaps for d in delays], float)


@dataclass(frozen=True)
class BeliefParams(Checked):
    """The belief over the kind of visitor (``planner.belief.*``; POMCP-style root sampling:
    Silver & Veness 2010, NIPS).

    Attributes:
        visitor_type: ``infer`` (update the belief from the visitor's steps), or assume a
            ``walker`` (the paper's goal-directed visitor) or a ``follower`` throughout.
        prior: p(follower) before the first observed step (ours: no preference).
        floor: The belief never goes below this for either kind nor above 1 - floor, so that
            it can change its mind after a run of steps one kind explains better (ours: 0.02,
            a fiftieth; at most 0.5).
        lapse: Share of a uniform density over the reach of one step mixed into each kind's
            step likelihood (a step neither kind predicts, a stumble or a push, cannot decide
            the belief alone; ours).
        information_value: What the search gains [cost units per nat] for each nat of
            information the visitor's next step is expected to give about its kind (the
            mutual information of kind and step under the root action): probing actions, as
            Sadigh et al. (IROS 2016, "Information gathering actions over human internal
            state") reward a robot's actions by the entropy they remove from its belief.
            Root sampling alone (a QMDP-like search) never values information. 0: off.
        step_noise: Standard deviation [m] of the observed step about each move of the grid
            in the step likelihood: 0.3 m, half the difference of the walker's speeds (0.6
            and 1.2 m/s over T = 1 s), so that a person walking between them is explained
            by either (ours).
    """

    visitor_type: str = param("infer", choices=_visitor_types)
    prior: float = param(0.5, 0.0, 1.0)
    floor: float = param(0.02, 0.0, 0.5)
    lapse: float = param(0.1, 0.0, 1.0)
    step_noise: float = param(0.3, 0.01, 10.0, unit="m")
    information_value: float = param(0.0, 0.0, 100.0)

    def fixed(self) -> float | None:
        """p(follower) of an assumed kind (None: inferred)."""
        return {"walker": 0.0, "follower": 1.0}.get(self.visitor_type)


def update_belief(p_follower: float, like_walker: float, like_follower: float,
                  params: BeliefParams) -> float:
    """Bayes' rule on p(follower) with the two kinds' likelihoods of one step, then clipped to
    [floor, 1 - floor] (an assumed kind stays fixed)."""
    p, _ = update_joint_belief(p_follower, np.ones(1), like_walker, np.array([like_follower]),
                               params)
    return p


def update_joint_belief(p_follower: float, weights: np.ndarray, like_walker: float,
                        like_followers: np.ndarray, params: BeliefParams
                        ) -> tuple[float, np.ndarray]:
    """Bayes' rule on the joint belief: p(follower) and the weights (H,) of the follower's
    (gap, delay) pairs given it is a follower, with the walker's likelihood of one step and
    each pair's (H,); p(follower) then clipped to [floor, 1 - floor] (an assumed kind stays
    fixed, its pairs still learn)."""
    w = np.asarray(weights, float) * np.asarray(like_followers, float)
    like_follower = float(w.sum())
    weights = w / like_follower if like_follower > 0.0 else np.asarray(weights, float)
    fixed = params.fixed()
    if fixed is not None:
        return fixed, weights
    num = p_follower * like_follower
    den = num + (1.0 - p_follower) * like_walker
    post = num / den if den > 0.0 else p_follower
    return float(min(max(post, params.floor), 1.0 - params.floor)), weights


@numba.njit(cache=True, inline="always")
def perceived_quality(vx, vy, hx, hy, rx, ry, gestures, cos_half_fov, earshot, readable,
                      sight_free, room, ts, nx, ny, cell, sx, sy):  # pragma: no cover
    """q in [0, 1]: the share of a behavior's legibility a visitor at (vx, vy) walking along
    (hx, hy) (zero: standing) gets from the robot at (rx, ry). ``gestures``: the behavior
    gestures and speaks (its readable share of the step is ``readable``); ``sight_free`` is
    the layout's flat sight mask, ``ts`` its segment samples (Layout.line_of_sight's
    kernel, planner.layout.segment_clear_xy) and ``room`` the visitor's cell's
    Layout.sight_room (-inf: unknown), within which the line of sight holds unsampled. The
    view is tested before the line of sight (a few flops before up to ``len(ts)`` grid
    lookups; both must hold, so the order changes no result)."""
    dx, dy = rx - vx, ry - vy
    d = math.sqrt(dx * dx + dy * dy)
    hn = math.sqrt(hx * hx + hy * hy)
    seen = hn < 1e-9 or d < 1e-9 or (gestures and d <= earshot)
    if not seen:
        seen = (hx * dx + hy * dy) / (hn * d) >= cos_half_fov
    if not seen:
        return 0.0
    clear = d < room and SIGHT_EDGE < rx < sx - SIGHT_EDGE and SIGHT_EDGE < ry < sy - SIGHT_EDGE
    if not (clear or segment_clear_xy(vx, vy, rx, ry, ts, sight_free, nx, ny, cell, sx, sy)):
        return 0.0
    return readable if gestures else 1.0


@numba.njit(cache=True, inline="always")
def follower_probabilities(cur, centers, offsets, blocked, ox, oy, lx, ly, gap, gain, max_step,
                           spread, out):  # pragma: no cover
    """A follower's next-move probabilities ``out`` (n_a,) in cell ``cur`` with the robot at
    (ox, oy) when the step began and (lx, ly) the robot's displacement it matches (one delay
    earlier: :func:`delayed_lead`): it moves by that displacement (velocity matching: Rio,
    Rhea & Warren 2014; Dachner & Warren 2014) plus the share ``gain`` of the gap error
    (distance - gap) towards (ox, oy), never away from the robot, at most ``max_step``; its
    moves are weighted by a Gaussian of width ``spread`` about that point (blocked moves
    excluded)."""
    vx, vy = centers[cur, 0], centers[cur, 1]
    dx, dy = ox - vx, oy - vy
    d = math.sqrt(dx * dx + dy * dy)
    ux, uy = (dx / d, dy / d) if d > 1e-9 else (0.0, 0.0)
    along = lx * ux + ly * uy
    px, py = lx - along * ux, ly - along * uy  # the robot's motion across the line to it
    along = max(along + gain * (d - gap), 0.0)
    tx, ty = px + along * ux, py + along * uy
    n = math.sqrt(tx * tx + ty * ty)
    if n > max_step:
        tx, ty = tx * max_step / n, ty * max_step / n
    inv = 1.0 / (2.0 * spread * spread)
    total = 0.0
    n_a = offsets.shape[0]
    for a in range(n_a):
        if blocked[cur, a]:
            out[a] = 0.0
            continue
        ex, ey = offsets[a, 0] - tx, offsets[a, 1] - ty
        out[a] = math.exp(-(ex * ex + ey * ey) * inv)
        total += out[a]
    if total <= 0.0:
        for a in range(n_a):
            out[a] = 0.0 if blocked[cur, a] else 1.0
            total += out[a]
    for a in range(n_a):
        out[a] /= max(total, 1e-300)


@numba.njit(cache=True, inline="always")
def delayed_lead(share, px, py, cx, cy):  # pragma: no cover
    """The robot's displacement over one step, one delay earlier: ``share`` (the delay over
    the step's duration, in [0, 1]) of its previous step (px, py) and the rest of its current
    one (cx, cy)."""
    return share * px + (1.0 - share) * cx, share * py + (1.0 - share) * cy


@numba.njit(cache=True)
def follower_pair_likelihoods(cur, centers, offsets, blocked, ox, oy, px, py, cx, cy, pairs,
                              gain, max_step, spread, density):  # pragma: no cover
    """The likelihood (H,) of an observed step, ``density`` (n_a,) under each move
    (:func:`step_density`), for a pursuing follower of each (gap [m], delay share of the step)
    of ``pairs`` (H, 2): :func:`follower_probabilities` with the robot at (ox, oy), its
    previous step (px, py) and current one (cx, cy) (:func:`delayed_lead`)."""
    n_a = offsets.shape[0]
    probs = np.empty(n_a)
    out = np.empty(pairs.shape[0])
    for h in range(pairs.shape[0]):
        lx, ly = delayed_lead(pairs[h, 1], px, py, cx, cy)
        follower_probabilities(cur, centers, offsets, blocked, ox, oy, lx, ly, pairs[h, 0],
                               gain, max_step, spread, probs)
        total = 0.0
        for a in range(n_a):
            total += probs[a] * density[a]
        out[h] = total
    return out


@numba.njit(cache=True)
def follower_mixture(cur, centers, offsets, blocked, ox, oy, px, py, cx, cy, pairs, weights,
                     gain, max_step, spread, out):  # pragma: no cover
    """A pursuing follower's next-move probabilities ``out`` (n_a,) averaged over ``pairs``
    (H, 2) with ``weights`` (H,) (:func:`follower_pair_likelihoods`'s arguments)."""
    n_a = offsets.shape[0]
    probs = np.empty(n_a)
    for a in range(n_a):
        out[a] = 0.0
    for h in range(pairs.shape[0]):
        lx, ly = delayed_lead(pairs[h, 1], px, py, cx, cy)
        follower_probabilities(cur, centers, offsets, blocked, ox, oy, lx, ly, pairs[h, 0],
                               gain, max_step, spread, probs)
        for a in range(n_a):
            out[a] += weights[h] * probs[a]


def kind_information(p_follower: float, walker: np.ndarray, follower: np.ndarray
                     ) -> np.ndarray:
    """The mutual information [nat] of the visitor's kind and its next move, (...,), from the
    two kinds' move probabilities (..., n_a) and the belief p(follower)."""
    p = float(p_follower)
    m = p * follower + (1.0 - p) * walker
    with np.errstate(divide="ignore", invalid="ignore"):
        tf = np.where((follower > 0.0) & (m > 0.0), follower * np.log(follower / m), 0.0)
        tw = np.where((walker > 0.0) & (m > 0.0), walker * np.log(walker / m), 0.0)
    return (p * tf + (1.0 - p) * tw).sum(axis=-1)


def follower_step_probabilities(cur: int, centers: np.ndarray, offsets: np.ndarray,
                                blocked: np.ndarray, robot_before_xy: np.ndarray,
                                lead_xy: np.ndarray, gap: float, gain: float,
                                max_step: float, spread: float) -> np.ndarray:
    """:func:`follower_probabilities` as an array (n_a,) (the belief update and tests)."""
    out = np.empty(offsets.shape[0])
    b, lead = np.asarray(robot_before_xy, float), np.asarray(lead_xy, float)
    follower_probabilities(int(cur), centers, offsets, blocked, float(b[0]), float(b[1]),
                           float(lead[0]), float(lead[1]), float(gap), float(gain),
                           float(max_step), float(spread), out)
    return out


def step_density(offsets: np.ndarray, step_xy: np.ndarray, noise: float) -> np.ndarray:
    """The density (n_a,) [1/m^2] of an observed step ``step_xy`` (2,) [m] under each move of
    the grid: an isotropic Gaussian of width ``noise`` [m] about the move's displacement."""
    e = np.asarray(offsets, float) - np.asarray(step_xy, float)
    return np.exp(-(e * e).sum(axis=1) / (2.0 * noise * noise)) / (2.0 * math.pi * noise**2)

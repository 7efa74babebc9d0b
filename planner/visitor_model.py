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

**The follower** (:func:`follower_probabilities`): delayed pursuit of the robot with gap
keeping and speed matching (Rio, Rhea & Warren 2014, J. Vision 14(2):4: a follower matches the
leader's speed with a delay; Gockley, Forlizzi & Simmons 2007, HRI: people follow the leader's
path or direction rather than a goal of their own: a follower heading for the leader's
position, their "direction following", looks the most natural). Per step it heads for where the
robot was when the step began, by the robot's step length plus a share of the gap error, capped
at its walking speed; its next move is distributed about that point. It ignores avoid areas: it
goes where the robot goes. Two exceptions make it a guided person rather than a pursuer: a
gesture it perceives (q > 0) it follows as the paper's walker does (a pointing or beckoning
robot shows a way, and both kinds read it alike), and once the destination's view point is in
sight within ``goal_distance`` it walks there as the walker does. Where the two kinds walk
alike, a step is no evidence either way: the belief learns from the steps in which the robot
leads.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from planner.layout import segment_clear_xy
from planner.params import Checked, param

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
            docs/results (0.37 s with the model visitor, 0.42 s with the follower, 150 trials
            each; beckoning's wave takes 0.56-0.58 s there, pointing is the behavior both
            searching guides share). A pointing step of T = 1 s is then readable for 0.6 of it.
    """

    field_of_view: float = param(math.radians(114.0), 0.0, 2 * math.pi, low_open=True,
                                 unit="rad")
    earshot: float = param(7.6, 0.0, 100.0, unit="m")
    gesture_onset: float = param(0.4, 0.0, 10.0, unit="s")


@dataclass(frozen=True)
class FollowerParams(Checked):
    """The follower the planner believes it may guide (``planner.follower.*``).

    Attributes:
        gap: The distance [m] it keeps behind the robot: 1.2 m, the outer limit of Hall's
            personal zone (Hall 1966), within the 1-4 m leader distances over which Rio, Rhea
            & Warren (2014) found followers match the leader's speed.
        gain: Share of the gap error (distance - gap) it closes per step on top of matching
            the robot's step (ours: a first-order gap controller closing half the error a
            step).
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
    gain: float = param(0.5, 0.0, 1.0)
    max_speed: float = param(1.4, 0.0, 5.0, low_open=True, unit="m/s")
    spread: float = param(0.45, 0.01, 10.0, unit="m")
    goal_distance: float = param(3.6, 0.0, 100.0, unit="m")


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
        lapse: Share of a uniform distribution over the moves mixed into each kind's step
            likelihood (a step neither kind predicts, from the grid's snapping or a stumble,
            cannot decide the belief alone; ours).
    """

    visitor_type: str = param("infer", choices=_visitor_types)
    prior: float = param(0.5, 0.0, 1.0)
    floor: float = param(0.02, 0.0, 0.5)
    lapse: float = param(0.1, 0.0, 1.0)

    def fixed(self) -> float | None:
        """p(follower) of an assumed kind (None: inferred)."""
        return {"walker": 0.0, "follower": 1.0}.get(self.visitor_type)


def update_belief(p_follower: float, like_walker: float, like_follower: float,
                  params: BeliefParams) -> float:
    """Bayes' rule on p(follower) with the two kinds' likelihoods of one step, then clipped to
    [floor, 1 - floor] (an assumed kind stays fixed)."""
    fixed = params.fixed()
    if fixed is not None:
        return fixed
    num = p_follower * like_follower
    den = num + (1.0 - p_follower) * like_walker
    post = num / den if den > 0.0 else p_follower
    return float(min(max(post, params.floor), 1.0 - params.floor))


@numba.njit(cache=True, inline="always")
def perceived_quality(vx, vy, hx, hy, rx, ry, gestures, cos_half_fov, earshot, readable,
                      sight_free, ts, nx, ny, cell, sx, sy):  # pragma: no cover
    """q in [0, 1]: the share of a behavior's legibility a visitor at (vx, vy) walking along
    (hx, hy) (zero: standing) gets from the robot at (rx, ry). ``gestures``: the behavior
    gestures and speaks (its readable share of the step is ``readable``); ``sight_free`` is
    the layout's flat sight mask, ``ts`` its segment samples (Layout.line_of_sight's
    kernel, planner.layout.segment_clear_xy)."""
    if not segment_clear_xy(vx, vy, rx, ry, ts, sight_free, nx, ny, cell, sx, sy):
        return 0.0
    dx, dy = rx - vx, ry - vy
    d = math.sqrt(dx * dx + dy * dy)
    hn = math.sqrt(hx * hx + hy * hy)
    seen = hn < 1e-9 or d < 1e-9 or (gestures and d <= earshot)
    if not seen:
        seen = (hx * dx + hy * dy) / (hn * d) >= cos_half_fov
    if not seen:
        return 0.0
    return readable if gestures else 1.0


@numba.njit(cache=True, inline="always")
def follower_probabilities(cur, centers, offsets, blocked, ox, oy, lx, ly, gap, gain, max_step,
                           spread, out):  # pragma: no cover
    """A follower's next-move probabilities ``out`` (n_a,) in cell ``cur`` while the robot, at
    (ox, oy) when the step began, moves by (lx, ly): it heads for where the robot was (a
    pursuit delayed by the step: Gockley et al. 2007's direction following) with the robot's
    step length (speed matching: Rio, Rhea & Warren 2014) plus the share ``gain`` of the gap
    error (distance - gap), within [0, ``max_step``] and never past the gap; its moves are
    weighted by a Gaussian of width ``spread`` about that point (blocked moves excluded)."""
    vx, vy = centers[cur, 0], centers[cur, 1]
    dx, dy = ox - vx, oy - vy
    d = math.sqrt(dx * dx + dy * dy)
    ux, uy = (dx / d, dy / d) if d > 1e-9 else (0.0, 0.0)
    lead = math.sqrt(lx * lx + ly * ly)
    step = min(max(lead + gain * (d - gap), 0.0), max_step, max(d - gap, 0.0) + lead)
    tx, ty = step * ux, step * uy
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


def follower_step_probabilities(cur: int, centers: np.ndarray, offsets: np.ndarray,
                                blocked: np.ndarray, robot_before_xy: np.ndarray,
                                robot_after_xy: np.ndarray, gap: float, gain: float,
                                max_step: float, spread: float) -> np.ndarray:
    """:func:`follower_probabilities` as an array (n_a,) (the belief update and tests)."""
    out = np.empty(offsets.shape[0])
    b, a = np.asarray(robot_before_xy, float), np.asarray(robot_after_xy, float)
    follower_probabilities(int(cur), centers, offsets, blocked, float(b[0]), float(b[1]),
                           float(a[0] - b[0]), float(a[1] - b[1]), float(gap), float(gain),
                           float(max_step), float(spread), out)
    return out

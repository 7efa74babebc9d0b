"""The adaptive multi-behavior guide (``mcts-adaptive``): the paper's search over (behavior,
robot position), planning for the visitor it actually guides.

Two things differ from ``mcts`` (planner/mcts_guide.py), which stays the paper's planner:

1. **Perception in the model.** In every simulated step the legibility gain of the behavior is
   xi * q, q what the visitor perceives of it (planner.visitor_model.perceived_quality: line
   of sight, field of view about its walking direction, earshot, the readable share of a
   gesture step). A pointing spot the visitor cannot see is worth nothing to the search.
2. **A belief over the kind of visitor.** p(follower) is updated at every decision by Bayes'
   rule from the likelihood of the visitor's last observed step under the paper's
   goal-directed walker (the prediction model, with the behavior the robot executed and what
   the visitor could see of it) and under a follower (planner.visitor_model) of each of a few
   (gap, delay) pairs, whose weights it learns with the kind, with a floor so that it can
   change its mind. Each simulation draws its visitor's kind, and a follower's pair, from the
   belief (root sampling, as POMCP: Silver & Veness 2010), so the search weighs its actions by
   whom it thinks it guides.

The guide keeps the visitor's observed steps between decisions; a decision at a simulated time
not after the previous one starts a new trial (the belief back at its prior).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner import adaptive_rollouts, group_search
from planner.behaviors import KINDS
from planner.cost import TargetPath
from planner.group import GroupState, focus, group_state
from planner.guide import Command, Observation
from planner.layout import _SEGMENT_T
from planner.mcts_guide import GuideSearchModel
from planner.spots import WidenedMCTSPlanner, WidenedSearchModel
from planner.visitor_model import (
    follower_mixture,
    follower_pair_likelihoods,
    kind_information,
    perceived_quality,
    step_density,
    update_joint_belief,
)


class AdaptiveSearchModel(WidenedSearchModel):
    """The SearchModel of one adaptive decision: the widened spots' model
    (planner/spots.py) whose simulations draw a kind of visitor from the belief and predict
    walkers with perception."""

    def __init__(self, planner: AdaptivePlanner, cells: tuple[int, ...], robot_xy: np.ndarray,
                 target: TargetPath, *, p_follower: float, weights: np.ndarray | None = None,
                 lead_xy: np.ndarray | None = None, group: GroupState | None = None) -> None:
        super().__init__(planner, cells, robot_xy, target)
        self.p_follower = float(p_follower)
        self.group = group  # a group: every member simulated (planner/group_search.py)
        pairs = planner.pairs
        self.weights = (np.full(len(pairs), 1.0 / len(pairs)) if weights is None
                        else np.asarray(weights, float))
        self.lead_xy = np.zeros(2) if lead_xy is None else np.asarray(lead_xy, float)
        """The robot's last step (2,) [m]: what a delayed follower matches at first."""
        self._information: np.ndarray | None = None

    def kinds(self, B: int, rng: np.random.Generator) -> np.ndarray:
        """Root sampling: whether each of B simulations guides a follower (B,), drawn from
        the belief."""
        return rng.random(B) < self.p_follower

    def follower_pairs(self, B: int, rng: np.random.Generator) -> np.ndarray:
        """Root sampling: the (gap [m], delay share of the step) of each simulation's follower
        (B, 2), drawn from the belief's weights."""
        p: AdaptivePlanner = self.planner  # type: ignore[assignment]
        cdf = np.cumsum(self.weights)
        pick = np.minimum(np.searchsorted(cdf, rng.random(B) * cdf[-1], side="right"),
                          len(cdf) - 1)
        return np.ascontiguousarray(p.pair_shares[pick])

    def simulate(self, paths: np.ndarray, lengths: np.ndarray, max_depth: int,
                 rng: np.random.Generator, *, trace: bool = False
                 ) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray]:
        """GuideSearchModel.simulate with perception and the visitor's kind drawn per
        simulation (planner/adaptive_rollouts.py)."""
        p: AdaptivePlanner = self.planner  # type: ignore[assignment]
        B = len(paths)
        behaviors, uniforms = self.draws(B, max_depth, rng)
        follower = self.kinds(B, rng)
        pairs = self.follower_pairs(B, rng)
        paths = np.ascontiguousarray(np.asarray(paths, np.int64)[:, :max_depth])
        cost = np.zeros(B)
        if trace:
            shape = (B, max_depth, 2)
            robot_tr, visitor_tr = np.full(shape, np.nan), np.full(shape, np.nan)
        else:
            robot_tr = visitor_tr = np.full((1, 1, 2), np.nan)
        if self.group is not None:  # every member: planner/group_search.py
            group_search.simulate(self, paths, lengths, behaviors, follower, pairs, rng, cost,
                                  trace, robot_tr, visitor_tr)
        else:
            adaptive_rollouts.simulate(
                paths, np.asarray(lengths, np.int64), behaviors, uniforms, follower, pairs,
                self.lead_xy, p.shown, self.cells, self.robot_xy, self.target.points,
                *p.rollout_model.arrays(), p.gestures, p.shows, p.sense, p.sight_free,
                p.layout.sight_room, _SEGMENT_T, cost, trace, robot_tr, visitor_tr)
        value = p.params.belief.information_value
        if value > 0.0:
            first = lengths > 0
            cost[first] -= value * self.information()[paths[first, 0]]
        if trace:
            return cost, robot_tr, visitor_tr
        return cost

    def information(self) -> np.ndarray:
        """The mutual information [nat] of the visitor's kind and its next move under each
        root action (n_actions,): what a probe is worth (``planner.belief.information_value``;
        computed once a decision)."""
        if self._information is not None:
            return self._information
        p: AdaptivePlanner = self.planner  # type: ignore[assignment]
        rm, c = p.rollout_model, p.centers
        cur, prev, past = int(self.cells[-1]), int(self.cells[-2]), int(self.cells[0])
        acts = np.arange(self.n_actions)
        beh = acts // self.n_offsets
        spot = np.where(rm.arc_ok[cur, acts][:, None], rm.arc_xy[cur, acts], self.robot_xy)
        d = spot - self.robot_xy
        n = np.linalg.norm(d, axis=1)
        robot = self.robot_xy + d * np.minimum(1.0, p.speed[beh] / np.maximum(n, 1e-12))[:, None]
        q = np.array([p.quality(c[cur], c[cur] - c[prev], robot[k], int(beh[k]))
                      for k in acts])
        ones = np.ones(self.n_actions, np.int64)
        _, _, walker = p.predictor.next_action_mixture(
            cur * ones, past * ones, prev * ones, robot, p.xi[beh] * q, p.radius[beh])
        follower = walker.copy()
        s, pr = p.sense, p.predictor
        for k in acts:
            if (p.shows[beh[k]] and q[k] > 0.0) or (not (p.gestures[beh[k]] and q[k] > 0.0)
                                                  and p.shown) or p.near_goal(cur):
                continue
            now = robot[k] - self.robot_xy
            follower_mixture(cur, c, pr.kernel.offsets, pr.transitions.blocked,
                             self.robot_xy[0], self.robot_xy[1], self.lead_xy[0],
                             self.lead_xy[1], now[0], now[1], p.pair_shares, self.weights,
                             s[4], s[5], s[6], follower[k])
        self._information = kind_information(self.p_follower, walker, follower)
        return self._information


@dataclass(frozen=True)
class _Seen:
    """What the guide saw and did at one decision."""

    time: float
    history_xy: np.ndarray
    robot_xy: np.ndarray
    behavior: int
    lead_xy: np.ndarray
    """The robot's step before this decision (2,) [m]."""


class AdaptivePlanner(WidenedMCTSPlanner):
    """``mcts-adaptive``: MCTSPlanner with the widened spots (planner/spots.py), perception in
    its model and a belief over the kind of visitor (the module's account). Arguments as
    MCTSPlanner's; its assumptions are ``params.visitor_model``, ``params.follower`` and
    ``params.belief``."""

    def __init__(self, *args, **kwargs) -> None:
        self.p_follower = 0.5
        self._last: _Seen | None = None
        self.group: GroupState | None = None  # the group at this decision (a group only)
        super().__init__(*args, **kwargs)
        self.reset()

    def reset(self) -> None:
        """Forget the trial: the belief back at its prior (or the assumed kind)."""
        belief = self.params.belief
        fixed = belief.fixed()
        self.p_follower = belief.prior if fixed is None else fixed
        self.weights = np.full(len(self.pairs), 1.0 / len(self.pairs))
        """p((gap, delay) | follower) of each of ``pairs``."""
        self.shown = False
        """Whether a follower has been shown the way (and not called to follow since)."""
        self.beliefs: list[float] = []
        self._last: _Seen | None = None

    def _warm_up(self) -> None:
        """The arrays the simulations read besides MCTSPlanner's (built here: the warm-up's
        search is the first to read them), then MCTSPlanner's warm-up."""
        vm, fol = self.params.visitor_model, self.params.follower
        self.pairs = fol.pairs()
        """The follower's (gap [m], delay [s]) pairs the belief weighs (H, 2)."""
        self.pair_shares = self.pairs.copy()
        self.pair_shares[:, 1] = np.clip(self.pairs[:, 1] / self.t_step, 0.0, 1.0)
        """``pairs`` with each delay as its share of the step (the kernels' form)."""
        self.weights = np.full(len(self.pairs), 1.0 / len(self.pairs))
        self.shown = False
        kinds = [KINDS[b.kind] for b in self.behaviors]
        self.gestures = np.array([k.gestures for k in kinds])
        """Whether each behavior raises an arm and speaks (its kind's ``gestures``)."""
        self.shows = np.array([k.shows_way for k in kinds])
        """Whether each behavior shows the visitor a way (its kind's ``shows_way``: pointing): a
        follower that sees it walks there as the walker does (a beckoning robot calls it to
        follow)."""
        readable = min(max(1.0 - vm.gesture_onset / self.t_step, 0.0), 1.0)
        self.sense = np.array([math.cos(vm.field_of_view / 2.0), vm.earshot, readable,
                               fol.gap, fol.gain, fol.max_speed * self.t_step, fol.spread,
                               fol.goal_distance])
        self.sight_free = self.layout.sight_free
        super()._warm_up()
        dest = self.layout.destination_xy
        history = np.repeat(dest[None], self.predictor.params.history + 1, axis=0)
        self.step_likelihoods(history, dest, dest, dest, np.zeros(2), 0)
        # At the destination the follower walks as the walker: its pursuit's kernel is
        # compiled here, not in the first decision the follower pursues (inside the trial).
        cur = self.predictor.history_cells(history)[0]
        density = step_density(self.predictor.kernel.offsets, np.zeros(2),
                               self.params.belief.step_noise)
        self._pursuit_likelihoods(cur, dest, dest, np.zeros(2), density)

    def search_model(self, cells: tuple[int, ...], robot_xy: np.ndarray, target: TargetPath
                     ) -> GuideSearchModel:
        last = self._last
        lead = None if last is None else np.asarray(robot_xy, float) - last.robot_xy
        return AdaptiveSearchModel(self, cells, robot_xy, target, p_follower=self.p_follower,
                                   weights=self.weights, lead_xy=lead, group=self.group)

    def quality(self, visitor_xy: np.ndarray, heading_xy: np.ndarray, robot_xy: np.ndarray,
                behavior: int) -> float:
        """q in [0, 1] of ``behavior`` (an index into ``behaviors``) for a visitor at
        ``visitor_xy`` walking along ``heading_xy`` with the robot at ``robot_xy``."""
        L = self.layout
        s = self.sense
        return float(perceived_quality(
            float(visitor_xy[0]), float(visitor_xy[1]), float(heading_xy[0]),
            float(heading_xy[1]), float(robot_xy[0]), float(robot_xy[1]),
            bool(self.gestures[behavior]), s[0], s[1], s[2], self.sight_free, -math.inf,
            _SEGMENT_T, L.shape[1], L.shape[0], L.cell, L.size[0], L.size[1]))

    def step_likelihoods(self, before_xy: np.ndarray, after_xy: np.ndarray,
                         robot_before_xy: np.ndarray, robot_after_xy: np.ndarray,
                         robot_lead_xy: np.ndarray, behavior: int
                         ) -> tuple[float, np.ndarray, float]:
        """The likelihoods (walker, follower per pair (H,)) of the visitor's step to
        ``after_xy`` from the history ``before_xy`` (l + 1, 2) while the robot went from
        ``robot_before_xy`` to ``robot_after_xy`` executing ``behavior``, after a step
        ``robot_lead_xy``: densities [1/m^2] of the observed step
        (planner.visitor_model.step_density), each with the belief's lapse (a uniform density
        over the reach of one step); and q, what the visitor perceived of the behavior."""
        pr, c = self.predictor, self.centers
        cur, past, prev = pr.history_cells(before_xy)
        q = self.quality(c[cur], c[cur] - c[prev], robot_after_xy, behavior)
        _, _, mix = pr.next_action_mixture(
            np.array([cur]), np.array([past]), np.array([prev]),
            np.asarray(robot_after_xy, float)[None], np.array([self.xi[behavior] * q]),
            self.radius[behavior:behavior + 1])
        belief = self.params.belief
        offsets = pr.kernel.offsets
        step = np.asarray(after_xy, float) - np.asarray(before_xy, float)[-1]
        density = step_density(offsets, step, belief.step_noise)
        walker = float(mix[0] @ density)
        if self.walks_as_walker(cur, q, behavior):
            follower = np.full(len(self.pairs), walker)
        else:
            follower = self._pursuit_likelihoods(cur, robot_before_xy, robot_after_xy,
                                                 robot_lead_xy, density)
        reach = self.sense[5] + 2.0 * belief.step_noise
        lapse, uniform = belief.lapse, 1.0 / (math.pi * reach * reach)
        return ((1 - lapse) * walker + lapse * uniform,
                (1 - lapse) * follower + lapse * uniform, q)

    def _pursuit_likelihoods(self, cur: int, robot_before_xy: np.ndarray,
                             robot_after_xy: np.ndarray, robot_lead_xy: np.ndarray,
                             density: np.ndarray) -> np.ndarray:
        """The follower's likelihood (H,) per pair of an observed step's ``density`` from cell
        ``cur`` while it pursues the robot (planner.visitor_model.follower_pair_likelihoods)."""
        s, pr = self.sense, self.predictor
        before = np.asarray(robot_before_xy, float)
        now = np.asarray(robot_after_xy, float) - before
        lead = np.asarray(robot_lead_xy, float)
        return follower_pair_likelihoods(
            cur, self.centers, pr.kernel.offsets, pr.transitions.blocked, before[0], before[1],
            lead[0], lead[1], now[0], now[1], self.pair_shares, s[4], s[5], s[6], density)

    def on_its_way(self, q: float, behavior: int) -> bool:
        """Whether a follower walks the way it was shown this step (the kernel's rule,
        planner/adaptive_rollouts.py): a gesture it perceives (q > 0) shows the way
        (pointing) or calls it to follow (another gesture); otherwise as before."""
        if self.gestures[behavior] and q > 0.0:
            return bool(self.shows[behavior])
        return self.shown

    def walks_as_walker(self, cur: int, q: float, behavior: int) -> bool:
        """Whether a follower in cell ``cur`` walks as the walker this step: on the way it was
        shown (:meth:`on_its_way`), or with the destination in sight within
        ``goal_distance``."""
        return self.on_its_way(q, behavior) or self.near_goal(cur)

    def near_goal(self, cur: int) -> bool:
        """Whether the destination's view point is in sight within ``goal_distance`` of cell
        ``cur`` (a follower then walks there as the walker does)."""
        c, dest = self.centers, self.layout.destination_xy
        return bool(np.linalg.norm(c[cur] - dest) <= self.sense[7]
                    and self.layout.line_of_sight_xy(float(c[cur, 0]), float(c[cur, 1]),
                                                     float(dest[0]), float(dest[1])))

    def observe(self, obs: Observation) -> float:
        """Update the belief with the visitor's step since the last decision; p(follower)."""
        last = self._last
        if last is not None and obs.time <= last.time:
            self.reset()
            last = None
        if last is not None:
            walker, follower, q = self.step_likelihoods(
                last.history_xy, obs.visitor_xy, last.robot_xy, obs.robot_xy, last.lead_xy,
                last.behavior)
            self.p_follower, self.weights = update_joint_belief(
                self.p_follower, self.weights, walker, follower, self.params.belief)
            self.shown = self.on_its_way(q, last.behavior)
        return self.p_follower

    def command(self, obs: Observation) -> Command:
        """Update the belief, then MCTSPlanner.command with it; remember what was seen. A
        group: the belief learns from member 0's steps, the search simulates every member
        (planner/group_search.py) with the robot's spots about its last member
        (planner.group.focus)."""
        self.group = group_state(self, obs)
        self.observe(obs)
        cmd = super().command(focus(self.layout, self.guiding.steps_to_go, obs))
        self.group = None
        self.beliefs.append(self.p_follower)
        self.remember(obs, self.behaviors.index(cmd.behavior))
        return cmd

    def remember(self, obs: Observation, behavior: int) -> None:
        """Keep what the next :meth:`observe` judges the visitor's step by: this decision's
        state and the behavior (an index into ``behaviors``) the robot then executed."""
        robot = np.array(obs.robot_xy, float)
        lead = np.zeros(2) if self._last is None else robot - self._last.robot_xy
        self._last = _Seen(float(obs.time), np.array(obs.visitor_history_xy, float), robot,
                           int(behavior), lead)

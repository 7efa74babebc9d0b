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
   the visitor could see of it) and under a follower (planner.visitor_model), with a floor so
   that it can change its mind. Each simulation draws its visitor's kind from the belief (root
   sampling, as POMCP: Silver & Veness 2010), so the search weighs its actions by whom it
   thinks it guides.

The guide keeps the visitor's observed steps between decisions; a decision at a simulated time
not after the previous one starts a new trial (the belief back at its prior).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from planner import adaptive_rollouts
from planner.cost import TargetPath
from planner.guide import Command, Observation
from planner.layout import _SEGMENT_T
from planner.mcts_guide import GuideSearchModel, MCTSPlanner
from planner.visitor_model import (
    follower_step_probabilities,
    perceived_quality,
    update_belief,
)


class AdaptiveSearchModel(GuideSearchModel):
    """The SearchModel of one adaptive decision: :class:`GuideSearchModel` whose simulations
    draw a kind of visitor from the belief and predict walkers with perception."""

    def __init__(self, planner: AdaptivePlanner, cells: tuple[int, ...], robot_xy: np.ndarray,
                 target: TargetPath, *, p_follower: float, lead_step: float) -> None:
        super().__init__(planner, cells, robot_xy, target)
        self.p_follower = float(p_follower)
        self.lead_step = float(lead_step)

    def kinds(self, B: int, rng: np.random.Generator) -> np.ndarray:
        """Root sampling: whether each of B simulations guides a follower (B,), drawn from
        the belief."""
        return rng.random(B) < self.p_follower

    def simulate(self, paths: np.ndarray, lengths: np.ndarray, max_depth: int,
                 rng: np.random.Generator, *, trace: bool = False
                 ) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray]:
        """GuideSearchModel.simulate with perception and the visitor's kind drawn per
        simulation (planner/adaptive_rollouts.py)."""
        p: AdaptivePlanner = self.p  # type: ignore[assignment]
        B = len(paths)
        behaviors, uniforms = self.draws(B, max_depth, rng)
        follower = self.kinds(B, rng)
        paths = np.ascontiguousarray(np.asarray(paths, np.int64)[:, :max_depth])
        cost = np.zeros(B)
        if trace:
            shape = (B, max_depth, 2)
            robot_tr, visitor_tr = np.full(shape, np.nan), np.full(shape, np.nan)
        else:
            robot_tr = visitor_tr = np.full((1, 1, 2), np.nan)
        adaptive_rollouts.simulate(
            paths, np.asarray(lengths, np.int64), behaviors, uniforms, follower, self.cells,
            self.robot_xy, self.lead_step, self.target.points, *p.rollout_model.arrays(),
            p.gestures, p.sense, p.sight_free, _SEGMENT_T, cost, trace, robot_tr, visitor_tr)
        if trace:
            return cost, robot_tr, visitor_tr
        return cost


@dataclass(frozen=True)
class _Seen:
    """What the guide saw and did at one decision."""

    time: float
    history_xy: np.ndarray
    robot_xy: np.ndarray
    behavior: int
    lead_step: float


class AdaptivePlanner(MCTSPlanner):
    """``mcts-adaptive``: MCTSPlanner with perception in its model and a belief over the kind of
    visitor (the module's account). Arguments as MCTSPlanner's; its assumptions are
    ``params.visitor_model``, ``params.follower`` and ``params.belief``."""

    def __init__(self, *args, **kwargs) -> None:
        self.p_follower = 0.5
        self._lead = 0.0
        super().__init__(*args, **kwargs)
        self.reset()

    def reset(self) -> None:
        """Forget the trial: the belief back at its prior (or the assumed kind)."""
        belief = self.params.belief
        fixed = belief.fixed()
        self.p_follower = belief.prior if fixed is None else fixed
        self.beliefs: list[float] = []
        self._last: _Seen | None = None
        self._lead = 0.0

    def _warm_up(self) -> None:
        """The arrays the simulations read besides MCTSPlanner's (built here: the warm-up's
        search is the first to read them), then MCTSPlanner's warm-up."""
        vm, fol = self.params.visitor_model, self.params.follower
        self.gestures = np.array([b.kind != "drive" for b in self.behaviors])
        readable = min(max(1.0 - vm.gesture_onset / self.t_step, 0.0), 1.0)
        self.sense = np.array([math.cos(vm.field_of_view / 2.0), vm.earshot, readable,
                               fol.gap, fol.gain, fol.max_speed * self.t_step, fol.spread])
        self.sight_free = np.ascontiguousarray((self.layout.sight_clearance > 0.0).reshape(-1))
        super()._warm_up()
        dest = self.layout.destination_xy
        self.step_likelihoods(np.repeat(dest[None], self.predictor.params.history + 1, axis=0),
                              dest, dest, dest, 0, 0.0)

    def search_model(self, cells: tuple[int, ...], robot_xy: np.ndarray, target: TargetPath
                     ) -> GuideSearchModel:
        return AdaptiveSearchModel(self, cells, robot_xy, target, p_follower=self.p_follower,
                                   lead_step=self._lead)

    def quality(self, visitor_xy: np.ndarray, heading_xy: np.ndarray, robot_xy: np.ndarray,
                behavior: int) -> float:
        """q in [0, 1] of ``behavior`` (an index into ``behaviors``) for a visitor at
        ``visitor_xy`` walking along ``heading_xy`` with the robot at ``robot_xy``."""
        L = self.layout
        s = self.sense
        return float(perceived_quality(
            float(visitor_xy[0]), float(visitor_xy[1]), float(heading_xy[0]),
            float(heading_xy[1]), float(robot_xy[0]), float(robot_xy[1]),
            bool(self.gestures[behavior]), s[0], s[1], s[2], self.sight_free, _SEGMENT_T,
            L.shape[1], L.shape[0], L.cell, L.size[0], L.size[1]))

    def step_likelihoods(self, before_xy: np.ndarray, after_xy: np.ndarray,
                         robot_before_xy: np.ndarray, robot_after_xy: np.ndarray,
                         behavior: int, lead_step: float) -> tuple[float, float]:
        """The likelihoods (walker, follower) of the visitor's step to ``after_xy`` from the
        history ``before_xy`` (l + 1, 2) while the robot went from ``robot_before_xy`` to
        ``robot_after_xy`` executing ``behavior``, its step before that ``lead_step`` [m]
        long; each with the belief's lapse (a uniform share over the moves)."""
        pr = self.predictor
        cur, past, prev = pr.history_cells(before_xy)
        after = int(pr.snap(self.layout.to_cell(np.asarray(after_xy, float)[None]))[0])
        nxt = pr.transitions.next_cell[cur]
        d = np.linalg.norm(self.centers[nxt] - self.centers[after], axis=1)
        hit = d <= d.min() + 1e-9
        c = self.centers
        q = self.quality(c[cur], c[cur] - c[prev], robot_after_xy, behavior)
        _, _, mix = pr.next_action_mixture(
            np.array([cur]), np.array([past]), np.array([prev]),
            np.asarray(robot_after_xy, float)[None], np.array([self.xi[behavior] * q]),
            self.radius[behavior:behavior + 1])
        fol = follower_step_probabilities(cur, c, pr.kernel.offsets, pr.transitions.blocked,
                                          np.asarray(robot_before_xy, float), lead_step,
                                          self.params.follower, self.t_step)
        lapse = self.params.belief.lapse
        share = hit.sum() / hit.size
        return ((1 - lapse) * float(mix[0][hit].sum()) + lapse * share,
                (1 - lapse) * float(fol[hit].sum()) + lapse * share)

    def observe(self, obs: Observation) -> float:
        """Update the belief with the visitor's step since the last decision; p(follower)."""
        last = self._last
        if last is not None and obs.time <= last.time:
            self.reset()
            last = None
        if last is not None:
            walker, follower = self.step_likelihoods(
                last.history_xy, obs.visitor_xy, last.robot_xy, obs.robot_xy, last.behavior,
                last.lead_step)
            self.p_follower = update_belief(self.p_follower, walker, follower,
                                            self.params.belief)
            self._lead = float(np.linalg.norm(np.asarray(obs.robot_xy) - last.robot_xy))
        return self.p_follower

    def command(self, obs: Observation) -> Command:
        """Update the belief, then MCTSPlanner.command with it; remember what was seen."""
        self.observe(obs)
        cmd = super().command(obs)
        self.beliefs.append(self.p_follower)
        self.remember(obs, self.behaviors.index(cmd.behavior))
        return cmd

    def remember(self, obs: Observation, behavior: int) -> None:
        """Keep what the next :meth:`observe` judges the visitor's step by: this decision's
        state and the behavior (an index into ``behaviors``) the robot then executed."""
        self._last = _Seen(float(obs.time), np.array(obs.visitor_history_xy, float),
                           np.array(obs.robot_xy, float), int(behavior), self._lead)

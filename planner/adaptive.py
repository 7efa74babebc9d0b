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
from dataclasses import dataclass, replace

import numpy as np

from planner import adaptive_rollouts, rollouts
from planner.cost import TargetPath
from planner.group import focus
from planner.guide import Command, Observation
from planner.layout import _SEGMENT_T
from planner.mcts_guide import GuideSearchModel, MCTSPlanner
from planner.visitor_model import follower_step_probabilities, perceived_quality, update_belief


class AdaptiveSearchModel(GuideSearchModel):
    """The SearchModel of one adaptive decision: :class:`GuideSearchModel` whose simulations
    draw a kind of visitor from the belief and predict walkers with perception."""

    def __init__(self, planner: AdaptivePlanner, cells: tuple[int, ...], robot_xy: np.ndarray,
                 target: TargetPath, *, p_follower: float) -> None:
        super().__init__(planner, cells, robot_xy, target)
        self.p_follower = float(p_follower)

    def action_targets(self, cells: np.ndarray, actions: np.ndarray, *, sight: bool = True
                       ) -> tuple[np.ndarray, np.ndarray]:
        """The spots of the planner's table (:func:`widened_spots`; the simulations read the
        same), usable if also in the visitor's sight (unless ``sight=False``)."""
        p = self.planner
        rm = p.rollout_model
        pos, ok = rm.arc_xy[cells, actions], rm.arc_ok[cells, actions].copy()
        if sight:
            ok &= p.layout.line_of_sight(p.centers[cells], pos)
        return pos, ok

    def kinds(self, B: int, rng: np.random.Generator) -> np.ndarray:
        """Root sampling: whether each of B simulations guides a follower (B,), drawn from
        the belief."""
        return rng.random(B) < self.p_follower

    def simulate(self, paths: np.ndarray, lengths: np.ndarray, max_depth: int,
                 rng: np.random.Generator, *, trace: bool = False
                 ) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray]:
        """GuideSearchModel.simulate with perception and the visitor's kind drawn per
        simulation (planner/adaptive_rollouts.py)."""
        p: AdaptivePlanner = self.planner  # type: ignore[assignment]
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
            self.robot_xy, self.target.points, *p.rollout_model.arrays(),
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


class AdaptivePlanner(MCTSPlanner):
    """``mcts-adaptive``: MCTSPlanner with perception in its model and a belief over the kind of
    visitor (the module's account). Arguments as MCTSPlanner's; its assumptions are
    ``params.visitor_model``, ``params.follower`` and ``params.belief``."""

    def __init__(self, *args, **kwargs) -> None:
        self.p_follower = 0.5
        super().__init__(*args, **kwargs)
        self.reset()

    def reset(self) -> None:
        """Forget the trial: the belief back at its prior (or the assumed kind)."""
        belief = self.params.belief
        fixed = belief.fixed()
        self.p_follower = belief.prior if fixed is None else fixed
        self.beliefs: list[float] = []
        self._last: _Seen | None = None

    rollout_key = "adaptive-rollouts"

    def _rollout_model(self) -> rollouts.RolloutModel:
        """MCTSPlanner's arrays with the spots widened where a behavior has none usable."""
        rm = super()._rollout_model()
        arc_xy, arc_ok = widened_spots(self, rm.arc_xy, rm.arc_ok)
        return replace(rm, arc_xy=arc_xy, arc_ok=arc_ok)

    def _warm_up(self) -> None:
        """The arrays the simulations read besides MCTSPlanner's (built here: the warm-up's
        search is the first to read them), then MCTSPlanner's warm-up."""
        vm, fol = self.params.visitor_model, self.params.follower
        self.gestures = np.array([b.kind != "drive" for b in self.behaviors])
        readable = min(max(1.0 - vm.gesture_onset / self.t_step, 0.0), 1.0)
        self.sense = np.array([math.cos(vm.field_of_view / 2.0), vm.earshot, readable,
                               fol.gap, fol.gain, fol.max_speed * self.t_step, fol.spread,
                               fol.goal_distance])
        self.sight_free = np.ascontiguousarray((self.layout.sight_clearance > 0.0).reshape(-1))
        super()._warm_up()
        dest = self.layout.destination_xy
        self.step_likelihoods(np.repeat(dest[None], self.predictor.params.history + 1, axis=0),
                              dest, dest, dest, 0)

    def search_model(self, cells: tuple[int, ...], robot_xy: np.ndarray, target: TargetPath
                     ) -> GuideSearchModel:
        return AdaptiveSearchModel(self, cells, robot_xy, target, p_follower=self.p_follower)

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
                         behavior: int) -> tuple[float, float]:
        """The likelihoods (walker, follower) of the visitor's step to ``after_xy`` from the
        history ``before_xy`` (l + 1, 2) while the robot went from ``robot_before_xy`` to
        ``robot_after_xy`` executing ``behavior``; each with the belief's lapse (a uniform
        share over the moves)."""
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
        fol = self.follower_step(cur, robot_before_xy, robot_after_xy, mix[0], q, behavior)
        lapse = self.params.belief.lapse
        share = hit.sum() / hit.size
        return ((1 - lapse) * float(mix[0][hit].sum()) + lapse * share,
                (1 - lapse) * float(fol[hit].sum()) + lapse * share)

    def follower_step(self, cur: int, robot_before_xy: np.ndarray, robot_after_xy: np.ndarray,
                      walker: np.ndarray, q: float, behavior: int) -> np.ndarray:
        """A follower's next-move probabilities (n_a,) in cell ``cur`` (the kernel's rule,
        planner/adaptive_rollouts.py): as the walker (``walker``) when it perceives a gesture
        or has the destination in sight within ``goal_distance``, else following the robot
        from ``robot_before_xy`` to ``robot_after_xy``."""
        pr, c, s = self.predictor, self.centers, self.sense
        dest = self.layout.destination_xy
        near = np.linalg.norm(c[cur] - dest) <= s[7] and self.layout.line_of_sight_xy(
            float(c[cur, 0]), float(c[cur, 1]), float(dest[0]), float(dest[1]))
        if near or (self.gestures[behavior] and q > 0.0):
            return walker
        return follower_step_probabilities(cur, c, pr.kernel.offsets, pr.transitions.blocked,
                                           robot_before_xy, robot_after_xy, s[3], s[4], s[5],
                                           s[6])

    def observe(self, obs: Observation) -> float:
        """Update the belief with the visitor's step since the last decision; p(follower)."""
        last = self._last
        if last is not None and obs.time <= last.time:
            self.reset()
            last = None
        if last is not None:
            walker, follower = self.step_likelihoods(
                last.history_xy, obs.visitor_xy, last.robot_xy, obs.robot_xy, last.behavior)
            self.p_follower = update_belief(self.p_follower, walker, follower,
                                            self.params.belief)
        return self.p_follower

    def command(self, obs: Observation) -> Command:
        """Update the belief, then MCTSPlanner.command with it; remember what was seen."""
        obs = focus(self.layout, self.guiding.steps_to_go, obs)  # a group: planner.group
        self.observe(obs)
        cmd = super().command(obs)
        self.beliefs.append(self.p_follower)
        self.remember(obs, self.behaviors.index(cmd.behavior))
        return cmd

    def remember(self, obs: Observation, behavior: int) -> None:
        """Keep what the next :meth:`observe` judges the visitor's step by: this decision's
        state and the behavior (an index into ``behaviors``) the robot then executed."""
        self._last = _Seen(float(obs.time), np.array(obs.visitor_history_xy, float),
                           np.array(obs.robot_xy, float), int(behavior))


WIDENING = ((math.pi / 3, 1.0), (-math.pi / 3, 1.0), (2 * math.pi / 3, 1.0),
            (-2 * math.pi / 3, 1.0), (math.pi, 1.0), (math.pi / 3, 0.7), (-math.pi / 3, 0.7),
            (2 * math.pi / 3, 0.7), (-2 * math.pi / 3, 0.7), (math.pi, 0.7))
"""(rotation of the arc's axis [rad], share of the radius) tried in turn where a behavior has
no usable spot about the visitor's way ahead."""


def widened_spots(planner: MCTSPlanner, arc_xy: np.ndarray, arc_ok: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray]:
    """The spot table (n_cells, n_act, 2) and (n_cells, n_act) with, for every cell and
    behavior that has no usable spot on its arc (the way ahead ends at a wall, or the arc lies
    around the destination's view point that the robot keeps free), the arc turned about the
    visitor (to the side first, then behind it, then closer): the first turn with a usable
    spot replaces the arc.

    Why: ``mcts`` holds its position where no spot is usable. Near the destination, that is
    often where it stands between the visitor and the board, and a visitor that keeps its
    distance from the robot cannot pass; with a follower that waits for a robot that waits,
    both stand still (measured: mcts-adaptive before this, scene2 seed 11, the follower,
    physics: 23 s held 1 m from the visitor). Turned, the arc offers spots out of its way.
    """
    L = planner.layout
    arc_xy, arc_ok = arc_xy.copy(), arc_ok.copy()
    n_off = planner.offsets.size
    centre = n_off // 2
    v = planner.centers
    for beh in range(len(planner.behaviors)):
        cols = slice(beh * n_off, (beh + 1) * n_off)
        need = np.flatnonzero(~arc_ok[:, cols].any(axis=1))
        mid = arc_xy[need, beh * n_off + centre]
        axis = np.arctan2(mid[:, 1] - v[need, 1], mid[:, 0] - v[need, 0])
        for turn, share in WIDENING:
            if not need.size:
                break
            ang = axis[:, None] + turn + planner.offsets[None]
            r = planner.radius[beh] * share
            pos = v[need, None] + r * np.stack([np.cos(ang), np.sin(ang)], axis=-1)
            flat = pos.reshape(-1, 2)
            ok = L.inside_hall(flat) & (L.lookup(L.clearance, flat) > planner.clear[beh])
            ok &= np.linalg.norm(flat - L.destination_xy, axis=1) >= planner.keep_free
            ok = ok.reshape(pos.shape[:2])
            got = ok.any(axis=1)
            arc_xy[need[got], cols] = pos[got]
            arc_ok[need[got], cols] = ok[got]
            need, axis = need[~got], axis[~got]
    return arc_xy, arc_ok

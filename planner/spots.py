"""Spots where the paper's arc has none: the arc turned about the visitor.

``mcts`` (planner/mcts_guide.py) offers each behavior the spots of its arc about the visitor's
way ahead, and where none is usable (the way ahead ends at a wall, or the arc lies around the
destination's view point that the robot keeps free) it holds its position. Near the
destination that is often where it stands between the visitor and the board, and a visitor
that keeps its distance from the robot cannot pass: with a follower that waits for a robot that
waits, both stand still (measured: mcts-adaptive before this rule, scene2 seed 11, the
follower, physics: 23 s held 1 m from the visitor; mcts-leading, scene2 seed 11 and scene3
seed 16: 67 s and 76 s). :class:`WidenedMCTSPlanner` turns the arc there (to the side first,
then behind the visitor, then closer), so that every free cell has a usable spot out of its
way. ``mcts`` keeps the paper's rule; mcts-beckoning, mcts-leading and mcts-adaptive use this
one.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from planner import rollouts
from planner.mcts_guide import GuideSearchModel, MCTSPlanner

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

    Why: the module's account.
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


class WidenedSearchModel(GuideSearchModel):
    """GuideSearchModel whose actions' spots are the planner's widened table (the
    simulations read the same)."""

    def action_targets(self, cells: np.ndarray, actions: np.ndarray, *, sight: bool = True
                       ) -> tuple[np.ndarray, np.ndarray]:
        """The spots of the planner's table (:func:`widened_spots`), usable if also in the
        visitor's sight (unless ``sight=False``)."""
        p = self.planner
        rm = p.rollout_model
        pos, ok = rm.arc_xy[cells, actions], rm.arc_ok[cells, actions].copy()
        if sight:
            ok &= p.layout.line_of_sight(p.centers[cells], pos)
        return pos, ok


class WidenedMCTSPlanner(MCTSPlanner):
    """MCTSPlanner with the arc turned about the visitor where a behavior has no usable spot
    (the module's account); arguments as MCTSPlanner's."""

    rollout_key = "widened-rollouts"

    def _rollout_model(self) -> rollouts.RolloutModel:
        """MCTSPlanner's arrays with the spots widened where a behavior has none usable."""
        rm = super()._rollout_model()
        arc_xy, arc_ok = widened_spots(self, rm.arc_xy, rm.arc_ok)
        return replace(rm, arc_xy=arc_xy, arc_ok=arc_ok)

    def search_model(self, cells: tuple[int, ...], robot_xy: np.ndarray, target
                     ) -> GuideSearchModel:
        return WidenedSearchModel(self, cells, robot_xy, target)

"""``mcts-adaptive`` guiding a group: the search's simulations predict every member
(planner/group_rollouts.py) and cost each member's steps.

At a decision with other members in sight (``Observation.members_history_xy``) the planner
builds a planner.group.GroupState: every member's recent cells, its target path, and the member
the robot's spots are about (the one with the most steps to go, planner.group.last_member:
leading at its pace is waiting for it). Its search model's simulations (:func:`simulate`) move
all members. A lone visitor never reaches this
module.
"""

from __future__ import annotations

import numpy as np

from planner.group import GroupState
from planner.group_rollouts import _SEGMENT_T, simulate_group


def simulate(model, paths: np.ndarray, lengths: np.ndarray, max_depth: int,
             rng: np.random.Generator, *, trace: bool = False
             ) -> np.ndarray | tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The adaptive search model's (planner.adaptive.AdaptiveSearchModel, its ``group`` set)
    simulations of every member (planner/group_rollouts.py): the mean of their costs; the
    trace is the anchor member's, whose cells are the model's root."""
    p = model.p
    g: GroupState = model.group
    B = len(paths)
    behaviors = rng.integers(len(p.behaviors), size=(B, max_depth))
    uniforms = rng.random((B, len(g.cells), max_depth))
    follower = model.kinds(B, rng)
    paths = np.ascontiguousarray(np.asarray(paths, np.int64)[:, :max_depth])
    cost = np.zeros(B)
    if trace:
        shape = (B, max_depth, 2)
        robot_tr, visitor_tr = np.full(shape, np.nan), np.full(shape, np.nan)
    else:
        robot_tr = visitor_tr = np.full((1, 1, 2), np.nan)
    simulate_group(
        paths, np.asarray(lengths, np.int64), behaviors, uniforms, follower, g.cells, g.anchor,
        model.robot_xy, g.targets, g.n_goals, *p.rollout_model.arrays(), p.gestures, p.sense,
        p.sight_free, _SEGMENT_T, cost, trace, robot_tr, visitor_tr)
    if trace:
        return cost, robot_tr, visitor_tr
    return cost

"""``mcts-adaptive`` guiding a group: the search's simulations predict every member
(planner/group_rollouts.py) and cost each member's steps.

At a decision with other members in sight (``Observation.members_history_xy``) the planner
builds a planner.group.GroupState: every member's recent cells, its target path, and the member
the robot's spots are about (the one with the most steps to go, planner.group.last_member:
leading at its pace is waiting for it). Its search model's simulations (:func:`simulate`) move
all members (planner.group.member_steps: the others for their first steps, then with the
member planned for). A lone visitor never reaches this
module.
"""

from __future__ import annotations

import numpy as np

from planner.group import GroupState
from planner.group_rollouts import _SEGMENT_T, simulate_group


def simulate(model, paths: np.ndarray, lengths: np.ndarray, behaviors: np.ndarray,
             follower: np.ndarray, pairs: np.ndarray, rng: np.random.Generator,
             cost: np.ndarray, trace: bool, robot_tr: np.ndarray, visitor_tr: np.ndarray
             ) -> None:
    """The adaptive search model's (planner.adaptive.AdaptiveSearchModel, its ``group`` set)
    simulations of every member (planner/group_rollouts.py: the members beside the anchor for
    ``planner.group.member_steps`` steps, then walking on with it), with its simulations'
    behaviors,
    kinds and follower pairs and a draw per member and step from ``rng``: into ``cost`` the
    mean of the members' costs; the trace is the anchor member's, whose cells are the
    model's root."""
    p = model.planner
    g: GroupState = model.group
    uniforms = rng.random((len(paths), len(g.cells), paths.shape[1]))
    simulate_group(
        paths, np.asarray(lengths, np.int64), behaviors, uniforms, follower, pairs,
        model.lead_xy, p.shown, g.cells, g.anchor, p.params.group.member_steps,
        model.robot_xy, g.targets, g.n_goals,
        *p.rollout_model.arrays(), p.gestures, p.shows, p.sense, p.sight_free,
        p.layout.sight_room, _SEGMENT_T,
        cost, trace, robot_tr, visitor_tr)

"""Guiding a group: which member a guide plans for.

A guide that takes groups (apf, mcts-adaptive) sees the other members' recent positions in
``Observation.members_history_xy``; it plans for the member that has the farthest still to
walk (the most grid steps to the destination on the visitor's shortest paths): the one a
group loses first. Leading at that member's pace is how the robot waits for a member left
behind (SPENCER waits until the group is complete, Triebel et al. 2016); the others, who
keep together with it, are ahead of it on the way.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from planner.guide import Observation
from planner.layout import Layout


def members_of(obs: Observation) -> np.ndarray:
    """(n, l + 1, 2) every member's recent positions, member 0 (the guided visitor) first."""
    own = np.asarray(obs.visitor_history_xy, float)[None]
    others = obs.members_history_xy
    if others is None:
        return own
    return np.concatenate([own, np.asarray(others, float).reshape(-1, *own.shape[1:])])


def last_member(layout: Layout, steps_to_go: np.ndarray, obs: Observation) -> int:
    """The member with the most steps to go (the first such: member 0 on a tie)."""
    now = members_of(obs)[:, -1]
    steps = np.asarray(steps_to_go, float)[layout.to_cell(now)]
    steps = np.where(np.isfinite(steps), steps, -np.inf)
    return int(np.argmax(steps))


def focus(layout: Layout, steps_to_go: np.ndarray, obs: Observation) -> Observation:
    """``obs`` as a one-visitor guide plans for it: the last member as the visitor (``obs``
    itself for a visitor guided alone)."""
    if obs.members_history_xy is None:
        return obs
    j = last_member(layout, steps_to_go, obs)
    if j == 0:
        return obs
    return dataclasses.replace(obs, visitor_history_xy=members_of(obs)[j])

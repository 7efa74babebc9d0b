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
from dataclasses import dataclass

import numpy as np

from planner.group_rollouts import warm_up
from planner.guide import Observation
from planner.layout import Layout
from planner.params import Checked, param


@dataclass(frozen=True)
class GroupModelParams(Checked):
    """How ``mcts-adaptive``'s simulations predict a group (``planner.group.*``).

    Attributes:
        member_steps: k >= 1 (the default 5): each simulation predicts the member the robot's
            spots are about (the one with the most steps to go) to the search's depth and
            every other member, each with its own draws and perception, for its first k steps
            of t_per_step; then that member walks on with the group, its offset from that
            member after its k steps kept (the group forces keep a group together: Moussaid
            et al. 2010), charged its own C_final and discomfort there and arriving with it
            (planner/group_rollouts.py). 5 steps is about the 4.8 s over which pedestrian
            trajectory predictions are made and judged (Alahi et al., "Social LSTM", CVPR
            2016). 0: every member is predicted to the depth (about twice the search's cost
            with five; measured against k = 5 in docs/groups.md).
    """

    member_steps: int = param(5, 0, 200)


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


@dataclass(frozen=True)
class GroupState:
    """What one decision knows of the group.

    Attributes:
        cells: (M, l + 1) every member's recent cells, oldest first, member 0 first.
        anchor: the member the robot's spots are about.
        targets: (M, n, 2) each member's target path, padded with its last point.
        n_goals: (M,) each member's path steps (its points are ``targets[j, :n_goals[j] + 1]``).
    """

    cells: np.ndarray
    anchor: int
    targets: np.ndarray
    n_goals: np.ndarray


def warm_group(planner) -> None:
    """Compile (or load from numba's cache) the group's simulations for ``planner``
    (planner.group_rollouts.warm_up), once per planner: a trial that guides a group calls it
    before its clock starts (guide_sim.trial.guides), as a planner compiles its own kernels
    when it is built, so that no trial's wall time nor decision's latency pays for it."""
    if not getattr(planner, "group_warm", False):
        warm_up(planner)
        planner.group_warm = True


def group_state(planner, obs: Observation) -> GroupState | None:
    """The group's state at this decision (None for a visitor guided alone); the group's
    simulations compiled first if nobody did (:func:`warm_group`)."""
    if obs.members_history_xy is None:
        return None
    warm_group(planner)
    members = members_of(obs)
    l = planner.predictor.params.history
    if members.shape[1] < l + 1:
        pad = np.repeat(members[:, :1], l + 1 - members.shape[1], axis=1)
        members = np.concatenate([pad, members], axis=1)
    members = members[:, -(l + 1):]
    cells = planner.predictor.snap(planner.layout.to_cell(members.reshape(-1, 2)))
    paths = [planner.guiding.target_path(m[-1], planner.spacing).points for m in members]
    n = max(len(p) for p in paths)
    targets = np.stack([np.vstack([p, np.repeat(p[-1:], n - len(p), axis=0)]) for p in paths])
    return GroupState(np.asarray(cells, np.int64).reshape(len(members), l + 1),
                      last_member(planner.layout, planner.guiding.steps_to_go, obs),
                      np.ascontiguousarray(targets, float),
                      np.array([len(p) - 1 for p in paths], np.int64))

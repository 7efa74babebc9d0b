"""The Guide protocol: what the closed loop hands a guide each step and what it gets back."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

import numpy as np

from planner.behaviors import Behavior


@dataclass(frozen=True)
class Observation:
    """The measured state at a decision step.

    Attributes:
        time: Simulated time [s].
        visitor_history_xy: (l + 1, 2) visitor positions at the last l + 1 decision steps
            [m], oldest first, the last one now.
        robot_xy: (2,) robot base position [m].
        seed: Seed for this decision's randomness (derived from the trial seed and step).
        members_history_xy: (m, l + 1, 2) the other members' positions at the same steps
            when a group is guided (planner.group); None: the visitor is guided alone.
    """

    time: float
    visitor_history_xy: np.ndarray
    robot_xy: np.ndarray
    seed: int
    members_history_xy: np.ndarray | None = None

    @property
    def visitor_xy(self) -> np.ndarray:
        return self.visitor_history_xy[-1]


@dataclass(frozen=True)
class PlanSummary:
    """What a searching guide expected when it decided, for display and statistics.

    Attributes:
        behaviors: Behavior names along the planned sequence.
        robot_path: (d, 2) planned robot positions [m].
        visitor_path: (d, 2) predicted visitor positions [m].
        expected_cost: The plan's expected cost (the paper's C_final for MCTS).
        target_path: (n, 2) the target human path the cost was measured against [m].
        iterations: Search iterations spent on the decision.
        time_capped: The search stopped at its time budget before its iteration budget.
        visitor_type_belief: p(follower), the belief over the kind of visitor the search
            sampled from (None: the guide keeps no belief).
    """

    behaviors: tuple[str, ...]
    robot_path: np.ndarray
    visitor_path: np.ndarray
    expected_cost: float
    target_path: np.ndarray
    iterations: int
    time_capped: bool
    visitor_type_belief: float | None = None


@dataclass(frozen=True)
class Command:
    """A guide's decision for the next step.

    Attributes:
        behavior: The behavior to execute.
        target_xy: (2,) where the base should be at the end of the step [m].
        point_at_xy: (2,) what a gesture points at [m] (None: nothing to show); the
            executor of a kind that does not gesture (``drive``) ignores it.
        utterance: What the robot says while it gestures (None: silence); a kind that does
            not gesture stays silent.
        plan: What a searching guide expected (None for reactive guides).
    """

    behavior: Behavior
    target_xy: np.ndarray
    point_at_xy: np.ndarray | None = None
    utterance: str | None = None
    plan: PlanSummary | None = None


class Guide(Protocol):
    """A guiding policy: observe the state, command a behavior and a base target.

    ``command`` is called once per decision period with the measured state; it must be
    deterministic given ``obs`` (its randomness seeded from ``obs.seed``).
    """

    name: str

    def command(self, obs: Observation) -> Command: ...

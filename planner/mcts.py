"""Monte Carlo Tree Search over an abstract model (section III-A, mctx-style: model passed in).

Selection scores children by ``-mean(C) + c * sqrt(ln N / n_i)`` and visits unvisited children
first (the first one, as the paper says). Expansion asks the model for all children of a
node at once. Simulation asks the model for batched random rollouts from many leaves in one
call; the leaves of a batch are picked one after another with *virtual visits* (a pending
visit counts in n_i and N), so one batch spreads over distinct unvisited children. Backup adds
each simulation's cumulative cost (tree part + rollout part) to every node on its path.

The search is anytime: it stops at the iteration budget or the time budget, whichever comes
first. With the iteration budget binding, a seed fixes the result.
"""

from __future__ import annotations

import math
import time
from collections.abc import Hashable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np


@dataclass(frozen=True)
class Child:
    """One child proposed by the model's expansion.

    Attributes:
        action: What leads to it (returned in plans).
        state: Model state of the child.
        step_cost: Cost incurred by the step parent -> child.
        terminal: No further steps (arrived).
    """

    action: Hashable
    state: Any
    step_cost: float
    terminal: bool


class SearchModel(Protocol):
    """What MCTS needs to know about the problem."""

    def expand(self, state: Any, depth: int, rng: np.random.Generator) -> Sequence[Child]:
        """All children of ``state`` at tree depth ``depth``."""

    def rollout(
        self, states: Sequence[Any], depths: np.ndarray, max_depth: int, rng: np.random.Generator
    ) -> np.ndarray:
        """Cost-to-go (len(states),) of one random rollout from each state, to ``max_depth``."""

    def leaf_cost(self, state: Any, depth: int) -> float:
        """Cost-to-go of a non-terminal node at ``max_depth`` (0 if none is modelled)."""


class Node:
    """A search-tree node; ``total`` sums the cumulative costs of simulations through it."""

    __slots__ = ("action", "children", "cost_so_far", "depth", "n", "parent", "state",
                 "terminal", "total", "virtual")

    def __init__(self, state: Any, *, parent: Node | None = None, action: Hashable = None,
                 depth: int = 0, cost_so_far: float = 0.0, terminal: bool = False) -> None:
        self.state, self.parent, self.action = state, parent, action
        self.depth, self.cost_so_far, self.terminal = depth, cost_so_far, terminal
        self.children: list[Node] | None = None
        self.n = 0
        self.virtual = 0
        self.total = 0.0

    @property
    def mean_cost(self) -> float:
        return self.total / self.n if self.n else math.nan


@dataclass(frozen=True)
class SearchStats:
    """How a search went.

    Attributes:
        iterations: Simulations backed up.
        max_depth: Deepest tree node reached.
        wall_time: Seconds spent.
        time_capped: The time budget stopped the search before the iteration budget.
    """

    iterations: int
    max_depth: int
    wall_time: float
    time_capped: bool


def select_child(node: Node, c: float) -> Node:
    """UCB choice; the first unvisited child (counting pending visits) wins outright."""
    assert node.children
    N = node.n + node.virtual
    fallback = node.mean_cost if node.n else 0.0
    best, best_score = node.children[0], -math.inf
    log_n = math.log(max(N, 1))
    for ch in node.children:
        n_i = ch.n + ch.virtual
        if n_i == 0:
            return ch
        mean = ch.total / ch.n if ch.n else fallback
        score = -mean + c * math.sqrt(log_n / n_i)
        if score > best_score:
            best, best_score = ch, score
    return best


def search(
    model: SearchModel,
    root_state: Any,
    *,
    rng: np.random.Generator,
    iterations: int,
    time_budget: float | None = None,
    max_depth: int = 12,
    c: float = 1.0,
    batch: int = 16,
) -> tuple[Node, SearchStats]:
    """Run MCTS from ``root_state``; return the root (with its tree) and stats."""
    start = time.perf_counter()
    root = Node(root_state)
    done, deepest, capped = 0, 0, False
    while done < iterations:
        if time_budget is not None and time.perf_counter() - start >= time_budget:
            capped = True
            break
        leaves: list[Node] = []
        finished: list[tuple[Node, float]] = []
        for _ in range(min(batch, iterations - done)):
            leaf = _descend(model, root, c, max_depth, rng)
            deepest = max(deepest, leaf.depth)
            _add_virtual(leaf, +1)
            if leaf.terminal:
                finished.append((leaf, leaf.cost_so_far))
            elif leaf.depth >= max_depth:
                finished.append((leaf, leaf.cost_so_far + model.leaf_cost(leaf.state,
                                                                          leaf.depth)))
            else:
                leaves.append(leaf)
        if leaves:
            depths = np.array([lf.depth for lf in leaves])
            togo = model.rollout([lf.state for lf in leaves], depths, max_depth, rng)
            finished += [(lf, lf.cost_so_far + float(t)) for lf, t in zip(leaves, togo,
                                                                           strict=True)]
        for leaf, total in finished:
            _add_virtual(leaf, -1)
            _backup(leaf, total)
        done += len(finished)
    return root, SearchStats(done, deepest, time.perf_counter() - start, capped)


def _descend(model: SearchModel, root: Node, c: float, max_depth: int,
             rng: np.random.Generator) -> Node:
    node = root
    while True:
        if node.terminal or node.depth >= max_depth:
            return node
        if node.children is None:
            if node is not root and node.n + node.virtual == 0:
                return node  # a fresh leaf: simulate from it
            node.children = [
                Node(ch.state, parent=node, action=ch.action, depth=node.depth + 1,
                     cost_so_far=node.cost_so_far + ch.step_cost, terminal=ch.terminal)
                for ch in model.expand(node.state, node.depth, rng)
            ]
            if not node.children:
                node.terminal = True
                return node
        node = select_child(node, c)


def _add_virtual(node: Node | None, k: int) -> None:
    while node is not None:
        node.virtual += k
        node = node.parent


def _backup(node: Node | None, total: float) -> None:
    while node is not None:
        node.n += 1
        node.total += total
        node = node.parent


def best_child(node: Node) -> Node | None:
    """Most visited child; ties go to the lower mean cost."""
    if not node.children:
        return None
    visited = [ch for ch in node.children if ch.n > 0]
    if not visited:
        return None
    return min(visited, key=lambda ch: (-ch.n, ch.mean_cost))


def principal_variation(root: Node) -> list[Node]:
    """The best sequence: most visited children from the root down."""
    seq = []
    node = best_child(root)
    while node is not None:
        seq.append(node)
        node = best_child(node)
    return seq

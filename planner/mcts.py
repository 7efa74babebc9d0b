"""Open-loop Monte Carlo Tree Search over action sequences (section III-A; mctx-style API).

The visitor is stochastic, so a tree node is an *action sequence* from the root and every
simulation re-samples the visitor along it: a node's mean cost estimates the expected C_final
of its sequence, not the luck of one sampled visitor state.

Selection scores children by ``-mean(C) + c * sqrt(ln N / n_i)`` and takes the first unvisited
child outright (as the paper says). A leaf is expanded with all its actions at once. The
leaves of a batch are picked one after another with *virtual visits* (a pending visit counts
in n_i and N), so one batch spreads over distinct unvisited children; the model then
simulates all of them in one vectorised call: their tree actions first, a random rollout after,
until arrival or the depth limit. Backup adds each simulation's cumulative cost to every node
on its path.

The search is anytime: it stops at the iteration budget or the time budget, whichever comes
first. With the iteration budget binding, a seed fixes the result.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numpy as np


class SearchModel(Protocol):
    """What the search needs to know about the problem."""

    n_actions: int
    """Actions 0 .. n_actions - 1 exist below the root."""

    def root_actions(self) -> Sequence[int]:
        """The actions usable at the root."""

    def simulate(self, paths: Sequence[tuple[int, ...]], max_depth: int,
                 rng: np.random.Generator) -> np.ndarray:
        """Cumulative cost (len(paths),) of one simulation per path: the path's actions, then a
        random rollout, until the task ends or ``max_depth`` steps."""


class Node:
    """A node = the action sequence from the root; ``total`` sums simulation costs through it."""

    __slots__ = ("action", "children", "depth", "n", "parent", "total", "virtual")

    def __init__(self, action: int = -1, parent: Node | None = None, depth: int = 0) -> None:
        self.action, self.parent, self.depth = action, parent, depth
        self.children: list[Node] | None = None
        self.n = 0
        self.virtual = 0
        self.total = 0.0

    @property
    def mean_cost(self) -> float:
        return self.total / self.n if self.n else math.nan

    def path(self) -> tuple[int, ...]:
        """Actions from the root down to this node."""
        acts = []
        node: Node | None = self
        while node is not None and node.parent is not None:
            acts.append(node.action)
            node = node.parent
        return tuple(reversed(acts))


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
    """UCB choice; the first unvisited child (counting pending visits) wins outright.

    Mean costs enter the score min-max normalised over the siblings (as mctx's
    ``qtransform_by_min_max``), so that c = 1 balances exploration against costs of any scale
    (C_final runs into the tens here: C_0 = 10 per step in an avoid area).
    """
    assert node.children
    log_n = math.log(max(node.n + node.virtual, 1))
    fallback = node.mean_cost if node.n else 0.0
    means = []
    for ch in node.children:
        if ch.n + ch.virtual == 0:
            return ch
        means.append(ch.total / ch.n if ch.n else fallback)
    lo, hi = min(means), max(means)
    span = hi - lo if hi > lo else 1.0
    best, best_score = node.children[0], -math.inf
    for ch, mean in zip(node.children, means, strict=True):
        score = -(mean - lo) / span + c * math.sqrt(log_n / (ch.n + ch.virtual))
        if score > best_score:
            best, best_score = ch, score
    return best


def search(
    model: SearchModel,
    *,
    rng: np.random.Generator,
    iterations: int,
    time_budget: float | None = None,
    max_depth: int = 12,
    c: float = 1.0,
    batch: int = 16,
) -> tuple[Node, SearchStats]:
    """Run MCTS; return the root (with its tree) and stats."""
    start = time.perf_counter()
    root = Node()
    root.children = [Node(a, root, 1) for a in model.root_actions()]
    done, deepest, capped = 0, 0, False
    if not root.children:
        return root, SearchStats(0, 0, 0.0, False)
    last_batch = 0.0
    while done < iterations:
        # Stop before a batch that would overrun the time budget (estimated by the last one).
        if time_budget is not None and time.perf_counter() - start + last_batch >= time_budget:
            capped = True
            break
        batch_start = time.perf_counter()
        leaves = []
        for _ in range(min(batch, iterations - done)):
            leaf = _descend(model, root, c, max_depth)
            deepest = max(deepest, leaf.depth)
            _add(leaf, virtual=+1)
            leaves.append(leaf)
        costs = model.simulate([lf.path() for lf in leaves], max_depth, rng)
        for leaf, cost in zip(leaves, costs, strict=True):
            _add(leaf, virtual=-1)
            _backup(leaf, float(cost))
        done += len(leaves)
        last_batch = time.perf_counter() - batch_start
    return root, SearchStats(done, deepest, time.perf_counter() - start, capped)


def _descend(model: SearchModel, root: Node, c: float, max_depth: int) -> Node:
    node = select_child(root, c)
    while node.depth < max_depth:
        if node.children is None:
            if node.n + node.virtual == 0:
                return node  # a fresh leaf: simulate from it
            node.children = [Node(a, node, node.depth + 1) for a in range(model.n_actions)]
        node = select_child(node, c)
    return node


def _add(node: Node | None, *, virtual: int) -> None:
    while node is not None:
        node.virtual += virtual
        node = node.parent


def _backup(node: Node | None, total: float) -> None:
    while node is not None:
        node.n += 1
        node.total += total
        node = node.parent


def best_child(node: Node) -> Node | None:
    """Most visited child; ties go to the lower mean cost."""
    visited = [ch for ch in node.children or () if ch.n > 0]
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

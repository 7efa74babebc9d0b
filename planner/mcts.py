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

The tree lives in flat arrays (parent, action, children block, visits, pending visits, total
cost) and selection and backup are compiled with numba: the bookkeeping costs about a
microsecond per iteration instead of tens in Python objects. ``Node`` is a read-only view.

The search is anytime: it stops at the iteration budget or the time budget, whichever comes
first. With the iteration budget binding, a seed fixes the result.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Protocol

import numba
import numpy as np


class SearchModel(Protocol):
    """What the search needs to know about the problem."""

    n_actions: int
    """Actions 0 .. n_actions - 1 exist below the root."""

    def root_actions(self) -> Sequence[int]:
        """The actions usable at the root."""

    def simulate(self, paths: np.ndarray, lengths: np.ndarray, max_depth: int,
                 rng: np.random.Generator) -> np.ndarray:
        """Cumulative cost (B,) of one simulation per path: the path's actions (row b of the
        (B, max_depth) ``paths``, its first ``lengths[b]`` entries), then a random rollout,
        until the task ends or ``max_depth`` steps."""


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


class Tree:
    """The search tree in flat arrays; node 0 is the root, children occupy one block each."""

    def __init__(self, capacity: int, root_actions: Sequence[int]) -> None:
        k = len(root_actions)
        capacity = max(capacity, k + 1)
        self.parent = np.full(capacity, -1, np.int64)
        self.action = np.full(capacity, -1, np.int64)
        self.depth = np.zeros(capacity, np.int64)
        self.first_child = np.full(capacity, -1, np.int64)
        self.n_children = np.zeros(capacity, np.int64)
        self.n = np.zeros(capacity, np.int64)
        self.virtual = np.zeros(capacity, np.int64)
        self.total = np.zeros(capacity, np.float64)
        self.size = np.array([1 + k], np.int64)
        if k:
            self.first_child[0], self.n_children[0] = 1, k
            self.parent[1:1 + k] = 0
            self.action[1:1 + k] = np.asarray(root_actions, np.int64)
            self.depth[1:1 + k] = 1

    def arrays(self) -> tuple[np.ndarray, ...]:
        return (self.parent, self.action, self.depth, self.first_child, self.n_children,
                self.n, self.virtual, self.total, self.size)

    def reserve(self, nodes: int) -> None:
        """Make room for ``nodes`` more nodes (capacity doubles as the tree grows)."""
        need = int(self.size[0]) + nodes
        cap = self.parent.shape[0]
        if need <= cap:
            return
        new = max(need, 2 * cap)
        fill = {"parent": -1, "action": -1, "depth": 0, "first_child": -1, "n_children": 0,
                "n": 0, "virtual": 0, "total": 0.0}
        for name, value in fill.items():
            old = getattr(self, name)
            grown = np.full(new, value, old.dtype)
            grown[:cap] = old
            setattr(self, name, grown)

    def node(self, i: int = 0) -> Node:
        return Node(self, i)


class Node:
    """A read-only view of one tree node: the action sequence from the root to it."""

    __slots__ = ("index", "tree")

    def __init__(self, tree: Tree, index: int) -> None:
        self.tree, self.index = tree, index

    @property
    def action(self) -> int:
        return int(self.tree.action[self.index])

    @property
    def depth(self) -> int:
        return int(self.tree.depth[self.index])

    @property
    def n(self) -> int:
        return int(self.tree.n[self.index])

    @property
    def total(self) -> float:
        return float(self.tree.total[self.index])

    @property
    def mean_cost(self) -> float:
        return self.total / self.n if self.n else math.nan

    @property
    def children(self) -> list[Node] | None:
        first = int(self.tree.first_child[self.index])
        if first < 0:
            return None
        return [Node(self.tree, first + k)
                for k in range(int(self.tree.n_children[self.index]))]

    def path(self) -> tuple[int, ...]:
        """Actions from the root down to this node."""
        acts = []
        i = self.index
        while i > 0:
            acts.append(int(self.tree.action[i]))
            i = int(self.tree.parent[i])
        return tuple(reversed(acts))


@numba.njit(cache=True)
def _select_child(node, c, first_child, n_children, n, virtual, total):  # pragma: no cover
    """UCB choice; the first unvisited child (counting pending visits) wins outright.

    Mean costs enter the score min-max normalised over the siblings (as mctx's
    ``qtransform_by_min_max``), so that c = 1 balances exploration against costs of any scale.
    """
    first, k = first_child[node], n_children[node]
    log_n = math.log(max(n[node] + virtual[node], 1))
    fallback = total[node] / n[node] if n[node] else 0.0
    lo, hi = math.inf, -math.inf
    for ch in range(first, first + k):
        if n[ch] + virtual[ch] == 0:
            return ch
        mean = total[ch] / n[ch] if n[ch] else fallback
        lo = min(lo, mean)
        hi = max(hi, mean)
    span = hi - lo if hi > lo else 1.0
    best, best_score = first, -math.inf
    for ch in range(first, first + k):
        mean = total[ch] / n[ch] if n[ch] else fallback
        score = -(mean - lo) / span + c * math.sqrt(log_n / (n[ch] + virtual[ch]))
        if score > best_score:
            best, best_score = ch, score
    return best


@numba.njit(cache=True)
def _select_leaves(parent, action, depth, first_child, n_children, n, virtual, total, size,
                   n_actions, count, c, max_depth, leaves, paths, lengths):  # pragma: no cover
    """Descend ``count`` times, adding a pending visit along each path; fill the leaves, their
    action sequences (padded with -1) and lengths. Returns the deepest depth reached."""
    capacity = parent.shape[0]
    deepest = 0
    for b in range(count):
        node = _select_child(0, c, first_child, n_children, n, virtual, total)
        while depth[node] < max_depth:
            if first_child[node] < 0:
                if n[node] + virtual[node] == 0 or size[0] + n_actions > capacity:
                    break  # a fresh leaf (or the tree is full): simulate from it
                k = size[0]
                first_child[node], n_children[node] = k, n_actions
                for a in range(n_actions):
                    parent[k + a], action[k + a] = node, a
                    depth[k + a] = depth[node] + 1
                size[0] = k + n_actions
            node = _select_child(node, c, first_child, n_children, n, virtual, total)
        leaves[b] = node
        d = depth[node]
        deepest = max(deepest, d)
        lengths[b] = d
        paths[b, :] = -1
        i = node
        while i > 0:
            d -= 1
            paths[b, d] = action[i]
            virtual[i] += 1
            i = parent[i]
        virtual[0] += 1
    return deepest


@numba.njit(cache=True)
def _backup(parent, n, virtual, total, leaves, costs, count):  # pragma: no cover
    """Replace each pending visit by a real one carrying its simulation's cost."""
    for b in range(count):
        i = leaves[b]
        while i >= 0:
            virtual[i] -= 1
            n[i] += 1
            total[i] += costs[b]
            i = parent[i]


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
    """Run MCTS; return the root (a view of the tree) and stats."""
    start = time.perf_counter()
    roots = [int(a) for a in model.root_actions()]
    tree = Tree(min(iterations + batch, 4096) * model.n_actions + len(roots) + 1, roots)
    root = tree.node(0)
    if not roots:
        return root, SearchStats(0, 0, 0.0, False)
    done, deepest, capped = 0, 0, False
    leaves = np.zeros(batch, np.int64)
    paths = np.full((batch, max_depth), -1, np.int64)
    lengths = np.zeros(batch, np.int64)
    last_batch = 0.0
    while done < iterations:
        # Stop before a batch that would overrun the time budget (estimated by the last one).
        if time_budget is not None and time.perf_counter() - start + last_batch >= time_budget:
            capped = True
            break
        batch_start = time.perf_counter()
        count = min(batch, iterations - done)
        tree.reserve(count * model.n_actions)
        arrays = tree.arrays()
        deepest = max(deepest, _select_leaves(*arrays, model.n_actions, count, float(c),
                                              max_depth, leaves, paths, lengths))
        costs = np.asarray(model.simulate(paths[:count], lengths[:count], max_depth, rng),
                           dtype=np.float64)
        _backup(tree.parent, tree.n, tree.virtual, tree.total, leaves, costs, count)
        done += count
        last_batch = time.perf_counter() - batch_start
    return root, SearchStats(done, deepest, time.perf_counter() - start, capped)


@numba.njit(cache=True)
def _best_child(node, first_child, n_children, n, total):  # pragma: no cover
    """Index of the most visited child of ``node`` (ties: the lower mean cost, then the first);
    -1 if none is visited."""
    first = first_child[node]
    best, best_n, best_mean = -1, 0, 0.0
    if first < 0:
        return best
    for ch in range(first, first + n_children[node]):
        if n[ch] > 0:
            mean = total[ch] / n[ch]
            if best < 0 or n[ch] > best_n or (n[ch] == best_n and mean < best_mean):
                best, best_n, best_mean = ch, n[ch], mean
    return best


def best_child(node: Node) -> Node | None:
    """Most visited child; ties go to the lower mean cost."""
    t = node.tree
    i = _best_child(node.index, t.first_child, t.n_children, t.n, t.total)
    return Node(t, int(i)) if i >= 0 else None


def principal_variation(root: Node) -> list[Node]:
    """The best sequence: most visited children from the root down."""
    t = root.tree
    seq = []
    i = _best_child(root.index, t.first_child, t.n_children, t.n, t.total)
    while i >= 0:
        seq.append(Node(t, int(i)))
        i = _best_child(i, t.first_child, t.n_children, t.n, t.total)
    return seq

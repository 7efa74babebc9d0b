"""The report's statistics: Wilson and bootstrap intervals, the entries of Tables I-III and of
the other metric tables per (scene, planner), paired differences against the baseline, and a
sweep factor's main effects.

Deterministic: every bootstrap uses a fixed seed, so the same trials give the same numbers.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from statistics import NormalDist
from typing import Any

import numpy as np

from guide_sim.study.grouping import SweepCell, planner_order, sort_key
from guide_sim.study.records import (
    CONTACT_METRICS,
    COST_METRICS,
    PAPER_METRICS,
    SOCIAL_METRICS,
    SWEEP_METRICS,
    TrialRecord,
)

CONFIDENCE = 0.95
BOOTSTRAP_RESAMPLES = 2000
BOOTSTRAP_SEED = 20240601
"""Fixed so that tables.md is the same every time it is written from the same trials."""
BASELINE = "apf"
"""Paired differences are reported as (planner - BASELINE) per seed."""

VARIANT_BASELINE = "mcts"
"""Each MCTS variant (``mcts-...``: fewer or more behaviors) is also paired against it."""

NAMED_PAIRS: tuple[tuple[str, str], ...] = (("mcts-adaptive", "mcts-beckoning"),)
"""Further (planner, baseline) pairs: what perception in the model and the belief over the
visitor's kind add to the same three behaviors."""


@dataclass(frozen=True)
class Estimate:
    """A point estimate with its two-sided confidence interval."""

    value: float
    low: float
    high: float


def _z(confidence: float) -> float:
    return NormalDist().inv_cdf(0.5 + confidence / 2)


def wilson_interval(successes: int, n: int, confidence: float = CONFIDENCE
                    ) -> tuple[float, float]:
    """Wilson score interval for a binomial proportion (sound at 0/n and n/n, unlike Wald)."""
    if n < 1 or not 0 <= successes <= n:
        raise ValueError(f"need 0 <= successes <= n, n >= 1 (got {successes}/{n})")
    z = _z(confidence)
    p = successes / n
    denom = 1 + z * z / n
    center = (p + z * z / (2 * n)) / denom
    half = z / denom * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    return max(0.0, float(center - half)), min(1.0, float(center + half))


def bootstrap_mean_ci(x: Sequence[float] | np.ndarray, *, confidence: float = CONFIDENCE,
                      resamples: int = BOOTSTRAP_RESAMPLES, seed: int = BOOTSTRAP_SEED
                      ) -> tuple[float, float]:
    """Percentile bootstrap interval of the mean, all resamples drawn at once, fixed seed."""
    a = np.asarray(x, float)
    if a.size == 0:
        raise ValueError("bootstrap of an empty sample")
    rng = np.random.default_rng(seed)
    means = a[rng.integers(0, a.size, size=(resamples, a.size))].mean(axis=1)
    tail = (1 - confidence) / 2 * 100
    lo, hi = np.percentile(means, [tail, 100 - tail])
    return float(lo), float(hi)


def mean_estimate(x: Sequence[float] | np.ndarray) -> Estimate:
    """The mean with its percentile bootstrap interval."""
    lo, hi = bootstrap_mean_ci(x)
    return Estimate(float(np.mean(x)), lo, hi)


def estimate_of(rows: Sequence[TrialRecord], metric: str) -> tuple[Estimate | None, int]:
    """(estimate, trials with a value): Wilson for success, bootstrap mean otherwise."""
    x = [v for v in (r.value(metric) for r in rows) if v is not None]
    if not x:
        return None, 0
    if metric == "success":
        k = int(sum(x))
        lo, hi = wilson_interval(k, len(x))
        return Estimate(k / len(x), lo, hi), len(x)
    return mean_estimate(np.array(x)), len(x)


def capped_share(rows: Sequence[TrialRecord]) -> float:
    """Fraction of the decisions whose search stopped at the time cap rather than the
    iteration budget (such trials depend on machine load, not only the seed)."""
    decisions = sum(r.decisions for r in rows)
    capped = sum(r.time_capped_decisions for r in rows)
    return capped / decisions if decisions else 0.0


@dataclass(frozen=True)
class CellStats:
    """One (scene, planner) cell of the tables for one setting (or sweep configuration).

    Attributes:
        estimates: paper metric (PAPER_METRICS) -> estimate; success with a Wilson interval,
            the ratios as means with percentile bootstrap intervals.
        arrival_mean: mean arrival time [s] over successful trials, None if none succeeded.
        behavior_time: mean seconds per trial spent in each behavior.
        capped_share: see :func:`capped_share`.
        extra: social, contact and cost metrics (SOCIAL_METRICS, CONTACT_METRICS,
            COST_METRICS) -> mean with bootstrap interval over the trials that have a value
            (None if none has).
        extra_n: how many trials had a value of each extra metric.
    """

    scene: str
    planner: str
    n: int
    successes: int
    estimates: dict[str, Estimate]
    arrival_mean: float | None
    duration_mean: float
    behavior_time: dict[str, float]
    capped_share: float
    extra: dict[str, Estimate | None] = field(default_factory=dict)
    extra_n: dict[str, int] = field(default_factory=dict)


def cell_stats(scene: str, planner: str, rows: Sequence[TrialRecord]) -> CellStats:
    """Tables I-III entries and the other metrics for one scene and planner (rows by seed)."""
    n = len(rows)
    k = sum(r.success for r in rows)
    lo, hi = wilson_interval(k, n)
    est = {"success": Estimate(k / n, lo, hi)}
    for m in PAPER_METRICS:
        if m != "success":
            est[m] = mean_estimate(np.array([r.value(m) for r in rows]))
    arrivals = [r.arrival_time for r in rows if r.success and r.arrival_time is not None]
    names = sorted({b for r in rows for b in r.behavior_time})
    behavior = {b: float(np.mean([r.behavior_time.get(b, 0.0) for r in rows])) for b in names}
    extra, extra_n = {}, {}
    for m in (*SOCIAL_METRICS, *CONTACT_METRICS, *COST_METRICS):
        extra[m], extra_n[m] = estimate_of(rows, m)
    return CellStats(scene, planner, n, k, est,
                     float(np.mean(arrivals)) if arrivals else None,
                     float(np.mean([r.duration for r in rows])), behavior,
                     capped_share(rows), extra, extra_n)


@dataclass(frozen=True)
class PairedDiff:
    """Mean over seeds of (planner - baseline) for one scene and metric, bootstrap interval."""

    scene: str
    planner: str
    baseline: str
    metric: str
    pairs: int
    diff: Estimate


def paired_diffs(scene: str, planner: str, by_seed: dict[int, TrialRecord],
                 base_by_seed: dict[int, TrialRecord], baseline: str = BASELINE
                 ) -> list[PairedDiff]:
    """Per paper metric, the mean of (planner - baseline) over the seeds both have run."""
    seeds = sorted(set(by_seed) & set(base_by_seed))
    if not seeds:
        return []
    out = []
    for m in PAPER_METRICS:
        d = np.array([by_seed[s].value(m) - base_by_seed[s].value(m) for s in seeds])
        out.append(PairedDiff(scene, planner, baseline, m, len(seeds), mean_estimate(d)))
    return out


@dataclass(frozen=True)
class GroupTables:
    """The cells and paired differences of one group of trials (one configuration), and its
    trials by (scene, planner) and seed."""

    cells: list[CellStats]
    diffs: list[PairedDiff]
    trials: dict[tuple[str, str], dict[int, TrialRecord]]


def group_tables(rows: Sequence[TrialRecord]) -> GroupTables:
    """Every (scene, planner) cell of a group, scenes sorted, planners in registry order, and
    the paired differences of each planner against the baseline, then of each MCTS variant
    against MCTS."""
    scenes = sorted({r.scene for r in rows})
    planners = planner_order({r.planner for r in rows})
    table: dict[tuple[str, str], dict[int, TrialRecord]] = {}
    for r in rows:
        table.setdefault((r.scene, r.planner), {})[r.seed] = r
    cells, diffs = [], []
    for s in scenes:
        for p in planners:
            if (s, p) in table:
                by_seed = table[(s, p)]
                cells.append(cell_stats(s, p, [by_seed[k] for k in sorted(by_seed)]))
        if (s, BASELINE) in table:
            for p in planners:
                if p != BASELINE and (s, p) in table:
                    diffs += paired_diffs(s, p, table[(s, p)], table[(s, BASELINE)])
        if (s, VARIANT_BASELINE) in table:
            for p in planners:
                if p.startswith(f"{VARIANT_BASELINE}-") and (s, p) in table:
                    diffs += paired_diffs(s, p, table[(s, p)], table[(s, VARIANT_BASELINE)],
                                          VARIANT_BASELINE)
        for p, base in NAMED_PAIRS:
            if (s, p) in table and (s, base) in table:
                diffs += paired_diffs(s, p, table[(s, p)], table[(s, base)], base)
    return GroupTables(cells, diffs, table)


@dataclass(frozen=True)
class FactorPoint:
    """One value of a factor for one (scene, planner), pooled over the other factors."""

    scene: str
    planner: str
    value: Any
    n: int
    estimates: dict[str, tuple[Estimate | None, int]]
    capped_share: float = 0.0


def factor_points(cells: Sequence[SweepCell], factor: str) -> list[FactorPoint]:
    """Per (scene, planner, value of ``factor``): every SWEEP_METRICS estimate over the
    trials of all cells with that value (the factor's main effect)."""
    groups: dict[tuple[str, str, str], tuple[Any, list[TrialRecord]]] = {}
    for c in cells:
        if factor not in c.values:
            continue  # trials without a recorded configuration
        v = c.values[factor]
        for r in c.rows:
            groups.setdefault((r.scene, r.planner, repr(v)), (v, []))[1].append(r)
    planners = planner_order({planner for _, planner, _ in groups})

    def order(item: tuple[tuple[str, str, str], tuple[Any, list[TrialRecord]]]) -> tuple:
        (scene, planner, _), (v, _) = item
        return scene, planners.index(planner), sort_key(v)

    out = []
    for (scene, planner, _), (v, rows) in sorted(groups.items(), key=order):
        out.append(FactorPoint(scene, planner, v, len(rows),
                               {m: estimate_of(rows, m) for m in SWEEP_METRICS},
                               capped_share(rows)))
    return out

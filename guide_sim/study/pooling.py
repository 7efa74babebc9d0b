"""A study pooled over many halls: two-level bootstrap intervals (halls, then seeds within a
hall) of each planner's metrics and of the paired differences, and the halls where a guide
fails.

The trials of one hall share its geometry, so they are not independent draws of the hall
population: an interval that resampled trials alone would be too narrow by about the hall-to-
hall spread. The two-level (hierarchical) bootstrap resamples halls with replacement, then the
seeds of each drawn hall with replacement (Davison & Hinkley 1997, "Bootstrap Methods and
their Application", section 3.8; Saravanan, Berman & Sober 2020, "Application of the
hierarchical bootstrap to multi-level data in neuroscience", Neurons, Behavior, Data Analysis
and Theory 3(5)). The estimate is the mean of the hall means (every hall weighs the same,
however many of its seeds ran). Its bootstrap variance is, in expectation over resamples,
``(1/H) [ (1/H) sum_h (m_h - m)^2 + (1/H) sum_h s_h^2 / n_h ]`` with ``s_h^2`` the hall's
within-hall variance (divided by n_h): the between-hall term plus the within-hall term
counted once more, so it errs on the wide side when halls hardly differ (Field & Welsh 2007,
"Bootstrapping clustered data", JRSS B 69(3)). Deterministic: a fixed seed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from guide_sim.study import statistics as stats
from guide_sim.study.grouping import planner_order
from guide_sim.study.records import PAPER_METRICS, TrialRecord

GENERATED_PREFIX = "generated"
"""Scenes named so are generated halls (guide_sim.scene.halls): the ones a study pools."""
MIN_HALLS = 2
"""A setting's trials are pooled when they cover at least this many generated halls."""
POOLED_METRICS = (*PAPER_METRICS, "collisions.robot_obstacle", "collisions.robot_human")
"""The metrics of the pooled tables: the paper's, and the contact onsets."""
CHUNK_VALUES = 4_000_000
"""Values drawn at once by :func:`two_level_means` (32 MB of float64 per array)."""
FAIL_BELOW = 1.0
"""A hall is listed as one where a guide fails when its success rate there is below this."""


def two_level_means(groups: Sequence[Sequence[float] | np.ndarray], *,
                    resamples: int = stats.BOOTSTRAP_RESAMPLES,
                    seed: int = stats.BOOTSTRAP_SEED) -> np.ndarray:
    """(resamples,) bootstrap replicates of the mean of group means: each replicate draws
    len(groups) groups with replacement, then within each drawn group as many of its values
    as it has, with replacement. Drawn in chunks of replicates (a padded (chunk, H, n_max)
    array of at most CHUNK_VALUES values), so 10,000 halls fit in memory too."""
    arrays = [np.asarray(g, float) for g in groups]
    if not arrays or any(a.size == 0 for a in arrays):
        raise ValueError("two-level bootstrap needs at least one group, none empty")
    h = len(arrays)
    n = np.array([a.size for a in arrays])
    padded = np.zeros((h, int(n.max())))
    for i, a in enumerate(arrays):
        padded[i, :a.size] = a
    rng = np.random.default_rng(seed)
    chunk = max(1, CHUNK_VALUES // padded.size)
    out = []
    for start in range(0, resamples, chunk):
        b = min(chunk, resamples - start)
        halls = rng.integers(0, h, size=(b, h))  # (b, H) the halls drawn
        n_drawn = n[halls]  # (b, H) their seed counts
        u = rng.random((b, h, padded.shape[1]))
        idx = np.minimum((u * n_drawn[..., None]).astype(int), n_drawn[..., None] - 1)
        values = padded[halls[..., None], idx]  # (b, H, n_max) the seeds drawn in each
        used = np.arange(padded.shape[1])[None, None, :] < n_drawn[..., None]
        out.append(((values * used).sum(axis=2) / n_drawn).mean(axis=1))
    return np.concatenate(out)


def two_level_estimate(groups: Sequence[Sequence[float] | np.ndarray], *,
                       confidence: float = stats.CONFIDENCE,
                       resamples: int = stats.BOOTSTRAP_RESAMPLES,
                       seed: int = stats.BOOTSTRAP_SEED) -> stats.Estimate:
    """The mean of the group means with its two-level percentile bootstrap interval."""
    means = two_level_means(groups, resamples=resamples, seed=seed)
    tail = (1 - confidence) / 2 * 100
    lo, hi = np.percentile(means, [tail, 100 - tail])
    value = float(np.mean([np.mean(np.asarray(g, float)) for g in groups]))
    return stats.Estimate(value, float(lo), float(hi))


@dataclass(frozen=True)
class PooledCell:
    """One planner over every generated hall of a setting."""

    planner: str
    halls: int
    trials: int
    estimates: dict[str, stats.Estimate | None]
    """Metric (POOLED_METRICS) -> estimate over the halls with a value (None: none has)."""


@dataclass(frozen=True)
class PooledDiff:
    """Mean over halls of the hall's mean paired difference (planner - baseline, same seed)."""

    planner: str
    baseline: str
    metric: str
    halls: int
    pairs: int
    diff: stats.Estimate
    per_hall: dict[str, float]
    """Hall -> its mean paired difference (the figure's dots)."""


@dataclass(frozen=True)
class Pooled:
    """A setting pooled over its generated halls."""

    halls: tuple[str, ...]
    cells: list[PooledCell]
    diffs: list[PooledDiff]
    failures: dict[str, list[tuple[str, int, int]]]
    """Planner -> (hall, failed trials, trials) for each hall where it succeeded less than
    always, sorted by hall."""


def is_generated(scene: str) -> bool:
    return scene.startswith(GENERATED_PREFIX) and scene[len(GENERATED_PREFIX):][:1].isdigit()


def _hall_order(name: str) -> tuple[int, str]:
    digits = name[len(GENERATED_PREFIX):].split("-", 1)[0]
    return (int(digits) if digits.isdigit() else -1, name)


def _groups(by_hall: Mapping[str, Mapping[int, TrialRecord]], metric: str
            ) -> dict[str, list[float]]:
    out = {}
    for hall, by_seed in by_hall.items():
        x = [v for v in (by_seed[s].value(metric) for s in sorted(by_seed)) if v is not None]
        if x:
            out[hall] = [float(v) for v in x]
    return out


def _diff(planner: str, baseline: str, metric: str,
          table: Mapping[str, Mapping[str, Mapping[int, TrialRecord]]]) -> PooledDiff | None:
    per_hall: dict[str, list[float]] = {}
    for hall in sorted(set(table[planner]) & set(table[baseline]), key=_hall_order):
        a, b = table[planner][hall], table[baseline][hall]
        d = []
        for s in sorted(set(a) & set(b)):
            va, vb = a[s].value(metric), b[s].value(metric)
            if va is not None and vb is not None:
                d.append(float(va) - float(vb))
        if d:
            per_hall[hall] = d
    if not per_hall:
        return None
    groups = list(per_hall.values())
    return PooledDiff(planner, baseline, metric, len(groups), sum(len(g) for g in groups),
                      two_level_estimate(groups),
                      {h: float(np.mean(g)) for h, g in per_hall.items()})


def pool(rows: Sequence[TrialRecord]) -> Pooled | None:
    """The generated halls of one setting's (one configuration's) valid trials pooled, or None
    when they cover fewer than MIN_HALLS generated halls."""
    table: dict[str, dict[str, dict[int, TrialRecord]]] = {}
    for r in rows:
        if is_generated(r.scene):
            table.setdefault(r.planner, {}).setdefault(r.scene, {})[r.seed] = r
    halls = tuple(sorted({h for by_hall in table.values() for h in by_hall}, key=_hall_order))
    if len(halls) < MIN_HALLS:
        return None
    planners = planner_order(table)
    cells, failures = [], {}
    for p in planners:
        by_hall = table[p]
        estimates = {}
        for m in POOLED_METRICS:
            groups = _groups(by_hall, m)
            estimates[m] = two_level_estimate(list(groups.values())) if groups else None
        cells.append(PooledCell(p, len(by_hall), sum(len(v) for v in by_hall.values()),
                                estimates))
        failed = []
        for hall in sorted(by_hall, key=_hall_order):
            n = len(by_hall[hall])
            k = sum(1 for r in by_hall[hall].values() if r.success)
            if k / n < FAIL_BELOW:
                failed.append((hall, n - k, n))
        failures[p] = failed
    diffs = []
    base, variant = stats.BASELINE, stats.VARIANT_BASELINE
    pairs = [(p, base) for p in planners if p != base and base in table]
    pairs += [(p, variant) for p in planners
              if p.startswith(f"{variant}-") and variant in table]
    pairs += [(p, b) for p, b in stats.NAMED_PAIRS if p in table and b in table]
    for p, base in pairs:
        for m in POOLED_METRICS:
            d = _diff(p, base, m, table)
            if d is not None:
                diffs.append(d)
    return Pooled(halls, cells, diffs, failures)

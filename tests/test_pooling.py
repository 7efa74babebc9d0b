"""A study pooled over generated halls (guide_sim.study.pooling): the two-level bootstrap
against closed forms and a plain reference, and the pooled cells, differences and failures."""

from __future__ import annotations

import numpy as np
import pytest

from guide_sim.study.pooled_tables import pooled_section
from guide_sim.study.pooling import (
    MIN_HALLS,
    pool,
    two_level_estimate,
    two_level_means,
)
from guide_sim.study.records import REPORTED, TrialRecord
from guide_sim.study.statistics import bootstrap_mean_ci


def _synthetic(rng: np.random.Generator, halls: int, seeds, sd_hall: float, sd_seed: float
               ) -> list[np.ndarray]:
    """Hall effects N(0, sd_hall^2), seeds N(hall effect, sd_seed^2); ``seeds`` per hall."""
    effects = rng.normal(0.0, sd_hall, halls)
    counts = [seeds] * halls if isinstance(seeds, int) else list(seeds)
    return [rng.normal(e, sd_seed, n) for e, n in zip(effects, counts, strict=True)]


def _ideal_variance(groups: list[np.ndarray]) -> float:
    """The two-level bootstrap's own variance of the mean of hall means, in closed form:
    (1/H) [ mean_h (m_h - m)^2 + mean_h s_h^2 / n_h ], s_h^2 the within-hall variance / n_h."""
    m = np.array([g.mean() for g in groups])
    within = np.array([g.var() / g.size for g in groups])
    return float((np.mean((m - m.mean()) ** 2) + within.mean()) / len(groups))


def _reference_means(groups: list[np.ndarray], resamples: int, seed: int) -> np.ndarray:
    """The same resampling written as plain loops, with a stream of its own."""
    rng = np.random.default_rng(seed)
    out = np.empty(resamples)
    for b in range(resamples):
        picked = rng.integers(0, len(groups), len(groups))
        out[b] = np.mean([rng.choice(groups[h], groups[h].size, replace=True).mean()
                          for h in picked])
    return out


def test_the_bootstrap_variance_is_its_closed_form_with_unequal_halls():
    rng = np.random.default_rng(1)
    groups = _synthetic(rng, 40, rng.integers(3, 13, 40), sd_hall=1.0, sd_seed=2.0)
    means = two_level_means(groups, resamples=6000, seed=3)
    ideal = np.sqrt(_ideal_variance(groups))
    assert means.std() == pytest.approx(ideal, rel=0.05)  # Monte Carlo error ~1 %
    assert means.mean() == pytest.approx(np.mean([g.mean() for g in groups]), abs=0.1 * ideal)


def test_the_bootstrap_matches_a_plain_reference():
    rng = np.random.default_rng(2)
    groups = _synthetic(rng, 12, rng.integers(2, 8, 12), sd_hall=0.5, sd_seed=1.0)
    ours = two_level_means(groups, resamples=4000, seed=5)
    ref = _reference_means(groups, 4000, seed=6)
    assert ours.std() == pytest.approx(ref.std(), rel=0.06)
    for q in (2.5, 50.0, 97.5):
        assert np.percentile(ours, q) == pytest.approx(np.percentile(ref, q),
                                                       abs=0.1 * ref.std())


def test_with_one_seed_per_hall_it_is_the_bootstrap_of_the_halls():
    values = np.arange(7.0) ** 2
    means = two_level_means([[v] for v in values], resamples=500, seed=11)
    halls = np.random.default_rng(11).integers(0, 7, size=(500, 7))  # its first draws
    assert np.array_equal(means, values[halls].mean(axis=1))


def test_the_interval_covers_the_true_mean_and_a_trial_level_one_does_not():
    """Known variance: hall effects dominate. 95 % two-level intervals cover the true mean
    (0) about 95 % of the time; intervals that treat trials as independent, far less."""
    rng = np.random.default_rng(7)
    two_level, flat = 0, 0
    runs = 150
    for i in range(runs):
        groups = _synthetic(rng, 15, 6, sd_hall=1.0, sd_seed=0.5)
        e = two_level_estimate(groups, resamples=600, seed=i)
        two_level += e.low <= 0.0 <= e.high
        lo, hi = bootstrap_mean_ci(np.concatenate(groups), resamples=600, seed=i)
        flat += lo <= 0.0 <= hi
    assert 0.88 <= two_level / runs <= 1.0
    assert flat / runs < 0.75


def test_empty_input_is_refused():
    with pytest.raises(ValueError):
        two_level_means([])
    with pytest.raises(ValueError):
        two_level_means([[1.0], []])


def test_many_halls_are_drawn_in_chunks(monkeypatch):
    import guide_sim.study.pooling as pooling

    groups = [np.array([float(h % 5), float(h % 3)]) for h in range(300)]
    monkeypatch.setattr(pooling, "CHUNK_VALUES", 1000)  # 1 replicate per chunk
    small = two_level_means(groups, resamples=400, seed=1)
    monkeypatch.undo()
    whole = two_level_means(groups, resamples=400, seed=1)
    assert small.shape == whole.shape == (400,)
    assert small.std() == pytest.approx(whole.std(), rel=0.2)


# --- pooling a study -------------------------------------------------------------------------

def _rec(scene: str, planner: str, seed: int, success: bool, ambiguity: float) -> TrialRecord:
    metrics = dict.fromkeys(REPORTED, 0.0)
    metrics.update(success=float(success), ambiguity_ratio=ambiguity)
    return TrialRecord(scene, planner, seed, "model", True, "d", success, 10.0 if success else
                       None, 10.0, 10, 0, {}, metrics, True, None, None, None, None, None, "f")


def _study() -> list[TrialRecord]:
    rows = []
    for h in range(4):
        for s in range(3):
            rows.append(_rec(f"generated{h}", "apf", s, not (h == 2 and s == 0), 0.1 * h))
            rows.append(_rec(f"generated{h}", "mcts", s, True, 0.1 * h - 0.05 * (h != 3)
                             + 0.02 * (h == 3)))
    rows.append(_rec("scene1", "apf", 0, False, 0.9))  # not a generated hall: not pooled
    return rows


def test_pool_gives_each_planner_the_mean_of_hall_means_and_lists_failures():
    p = pool(_study())
    assert p is not None and p.halls == tuple(f"generated{h}" for h in range(4))
    cells = {c.planner: c for c in p.cells}
    assert cells["apf"].trials == 12 and cells["apf"].halls == 4
    assert cells["apf"].estimates["success"].value == pytest.approx(1 - 1 / 12)
    assert cells["apf"].estimates["ambiguity_ratio"].value == pytest.approx(0.15)
    assert p.failures == {"mcts": [], "apf": [("generated2", 1, 3)]}
    diff = {(d.planner, d.metric): d for d in p.diffs}[("mcts", "ambiguity_ratio")]
    assert diff.baseline == "apf" and diff.halls == 4 and diff.pairs == 12
    assert diff.per_hall == pytest.approx({"generated0": -0.05, "generated1": -0.05,
                                           "generated2": -0.05, "generated3": 0.02})
    assert diff.diff.value == pytest.approx((-0.15 + 0.02) / 4)
    assert diff.diff.low <= diff.diff.value <= diff.diff.high
    md = "\n".join(pooled_section("model", p))
    assert "- mcts - apf: generated3 (+0.020)" in md
    assert "- apf: generated2 (1/3)" in md and "- mcts: none" in md
    assert "| mcts - apf | ambiguity_ratio | 4 | 12 | -0.0325 |" in md


def test_fewer_halls_than_the_minimum_are_not_pooled():
    rows = [r for r in _study() if r.scene in ("generated0", "scene1")]
    assert MIN_HALLS == 2 and pool(rows) is None

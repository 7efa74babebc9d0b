"""The follower population's fit (guide_sim/study/calibration_*.py): the space it searches,
the objective with the noise of its estimate, the surrogate against a known minimum, the
refusals of `calibrate --fit`, and the fitted values' fingerprint against the current code."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from guide_sim import cli
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.study.calibration_fit import FitPlan
from guide_sim.study.calibration_record import (
    NOT_COMPARED,
    REFIT,
    differences,
    stale,
)
from guide_sim.study.calibration_space import (
    FREE,
    GAP,
    METRICS,
    PERSONAL,
    SCALE,
    Estimate,
    objective,
    paper,
    unit_of,
    values_of,
)
from guide_sim.study.calibration_surrogate import Surrogate, propose
from guide_sim.visitors.fitted import fitted_record
from guide_sim.visitors.params import ExhibitParams, FollowerParams
from guide_sim.visitors.population import sample_individual

# --- the population -----------------------------------------------------------------------------


def test_a_quantity_added_to_the_population_keeps_the_earlier_draws():
    # seed 0 of the population before the personal distance was drawn (summary of that code)
    ind = sample_individual(FollowerParams(gap=2.8, side_offset=0.8),
                            ExhibitParams(attention=0.0), 0)
    assert ind.gap == 1.974937139156332 and ind.side_offset == 0.3751699693663902
    assert ind.delay == 0.729065594552179 and ind.free_speed == 1.2691508525540258
    assert ind.attention == 0.07152992630866885


def test_the_personal_distance_is_drawn_per_person_inside_its_range():
    follower = FollowerParams(gap=2.0, personal_distance=0.3, personal_distance_sd=0.15)
    draws = np.array([sample_individual(follower, ExhibitParams(), s).personal_distance
                      for s in range(3000)])
    assert draws.min() >= 0.15 and draws.max() <= 0.75
    assert 0.28 < float(np.median(draws)) < 0.36 and draws.std() > 0.08
    fixed = FollowerParams(gap=2.0, personal_distance=0.3, personal_distance_sd=0.0)
    assert {sample_individual(fixed, ExhibitParams(), s).personal_distance
            for s in range(20)} == {0.3}


# --- the space and the objective --------------------------------------------------------------


def test_a_point_maps_onto_the_declared_ranges_and_back():
    lows = values_of(np.zeros(len(FREE)))
    highs = values_of(np.ones(len(FREE)))
    for p in FREE:
        lo, hi = p.bounds
        assert highs[p.key] == hi
        assert lows[p.key] == lo or p.key == GAP
    u = np.array([0.5, 0.25, 0.1, 0.4, 0.2])
    assert np.allclose(unit_of(values_of(u)), u, atol=1e-3)
    assert DEFAULT_CONFIG.with_overrides(values_of(u))  # every point is a valid configuration


def test_a_gap_closer_than_the_personal_distance_allows_is_raised_to_it():
    u = np.zeros(len(FREE))
    u[[p.key for p in FREE].index(PERSONAL)] = 1.0  # 0.75 m: stops at 1.35 m
    v = values_of(u)
    assert v[GAP] == pytest.approx(0.75 + 0.35 + 0.25 + 0.05)
    assert DEFAULT_CONFIG.with_overrides(v)


def _estimate(scene: str, off: float = 0.0, se: float = 0.0) -> Estimate:
    return Estimate(scene, 20, {m: paper(m, scene) + off * SCALE[m] for m in METRICS},
                    {m: se * SCALE[m] for m in METRICS})


def test_the_objective_counts_the_noise_of_the_estimate():
    exact = [_estimate(s) for s in ("scene1", "scene2", "scene3")]
    assert objective(exact) == 0.0
    assert objective([_estimate(s, off=1.0) for s in ("scene1", "scene2")]) == pytest.approx(1)
    noisy = [_estimate(s, se=1.0) for s in ("scene1", "scene2", "scene3")]
    assert objective(noisy) == pytest.approx(1.0)  # right on average, unsure by one scale
    one = Estimate("scene1", 1, exact[0].mean, {m: math.inf for m in METRICS})
    assert objective([one]) == math.inf


# --- the surrogate against a known minimum ----------------------------------------------------


def _synthetic(u: np.ndarray, best: np.ndarray) -> dict[str, Estimate]:
    """Scene estimates whose every metric is the paper's value at ``best`` and moves away
    quadratically, at a different rate per scene, metric and direction (success down from
    the paper's, the ratios up: never outside [0, 1])."""
    out = {}
    d = u - best
    for k, s in enumerate(("scene1", "scene2", "scene3")):
        mean = {}
        for j, m in enumerate(METRICS):
            w = 1.0 + 0.5 * np.cos(np.arange(5) + j + 2 * k)
            q = float(np.sum(w * d * d))
            mean[m] = paper(m, s) + SCALE[m] * (-q if m == "success" else q)
        out[s] = Estimate(s, 20, mean, {m: 0.1 * SCALE[m] for m in METRICS})
    return out


def test_the_surrogate_finds_the_minimum_of_a_known_objective():
    rng = np.random.default_rng(3)
    best = np.array([0.3, 0.6, 0.2, 0.7, 0.5])
    pts = rng.random((40, 5))
    sur = Surrogate(pts, [_synthetic(u, best) for u in pts], ("scene1", "scene2", "scene3"))
    found = sur.minimum(5, seed=0)
    assert np.linalg.norm(found - best) < 0.05
    assert sur.objective(found) < 0.05
    batch = propose(pts, [_synthetic(u, best) for u in pts], ("scene1", "scene2"), 3, seed=1)
    again = propose(pts, [_synthetic(u, best) for u in pts], ("scene1", "scene2"), 3, seed=1)
    assert len(batch) == 3 and all(np.array_equal(a, b) for a, b in zip(batch, again,
                                                                          strict=True))


# --- refusals ---------------------------------------------------------------------------------


def _refused(capsys, *argv: str) -> str:
    assert cli.main(["calibrate", *argv]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1, err
    return err[0]


@pytest.mark.hostile
def test_a_fit_with_too_few_seeds_is_refused_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "fit"
    err = _refused(capsys, "--fit", str(out), "--seeds", "5")
    assert "--seeds: 5 seeds per point and scene are too few to fit" in err
    assert "--design" in _refused(capsys, "--fit", str(out), "--design", "3")
    assert "--check-seeds" in _refused(capsys, "--fit", str(out), "--check-seeds", "2")
    assert not out.exists()
    with pytest.raises(Exception, match="too few"):
        FitPlan(seeds=9).check()


@pytest.mark.hostile
def test_a_fit_into_a_directory_of_other_trials_is_refused_and_writes_nothing(
        tmp_path, capsys):
    from guide_sim.study.calibration_inputs import paper_halls

    hashes = {v: k for k, v in paper_halls().items()}
    from guide_sim.common.package_data import SCENES_DIR
    from guide_sim.scene import load_scene
    from guide_sim.trial.loop import run_trial

    d = run_trial(load_scene(SCENES_DIR / "scene1.toml"), "apf", 0,
                  kinematic=True).summary.to_dict()
    d.update(scene_hash=hashes["scene1"], kinematic=False, visitor="sfm")
    for changes, needle in (({"source_hash": "0000000000000000"}, "came from other code"),
                            ({"visitor": "model"}, "apf with the model visitor"),
                            ({"kinematic": True}, "kinematic"),
                            ({"scene_hash": "f" * 64}, "not the paper's scene1")):
        (tmp_path / "trials.jsonl").write_text(json.dumps(d | changes) + "\n")
        before = sorted(p.name for p in tmp_path.iterdir())
        assert needle in _refused(capsys, "--fit", str(tmp_path), "--workers", "1")
        assert sorted(p.name for p in tmp_path.iterdir()) == before


# --- the fitted values and their fingerprint --------------------------------------------------


def test_the_defaults_are_the_fitted_values_of_the_one_file():
    record = fitted_record()
    flat = DEFAULT_CONFIG.to_dict()
    for key, value in record["values"].items():
        node = flat
        for part in key.split("."):
            node = node[part]
        assert node == value, key
    assert set(record["values"]) == {p.key for p in FREE}
    prov = record["provenance"]
    assert prov["command"].startswith("guide-sim calibrate --fit") and prov["source_hash"]


def test_a_fingerprint_names_what_moved_and_ignores_clocks_and_hashes():
    old = [{"scene": "scene1", "seed": 0, "success": True, "min_distance": 1.0}]
    assert differences(old, [old[0] | {"wall_time": 9.0, "source_hash": "x"}]) == []
    assert differences(old, [old[0] | {"min_distance": 1.5}]) == [
        "scene1 seed 0: min_distance (1.0 -> 1.5)"]
    assert {"wall_time", "source_hash", "config_digest", "config"} <= NOT_COMPARED


@pytest.mark.physics
def test_the_fitted_values_are_not_stale():
    """The fingerprint's APF follower trials at the current code: the same summaries."""
    moved = stale(fitted_record())
    assert not moved, (f"the follower's fit is stale ({len(moved)} differences: "
                       f"{'; '.join(moved[:4])}); fit again: {REFIT}")

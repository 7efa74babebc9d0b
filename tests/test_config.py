"""The trial configuration: every parameter in one frozen record, written whole and hashed."""

from __future__ import annotations

import dataclasses
import importlib.util
import json
import math

import pytest

from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.trial.guides import GUIDES, make_guide
from guide_sim.trial.visitors import NEEDS_NAVGROUND, VISITORS, make_visitor
from planner.mcts_guide import MCTSPlanner


def _leaves(d, prefix=""):
    for k, v in d.items():
        if isinstance(v, dict):
            yield from _leaves(v, f"{prefix}{k}.")
        else:
            yield f"{prefix}{k}"


def test_config_is_frozen_json_and_its_digest_tracks_every_change():
    d = DEFAULT_CONFIG.to_dict()
    assert json.loads(json.dumps(d)) == d
    with pytest.raises(dataclasses.FrozenInstanceError):
        DEFAULT_CONFIG.planner = None  # type: ignore[misc]
    keys = list(_leaves(d))
    assert {"prediction.beta_a", "planner.iterations", "behaviors.pointing.legibility_gain",
            "cost.C_0", "execution.control_dt", "world.timestep"} <= set(keys)
    assert TrialConfig().digest() == DEFAULT_CONFIG.digest()
    changed = dataclasses.replace(DEFAULT_CONFIG, planner=dataclasses.replace(
        DEFAULT_CONFIG.planner, iterations=301))
    assert changed.digest() != DEFAULT_CONFIG.digest()


def test_registries_build_what_the_config_says(scene1):
    config = dataclasses.replace(DEFAULT_CONFIG, planner=dataclasses.replace(
        DEFAULT_CONFIG.planner, iterations=77))
    mcts = make_guide("mcts", scene1, config)
    assert isinstance(mcts, MCTSPlanner) and mcts.params.iterations == 77
    assert [b.name for b in mcts.behaviors] == ["leading", "pointing"]
    leading_only = make_guide("mcts-leading", scene1, config)
    assert [b.name for b in leading_only.behaviors] == ["leading"]
    assert list(GUIDES) == ["mcts", "mcts-beckoning", "mcts-leading", "mcts-adaptive", "apf"]
    beckoning = make_guide("mcts-beckoning", scene1, config)
    assert [b.name for b in beckoning.behaviors] == ["leading", "pointing", "beckoning"]
    for name in VISITORS:
        if name in NEEDS_NAVGROUND and not importlib.util.find_spec("navground"):
            continue  # the sfm extra is not installed: its refusal is tested in test_pedestrian
        assert make_visitor(name, scene1, config, 0) is not None


# --- hostile settings: keys valid alone, refused together; bounds typed back ------------------

from guide_sim import cli  # noqa: E402
from guide_sim.common.errors import GuideSimError  # noqa: E402
from guide_sim.config.trial_config import PAIR_CHECKS  # noqa: E402


@pytest.mark.hostile
@pytest.mark.parametrize(("sets", "named"), [
    (["visitor.follower.gap=1.2", "visitor.follower.personal_distance=0.75"],
     "visitor.follower.gap"),
    (["visitor.follower.personal_distance=0.75", "visitor.follower.gap=1.2"],
     "visitor.follower.personal_distance"),
    (["visitor.follower.gap=1.1", "visitor.follower.personal_distance=0.5"],
     "visitor.follower.gap"),
    (["bystanders.update_period=1"], "bystanders.speed"),
    (["visitor.follower.influence_range=1.5"], "visitor.follower.gap"),
    (["visitor.follower.influence_range=1", "visitor.follower.gap=1.1"],
     "visitor.follower.influence_range"),
    (["bystanders.update_period=0.4", "bystanders.speed=1.5"], "bystanders.speed"),
    (["bystanders.speed=1.5", "bystanders.update_period=0.34"], "bystanders.speed"),
])
def test_keys_that_do_not_fit_together_are_refused_naming_both(sets, named):
    with pytest.raises(GuideSimError) as e:
        DEFAULT_CONFIG.with_overrides(sets)
    first = sets[-1].partition("=")[0]
    assert first in str(e.value) and named in str(e.value)
    assert "\n" not in str(e.value)


@pytest.mark.hostile
def test_a_pair_checks_printed_bound_is_accepted_when_typed_back():
    near = DEFAULT_CONFIG.with_overrides(["visitor.follower.gap=1.2",
                                          "visitor.follower.personal_distance=0.15"])
    for base, bad, bound in ((near, "visitor.follower.personal_distance=0.75", "0.55"),
                             (DEFAULT_CONFIG, "bystanders.update_period=1", "0.38")):
        key = bad.partition("=")[0]
        with pytest.raises(GuideSimError, match=f"accepted: at most {bound} "):
            base.with_overrides([bad])
        assert base.with_overrides([f"{key}={bound}"])
    assert [c.key for c in PAIR_CHECKS] == ["visitor.follower.personal_distance",
                                            "visitor.follower.gap", "bystanders.update_period"]



@pytest.mark.hostile
@pytest.mark.parametrize("gap", ["0", "0.3", "0.59"])
def test_bystanders_never_start_overlapping_the_robot_or_each_other(gap):
    with pytest.raises(GuideSimError, match=r"bystanders.start_gap=.*\[0.6, 10\] m"):
        DEFAULT_CONFIG.with_overrides([f"bystanders.start_gap={gap}"])
    assert DEFAULT_CONFIG.with_overrides(["bystanders.start_gap=0.6"])


@pytest.mark.hostile
def test_a_follower_drawn_inside_its_stop_distance_walks_at_its_stop_distance_plus_a_ramp():
    from guide_sim.visitors.following import Pursuit
    from guide_sim.visitors.params import FOLLOWER_RAMP

    p = Pursuit(delay=0.75, gap=1.1, free_speed=1.34, stop_distance=1.5, speed_gain=1.0,
                relaxation=0.5, max_speed=2.0)
    assert p.stop_distance == 1.5 and p.gap == pytest.approx(1.5 + FOLLOWER_RAMP)
    q = Pursuit(delay=0.75, gap=1.1, free_speed=1.34, stop_distance=1.05, speed_gain=1.0,
                relaxation=0.5, max_speed=2.0)
    assert (q.gap, q.stop_distance) == (1.1, 1.05)  # the defaults' closest follower: as before


@pytest.mark.hostile
@pytest.mark.parametrize(("key", "text", "exact"), [
    ("gesture.natural_pose", "[3.141592654,0,0,0,0,0]", (math.pi, 0, 0, 0, 0, 0)),
    ("gesture.natural_pose", "[-3.141592654,0.15,0,0.45,0,0]", (-math.pi, 0.15, 0, 0.45, 0, 0)),
    ("execution.arm_reach", "3.141592654", math.pi),
    ("gesture.max_step", "3.141592654", math.pi),
    ("prediction.theta_m", "6.283185307", 2 * math.pi),
    ("perception.pointing_tolerance", "1.570796327", math.pi / 2),
    ("perception.observer_bias_sd", "0.7853981634", math.pi / 4),
])
def test_a_printed_bound_typed_back_is_the_bound(key, text, exact):
    got = DEFAULT_CONFIG.with_overrides([f"{key}={text}"])
    value = got
    for part in key.split("."):
        value = getattr(value, part)
    # inside the range: the value as typed; just outside a closed bound: the bound itself
    assert value == pytest.approx(exact, abs=1e-9)
    flat = value if isinstance(value, tuple) else (value,)
    assert all(abs(x) <= math.pi or (abs(x) <= 2 * math.pi and key.endswith("theta_m"))
               for x in flat)


@pytest.mark.hostile
@pytest.mark.parametrize(("key", "text"), [
    ("gesture.natural_pose", "[3.14159267,0,0,0,0,0]"),  # beyond the last printed digit
    ("execution.arm_reach", "3.1415927"),
    ("perception.raised_angle", "3.141592654"),  # an open bound stays excluded
])
def test_beyond_a_printed_bound_is_still_refused(key, text):
    with pytest.raises(GuideSimError, match="accepted"):
        DEFAULT_CONFIG.with_overrides([f"{key}={text}"])


@pytest.mark.hostile
def test_every_printed_bound_of_every_key_can_be_typed_back():
    from guide_sim.config.trial_config import config_leaves
    from planner.params import format_number

    for leaf in config_leaves().values():
        rng = leaf.range
        if rng is None or rng.kind not in ("float", "tuple") or not leaf.settable:
            continue
        for bound, is_open in ((rng.low, rng.low_open), (rng.high, rng.high_open)):
            if is_open or not math.isfinite(bound):
                continue
            text = format_number(bound)
            if rng.kind == "tuple":
                text = "[" + ",".join([text] * (rng.length or 1)) + "]"
            try:
                DEFAULT_CONFIG.with_overrides([f"{leaf.key}={text}"])
            except GuideSimError as e:
                assert "accepted: a number in" not in str(e) or "below" in str(e), (leaf.key, e)
                assert f"{leaf.key}={text}: accepted: {leaf.accepted()}" != str(e).split(
                    " ", 1)[1], (leaf.key, str(e))


@pytest.mark.hostile
@pytest.mark.parametrize(("planners", "visitor", "key"), [
    ("apf", "model", "visitor.follower.gap=1.5,3"),
    ("apf", "model", "visitor.exhibits.attention=0,0.2"),
    ("mcts", "sfm", "apf.k_att=1,2"),
    ("apf", "sfm", "planner.iterations=10,20"),
    ("apf,mcts-leading", "model", "behaviors.pointing.speed=0.4,0.6"),
    ("mcts", "model", "behaviors.beckoning.speed=0.4,0.6"),
    ("mcts", "model", "visitor.mismatched_legibility_scale=0.5,0.9"),
    ("apf", "model", "bystanders.speed=1,1.2"),
])
def test_a_sweep_over_a_key_no_trial_reads_is_refused(tmp_path, capsys, planners, visitor, key):
    out = tmp_path / "o"
    assert cli.main(["experiment", "--kinematic", "--scenes", "scene1", "--planners", planners,
                     "--visitor", visitor, "--trials", "1", "--workers", "1", "--no-progress",
                     "--out", str(out), "--set", key]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key.partition("=")[0] in err[0] and "no trial reads" in err[0]
    assert "read only by" in err[0] and not out.exists()


@pytest.mark.hostile
def test_keys_read_by_someone_in_the_study_are_not_flagged():
    from guide_sim.config.readers import unread

    assert unread(["visitor.follower.gap"], ["apf"], "sfm", False) == {}
    assert unread(["visitor.follower.gap"], ["apf"], "model", True) == {}  # bystanders read it
    assert unread(["apf.k_att", "planner.c"], ["apf", "mcts"], "model", False) == {}
    assert unread(["apf.k_att"], ["pkg.mod:Guide"], "model", False) == {}  # a plug-in may
    assert set(unread(["apf.k_att"], ["mcts-adaptive"], "model", False)) == {"apf.k_att"}
    assert unread(["planner.belief.floor", "behaviors.beckoning.speed"], ["mcts-adaptive"],
                  "model", False) == {}
    # the adaptive guide's assumptions about people are read by it alone
    assert set(unread(["planner.belief.floor", "planner.follower.gap"], ["mcts", "apf"],
                      "sfm", False)) == {"planner.belief.floor", "planner.follower.gap"}
    assert unread(["prediction.beta_a", "cost.w_d", "world.timestep"], ["apf"], "sfm",
                  False) == {}
    assert set(unread(["bystanders.seed"], ["apf"], "model", False)) == {"bystanders.seed"}


@pytest.mark.hostile
def test_run_warns_of_a_setting_its_trial_does_not_read(capsys):
    assert cli.main(["run", "scene1", "--kinematic", "--planner", "apf",
                     "--set", "planner.iterations=5"]) == 0
    err = capsys.readouterr().err
    assert "warning: --set planner.iterations: this trial does not read it" in err

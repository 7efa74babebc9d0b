"""Every parameter checks its own range where it is declared; TrialConfig checks what spans
records; with_overrides parses, checks and names keys; importing the configuration loads
neither MuJoCo nor mink; the hall geometry travels with the trial's scene."""

from __future__ import annotations

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest

from guide_sim.common.errors import GuideSimError
from guide_sim.config.keys import PRINTED_DIGITS, Leaf
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig, config_leaves
from planner.behaviors import POINTING, Behavior
from planner.mcts_guide import MCTSParams
from planner.params import ParameterError
from tests.hostile import assert_refused, listing, run_cli

LEAVES = config_leaves(DEFAULT_CONFIG)
NUMERIC = [leaf for leaf in LEAVES.values() if leaf.kind in ("float", "int", "tuple")]


def _beyond(bound: float, direction: float) -> float:
    """The nearest number past a closed bound that is not the bound typed back: two units in
    its last printed digit (guide_sim.config.keys.typed_back takes one unit as the bound)."""
    if bound == 0:
        return math.nextafter(bound, direction * math.inf)
    unit = 10.0 ** (math.floor(math.log10(abs(bound))) - (PRINTED_DIGITS - 1))
    return bound + direction * 2 * unit


def _outside(leaf: Leaf) -> list[float]:
    """Values just outside the leaf's range (or at an excluded bound), NaN and inf."""
    r = leaf.range
    assert r is not None
    out = [math.nan, math.inf, -math.inf]
    if r.low > -math.inf:
        out.append(r.low if r.low_open else (r.low - 1 if leaf.kind == "int"
                                             else _beyond(r.low, -1.0)))
    if r.high < math.inf:
        out.append(r.high if r.high_open else (r.high + 1 if leaf.kind == "int"
                                               else _beyond(r.high, 1.0)))
    return out


def _text(leaf: Leaf, x: float) -> str:
    if leaf.kind == "tuple":
        items = [repr(float(v)) for v in leaf.default]
        items[-1] = repr(x) if leaf.kind != "int" else str(int(x))
        return "[" + ",".join(items) + "]"
    if leaf.kind == "int" and math.isfinite(x):
        return str(int(x))
    return repr(x)


def test_every_numeric_key_has_a_finite_documented_range():
    assert len(NUMERIC) > 100
    for leaf in NUMERIC:
        r = leaf.range
        assert r is not None and math.isfinite(r.low) and math.isfinite(r.high), leaf.key
        assert r.low < r.high, leaf.key
        assert all(r.contains(float(v)) for v in (leaf.default if leaf.kind == "tuple"
                                                  else (leaf.default,))), leaf.key


@pytest.mark.parametrize("leaf", NUMERIC, ids=[leaf.key for leaf in NUMERIC])
def test_every_key_refuses_values_outside_its_range_naming_the_key(leaf):
    for x in _outside(leaf):
        text = _text(leaf, x)
        with pytest.raises(GuideSimError) as e:
            DEFAULT_CONFIG.with_overrides([f"{leaf.key}={text}"])
        msg = str(e.value)
        assert msg.startswith(f"--set {leaf.key}="), msg
        assert "\n" not in msg
        if math.isfinite(x):
            assert leaf.range.interval() in msg, msg  # the accepted range is named
    # the same from Python (the environment's overrides), and at the record itself
    bad = _outside(leaf)[0]
    value = (*leaf.default[:-1], bad) if leaf.kind == "tuple" else bad
    with pytest.raises(GuideSimError, match=leaf.key.replace(".", r"\.")):
        DEFAULT_CONFIG.with_overrides({leaf.key: value}, "overrides")
    with pytest.raises(ParameterError):
        dataclasses.replace(leaf.owner(), **{leaf.key.rsplit(".", 1)[-1]: value})


def test_values_inside_the_ranges_are_taken_and_canonical():
    c = DEFAULT_CONFIG.with_overrides(["planner.iterations=30", "prediction.beta_a=1",
                                       "prediction.motion.speeds=[0,0.8,1.6]"])
    assert c.planner.iterations == 30 and c.prediction.beta_a == 1.0
    assert isinstance(c.prediction.beta_a, float)
    assert c.prediction.motion.speeds == (0.0, 0.8, 1.6)
    assert c.behaviors == DEFAULT_CONFIG.behaviors and c.cost == DEFAULT_CONFIG.cost
    # an int given for a float is the same configuration as the float
    assert MCTSParams(c=1) == MCTSParams(c=1.0)
    assert c.with_overrides({"prediction.beta_a": 1}).digest() == c.digest()
    assert DEFAULT_CONFIG.with_overrides([]) is DEFAULT_CONFIG or \
        DEFAULT_CONFIG.with_overrides([]) == DEFAULT_CONFIG


@pytest.mark.parametrize("overrides, names", [
    (["world.timestep=0.006"], ["execution.control_dt", "whole number of physics steps"]),
    (["execution.control_dt=0.003"], ["world.timestep", "below execution.control_dt"]),
    (["execution.control_dt=0.012"], ["prediction.motion.t_per_step",
                                     "whole number of control periods"]),
    (["prediction.motion.t_per_step=1.01"], ["whole number of control periods"]),
    (["metrics.d_intimate=2"], ["metrics.d_intimate=2.0", "below d_personal"]),
    (["metrics.d_personal=4"], ["below d_social"]),
    (["prediction.motion.speeds=[0,0,0]"], ["speeds", "above 0"]),
    (["apf.follow_distance=4"], ["apf.stop_distance", "above follow_distance"]),
    (["visitor.exhibits.dwell_max=5"], ["visitor.exhibits.dwell_median", "at most dwell_max"]),
    (["world.hall.board_height=3"], ["world.hall.board_center_z", "above the floor"]),
])
def test_values_that_do_not_fit_together_are_refused(overrides, names):
    with pytest.raises(GuideSimError) as e:
        DEFAULT_CONFIG.with_overrides(overrides)
    msg = str(e.value)
    assert msg.startswith(f"--set {overrides[0].split('=')[0]}="), msg
    for n in names:
        assert n in msg, msg


def test_values_that_only_fit_together_are_checked_together():
    c = DEFAULT_CONFIG.with_overrides(["execution.control_dt=0.004", "world.timestep=0.002"])
    assert (c.execution.control_dt, c.world.timestep) == (0.004, 0.002)
    c = DEFAULT_CONFIG.with_overrides({"metrics.d_intimate": 2.0, "metrics.d_personal": 3.0})
    assert c.metrics.d_intimate == 2.0
    with pytest.raises(ParameterError, match=r"world\.timestep"):
        dataclasses.replace(DEFAULT_CONFIG, world=dataclasses.replace(DEFAULT_CONFIG.world,
                                                                      timestep=0.008))


@pytest.mark.parametrize("override, needles", [
    ("planner.iteration=3", ["--set planner.iteration: unknown configuration key",
                             "did you mean planner.iterations"]),
    ("iterations=3", ["did you mean planner.iterations"]),
    ("behaviors.pointng.speed=1", ["behaviors.pointing.speed"]),
    ("prediction.beta=1", ["prediction.beta_g", "prediction.beta_a"]),
    ("planner.iterations=3.5", ["--set planner.iterations=3.5: expected an integer",
                                "[1, 100000]"]),
    ("planner.iterations=abc", ["expected an integer"]),
    ("prediction.beta_a=x", ["--set prediction.beta_a=x: expected a number", "[0, 10]"]),
    ("behaviors.leading.kind=fly", ["one of drive, drive-then-beckon, drive-then-gesture"]),
    ("behaviors.leading.name=x", ["a name (not set by --set)"]),
    ("world.robot_xml=x.xml", ["optional model input"]),
    ("prediction.motion.speeds=[0,1]", ["expected 3 numbers"]),
    ("planner.iterations", ["expected KEY=VALUE"]),
    ("planner.iterations=", ["empty value"]),
])
def test_override_errors_name_the_key_and_close_matches(override, needles):
    with pytest.raises(GuideSimError) as e:
        DEFAULT_CONFIG.with_overrides([override])
    for n in needles:
        assert n in str(e.value), str(e.value)


def test_a_key_given_twice_and_bad_override_containers_are_refused():
    with pytest.raises(GuideSimError, match="given more than once"):
        DEFAULT_CONFIG.with_overrides(["planner.c=1", "planner.c=2"])
    with pytest.raises(GuideSimError, match="expected a list"):
        DEFAULT_CONFIG.with_overrides("planner.c=1")  # type: ignore[arg-type]
    with pytest.raises(GuideSimError, match="unknown configuration key"):
        DEFAULT_CONFIG.with_overrides({"planner.nope": 1})
    for value in (True, "3.5", 2.5, None, [30]):
        with pytest.raises(GuideSimError, match=r"planner\.iterations"):
            DEFAULT_CONFIG.with_overrides({"planner.iterations": value})
    for value in (1j, "abc", True, None):
        with pytest.raises(GuideSimError, match=r"prediction\.beta_a"):
            DEFAULT_CONFIG.with_overrides({"prediction.beta_a": value})


def test_records_refuse_bad_values_when_built_directly():
    with pytest.raises(ParameterError, match="legibility_gain"):
        Behavior("quick", legibility_gain=1.0)
    with pytest.raises(ParameterError, match="speed"):
        dataclasses.replace(POINTING, speed=1e6)
    with pytest.raises(ParameterError, match="kind"):
        Behavior("odd", kind="teleport")
    with pytest.raises(ParameterError, match="iterations"):
        MCTSParams(iterations=True)  # a bool is not a count
    with pytest.raises(ParameterError, match="planner"):
        TrialConfig(planner=None)  # type: ignore[arg-type]


@pytest.mark.processes
def test_importing_the_configuration_loads_neither_mujoco_nor_mink():
    code = ("import sys; import guide_sim.config.trial_config, guide_sim.trial.loop, "
            "guide_sim.study.report, guide_sim.env; "
            "from guide_sim.trial.loop import run_trial; from guide_sim.scene import load_scene; "
            "run_trial(load_scene('scene1'), 'apf', 0, kinematic=True); "
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'mujoco', 'mink'}))")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         check=True)
    assert out.stdout.strip() == "[]", out.stdout + out.stderr


def test_the_summary_records_every_key_and_the_digest_follows_overrides():
    c = DEFAULT_CONFIG.with_overrides(["base.braking=0.8", "visitor_body.turn_gain=5"])
    d = c.to_dict()
    assert d["base"]["braking"] == 0.8 and d["visitor_body"]["turn_gain"] == 5.0
    assert set(d["behaviors"]) == {"leading", "pointing", "beckoning"}
    assert d["behaviors"]["pointing"]["kind"] == "drive-then-gesture"
    assert json.loads(json.dumps(d)) == d
    assert c.digest() != DEFAULT_CONFIG.digest()


def test_hall_geometry_override_moves_the_aim_the_room_and_the_model(scene1):
    from guide_sim.trial.loop import ClosedLoop

    c = DEFAULT_CONFIG.with_overrides(["world.hall.board_center_z=1.7",
                                       "world.hall.board_width=2.0"])
    loop = ClosedLoop(scene1, 0, config=c, kinematic=True)
    ctx = loop.executor.context
    assert ctx.board_xyz[2] == pytest.approx(1.7)
    assert loop.scene.hall.board_width == 2.0 and scene1.hall.board_width == 1.2
    assert loop.scene.layout is scene1.layout  # the planner's grid does not depend on it
    default = ClosedLoop(scene1, 0, kinematic=True).executor.context
    assert default.board_xyz[2] == pytest.approx(1.45)
    # a wider panel takes more of the arm's room beside it
    b = scene1.destination
    probe = np.array(b.position) + 0.9 * np.array([-np.sin(b.facing_yaw), np.cos(b.facing_yaw)])
    probe = probe + 0.5 * np.array([np.cos(b.facing_yaw), np.sin(b.facing_yaw)])
    assert float(loop.scene.clearance(probe[None], boards=True)[0]) < float(
        scene1.clearance(probe[None], boards=True)[0])


# --- hostile: --set values that crash, hang or are silently wrong -----------------------------

@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """An empty current directory; the test checks that nothing appears in it."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


# (case, --set text, what the line names): every --set value the hostile round found
# accepted and then crashing, hanging or silently wrong, and variants of each.
BAD_SETS = [
    ("S09", "world.timestep=1", "[0.0001, 0.01] s"),
    ("S10", "world.timestep=0.05", "[0.0001, 0.01] s"),
    ("S47", "world.timestep=1e-7", "[0.0001, 0.01] s"),
    ("S50", "world.timestep=10", "[0.0001, 0.01] s"),
    ("S53", "world.timestep=0.5", "[0.0001, 0.01] s"),
    ("S09v", "world.timestep=0.006", "execution.control_dt"),
    ("S11", "execution.control_dt=1e-7", "[0.001, 0.1] s"),
    ("S12", "execution.control_dt=100", "[0.001, 0.1] s"),
    ("S12v", "execution.control_dt=0.003", "below execution.control_dt"),
    ("S13", "prediction.motion.t_per_step=1e-6", "[0.1, 10] s"),
    ("S13v", "prediction.motion.t_per_step=0.97", "whole number of control periods"),
    ("S14", "behaviors.leading.legibility_gain=0", "(1, 100]"),
    ("S14v", "behaviors.pointing.legibility_gain=1", "(1, 100]"),
    ("S15", "prediction.beta_a=1e300", "[0, 10]"),
    ("S15v", "prediction.beta_g=1e3", "[0, 10]"),
    ("S16", "cost.k_d=0", "(0, 1000000] m"),
    ("S17", "metrics.d_intimate=2", "below d_personal"),
    ("S17v", "metrics.d_personal=0.3", "below d_personal"),
    ("S05", "planner.batch=1000000000", "[1, 1024]"),
    ("S06", "planner.max_depth=100000000", "[1, 200]"),
    ("S06v", "planner.iterations=1000000000", "[1, 100000]"),
    ("S19", "world.hall.wall_height=0", "[0.1, 20] m"),
    ("S20", "world.hall.avoid_thickness=0", "[0.0005, 0.1] m"),
    ("S21", "world.hall.board_width=0", "[0.05, 10] m"),
    ("S21v", "world.hall.board_thickness=-1", "[0.005, 1] m"),
    ("S33", "prediction.motion.speeds=[0,0,0]", "at least one walking speed above 0"),
    ("S33v", "prediction.motion.speeds=[0,0.6,1e9]", "each in [0, 3] m/s"),
    ("S36", "prediction.area.dtheta=0", "[0.01, 3.141592654] rad"),
    ("S38", "prediction.k_n=0", "(0, 20] m"),
    ("nan", "planner.c=nan", "[0, 100]"),
    ("inf", "apf.k_att=inf", "[0, 10] m/s"),
    ("speed", "behaviors.pointing.speed=1e6", "(0, 5] m/s"),
    ("kind", "behaviors.pointing.kind=fly", "one of drive, drive-then-beckon, drive-then-gesture"),
    ("braking", "base.braking=0", "[0.05, 5] m/s^2"),
    ("yaw", "base.yaw_rate=-1", "(0, 10] rad/s"),
]


@pytest.mark.parametrize("case, text, needle", BAD_SETS, ids=[c for c, _, _ in BAD_SETS])
@pytest.mark.hostile
def test_run_set_refuses_before_anything_runs(workdir, case, text, needle):
    code, out, err = run_cli(["run", "scene1", "--kinematic", "--summary", "s.json",
                              "--set", text])
    line = assert_refused(code, err, f"--set {text.split('=')[0]}=", needle)
    assert "Traceback" not in line and out == ""
    assert listing(workdir) == set(), "nothing written"


@pytest.mark.parametrize("case, text, needle", BAD_SETS[::3], ids=[c for c, _, _ in BAD_SETS[::3]])
@pytest.mark.hostile
def test_experiment_set_refuses_before_anything_runs(workdir, case, text, needle):
    code, _, err = run_cli(["experiment", "--kinematic", "--scenes", "scene1", "--planners",
                            "apf", "--trials", "1", "--workers", "1", "--out", "o",
                            "--no-progress", "--set", text])
    assert_refused(code, err, needle)
    assert listing(workdir) == set()


@pytest.mark.hostile
def test_experiment_grid_cells_that_do_not_fit_together_are_refused(workdir):
    code, _, err = run_cli(["experiment", "--kinematic", "--scenes", "scene1", "--planners",
                            "apf", "--trials", "1", "--out", "o", "--no-progress",
                            "--set", "metrics.d_intimate=0.3,1.5"])
    assert_refused(code, err, "metrics.d_intimate=1.5", "below d_personal")
    assert listing(workdir) == set()


@pytest.mark.parametrize("argv, needles", [
    (["--set", "planner.iteration=30"], ["did you mean planner.iterations"]),
    (["--set", "planner.iterations=3.5"], ["expected an integer"]),
    (["--set", "planner.iterations=30", "--set", "planner.iterations=40"],
     ["given more than once"]),
    (["--set", "planner.iterations=30,40"], ["expected an integer"]),
    (["--set", "behaviors.leading.name=fast"], ["not set by --set"]),
    (["--set", "=3"], ["expected KEY=VALUE"]),
])
@pytest.mark.hostile
def test_run_set_bad_keys_and_types(workdir, argv, needles):
    code, _, err = run_cli(["run", "scene1", "--kinematic", "--summary", "s.json", *argv])
    assert_refused(code, err, *needles)
    assert listing(workdir) == set()


@pytest.mark.hostile
def test_run_set_changes_the_result_and_is_recorded_in_the_summary(workdir):
    assert run_cli(["run", "scene1", "--kinematic", "--summary", "d.json"])[0] == 0
    code, _, err = run_cli(["run", "scene1", "--kinematic", "--summary", "s.json",
                            "--set", "planner.iterations=30"])
    assert code == 0, err
    base = json.loads((workdir / "d.json").read_text())
    s = json.loads((workdir / "s.json").read_text())
    assert s["config"]["planner"]["iterations"] == 30
    assert base["config"]["planner"]["iterations"] == 300
    assert s["mcts_iterations"] == 30.0 and base["mcts_iterations"] == 300.0
    assert s["config_digest"] != base["config_digest"]
    moved = [k for k in ("arrival_time", "ambiguity_ratio", "path_length", "guide_cost",
                         "behavior_time") if s[k] != base[k]]
    assert moved, "30 iterations plan differently from 300"

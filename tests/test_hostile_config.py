"""Hostile configuration values (the S and N cases of the second hostile round, with variants):
`run --set`, `experiment --set` and the Gymnasium environment refuse each one before anything
runs, in one line naming the key, the value and what is accepted; exit 2; nothing written."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import gymnasium
import numpy as np
import pytest
from gymnasium.error import InvalidAction

import guide_sim.env  # noqa: F401  (registers guide_sim/Guide-v0)
from guide_sim.cli import main
from guide_sim.common.errors import GuideSimError
from guide_sim.env import GuideEnv


def run_cli(argv: list[str]) -> tuple[int, str, str]:
    """(exit status, stdout, stderr) of ``guide-sim argv`` in this process."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = main(argv)
        except SystemExit as e:  # argparse
            code = int(e.code or 0)
    return code, out.getvalue(), err.getvalue()


def listing(d: Path) -> set[str]:
    return {str(p.relative_to(d)) for p in d.rglob("*")}


def assert_refused(code: int, err: str, *needles: str) -> str:
    """Exit 2, exactly one line on stderr (containing every needle), no traceback."""
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1, err
    assert lines[0].startswith("guide-sim: error: "), lines[0]
    for n in needles:
        assert n in lines[0], (n, lines[0])
    return lines[0]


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
def test_run_set_refuses_before_anything_runs(workdir, case, text, needle):
    code, out, err = run_cli(["run", "scene1", "--kinematic", "--summary", "s.json",
                              "--set", text])
    line = assert_refused(code, err, f"--set {text.split('=')[0]}=", needle)
    assert "Traceback" not in line and out == ""
    assert listing(workdir) == set(), "nothing written"


@pytest.mark.parametrize("case, text, needle", BAD_SETS[::3], ids=[c for c, _, _ in BAD_SETS[::3]])
@pytest.mark.processes
def test_experiment_set_refuses_before_anything_runs(workdir, case, text, needle):
    code, _, err = run_cli(["experiment", "--kinematic", "--scenes", "scene1", "--planners",
                            "apf", "--trials", "1", "--workers", "1", "--out", "o",
                            "--no-progress", "--set", text])
    assert_refused(code, err, needle)
    assert listing(workdir) == set()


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
def test_run_set_bad_keys_and_types(workdir, argv, needles):
    code, _, err = run_cli(["run", "scene1", "--kinematic", "--summary", "s.json", *argv])
    assert_refused(code, err, *needles)
    assert listing(workdir) == set()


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


# --- the Gymnasium environment (N cases) -----------------------------------------------------


@pytest.mark.parametrize("kw, needle", [
    ({"time_limit": math.inf}, "time_limit"),            # N28
    ({"time_limit": 1e9}, "time_limit"),                 # N29
    ({"time_limit": "10"}, "time_limit"),                # N30
    ({"time_limit": 1e-9}, "time_limit"),                # N31
    ({"time_limit": True}, "time_limit"),
    ({"time_limit": math.nan}, "time_limit"),
    ({"render_mode": "human"}, "render_mode"),           # N40 (direct)
    ({"config": {"planner.iterations": 30}}, "config: expected"),
    ({"overrides": ["world.timestep=1"]}, "overrides world.timestep=1"),
    ({"overrides": {"planner.iterations": 1e9}}, "overrides planner.iterations"),
    ({"overrides": {"planner.iteration": 30}}, "did you mean planner.iterations"),
    ({"overrides": "planner.iterations=30"}, "expected a list"),
])
@pytest.mark.physics
def test_environment_arguments_refused(kw, needle):
    with pytest.raises(GuideSimError, match=needle.replace(".", r"\.").replace("(", r"\(")):
        GuideEnv(**({"scene": "scene1", "plant": "kinematic"} | kw))


@pytest.mark.physics
def test_human_render_mode_through_make_is_refused_not_wrapped():  # N40
    with pytest.raises(GuideSimError, match="render_mode: unknown 'human'"):
        gymnasium.make("guide_sim/Guide-v0", scene="scene1", plant="kinematic",
                       render_mode="human")


@pytest.mark.parametrize("seed", [True, False, -1, 2**63, 1.5, "0", np.float64(2.0)])
@pytest.mark.physics
def test_reset_seed_must_be_an_integer(seed):  # N21
    env = GuideEnv("scene1", "kinematic")
    with pytest.raises(GuideSimError, match="reset: seed"):
        env.reset(seed=seed)
    assert env.reset(seed=np.int64(3))[1]["trial_seed"] == 3


@pytest.mark.parametrize("target", [
    ["1", "2"],                                   # N10
    np.array(["1", "2"]),
    np.array([1 + 2j, 0.0]),                      # N11
    [1 + 2j, 0.0],
    [True, False],
    np.array([True, False]),
    [[1.0, 2.0]],
    np.array([np.inf, 0.0]),
])
@pytest.mark.physics
def test_action_targets_of_the_wrong_type_are_invalid(target):
    env = GuideEnv("scene1", "kinematic")
    env.reset(seed=0)
    with pytest.raises(InvalidAction, match=r"action\['target'\]"):
        env.step({"behavior": 0, "target": target})


@pytest.mark.physics
def test_environment_overrides_reach_the_trial_and_its_summary():
    env = gymnasium.make("guide_sim/Guide-v0", scene="scene1", plant="kinematic",
                         time_limit=3.0, overrides={"planner.iterations": 30,
                                                    "behaviors.pointing.legibility_gain": "8"})
    inner = env.unwrapped
    assert inner.config.planner.iterations == 30
    assert inner.config.behaviors.pointing.legibility_gain == 8.0
    env.reset(seed=0)
    while True:
        *_, term, trunc, info = env.step({"behavior": 1, "target": np.array([1.0, 0.0])})
        if term or trunc:
            break
    assert info["summary"]["config"]["behaviors"]["pointing"]["legibility_gain"] == 8.0

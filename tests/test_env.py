"""The Gymnasium environment guide_sim/Guide-v0: API, seeding, vector envs, reward, and the
shipped guides acting through it exactly as in `guide-sim run`."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
import warnings

import gymnasium
import numpy as np
import pytest
from gymnasium.error import InvalidAction, ResetNeeded
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AsyncVectorEnv, SyncVectorEnv

from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import TrialConfig
from guide_sim.env import ENV_ID, EnvParams, GuideEnv, GuidePolicy
from guide_sim.env.spaces import LocalGrid
from guide_sim.summary.guide_cost import GuideCost
from guide_sim.summary.results import WALL_CLOCK_FIELDS, TrialResult
from guide_sim.trial.loop import run_trial
from planner.mcts_guide import MCTSParams

CONFIG = TrialConfig(planner=MCTSParams(iterations=100, time_budget=30.0))
"""A search that never hits its time budget (so a trial depends on its seed alone)."""


def _make(**kw) -> gymnasium.Env:
    return gymnasium.make(ENV_ID, **({"scene": "scene1", "plant": "kinematic"} | kw))


def _strip(summary: dict) -> dict:
    return {k: v for k, v in summary.items() if k not in WALL_CLOCK_FIELDS}


def _episode(env: gymnasium.Env, seed: int, act) -> tuple[list, list, dict, bool, bool]:
    """Run one episode; ``act(obs, info)`` gives each action. Returns the observations,
    rewards, the final info and the last terminated / truncated flags."""
    obs, info = env.reset(seed=seed)
    observations, rewards = [obs], []
    while True:
        obs, reward, terminated, truncated, info = env.step(act(obs, info))
        observations.append(obs)
        rewards.append(reward)
        if terminated or truncated:
            return observations, rewards, info, terminated, truncated


def _decision_walk(result: TrialResult, ticks: int) -> np.ndarray:
    """The visitor's position at the end of each decision period (the last one may be cut
    short by the arrival), from the control-rate trajectory."""
    xy = result.trajectory.visitor_xy
    ends = list(range(ticks - 1, len(xy), ticks))
    if not ends or ends[-1] != len(xy) - 1:
        ends.append(len(xy) - 1)
    return xy[ends]


@pytest.mark.parametrize("plant", ["kinematic", "physics"])
@pytest.mark.physics
def test_check_env_passes(plant):
    env = _make(time_limit=5.0, plant=plant)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        check_env(env.unwrapped, skip_render_check=True)  # rendering: the subprocess test
    messages = [str(w.message) for w in caught]
    # Only the advice to normalise Box actions (ours are metres, docs/environment.md).
    assert all("recommend using a symmetric and normalized space" in m for m in messages), \
        messages


def test_the_same_seed_gives_the_same_episode_and_another_seed_another():
    def run(seed: int):
        env = _make(time_limit=8.0)
        env.action_space.seed(7)
        return _episode(env, seed, lambda obs, info: env.action_space.sample())

    a, b, c = run(3), run(3), run(4)
    assert len(a[0]) == len(b[0]) == 9  # reset + 8 one-second decision periods
    for oa, ob in zip(a[0], b[0], strict=True):
        for k in oa:
            np.testing.assert_array_equal(oa[k], ob[k])
    assert a[1] == b[1]
    assert _strip(a[2]["summary"]) == _strip(b[2]["summary"])
    assert a[2]["summary"]["seed"] == 3
    assert any(not np.array_equal(x["visitor"], y["visitor"]) for x, y in zip(a[0], c[0],
                                                                            strict=True))


def test_an_unseeded_reset_draws_the_trial_seed_from_the_seeded_generator():
    env = _make()
    env.reset(seed=11)
    s1 = env.reset()[1]["trial_seed"]
    env.reset(seed=11)
    assert env.reset()[1]["trial_seed"] == s1
    assert env.reset(seed=5)[1]["trial_seed"] == 5


def _fixed_actions(n: int) -> list[dict]:
    rng = np.random.default_rng(0)
    return [{"behavior": int(rng.integers(2)), "target": rng.uniform(-2.5, 2.5, 2)}
            for _ in range(n)]


@pytest.mark.parametrize("vector", [SyncVectorEnv, AsyncVectorEnv])
@pytest.mark.processes
def test_vector_envs_step_each_trial_as_a_single_env_would(vector):
    actions = _fixed_actions(4)
    seeds = [1, 2]
    single = []
    for s in seeds:
        env = _make(time_limit=4.0)
        env.reset(seed=s)
        single.append([env.step(a)[1] for a in actions])

    def factory():  # a fresh process finds the environment by its module-prefixed id
        return gymnasium.make(f"guide_sim.env:{ENV_ID}", scene="scene1", plant="kinematic",
                              time_limit=4.0)

    venv = vector([factory, factory])
    try:
        obs, _ = venv.reset(seed=seeds)
        assert obs["grid"].shape == (2, 2, 41, 41)
        rewards, truncated = [], None
        for a in actions:
            batch = {"behavior": np.array([a["behavior"]] * 2),
                     "target": np.stack([a["target"]] * 2)}
            _, r, _, truncated, info = venv.step(batch)
            rewards.append(r)
    finally:
        venv.close()
    np.testing.assert_array_equal(np.array(rewards).T, np.array(single))
    assert truncated.all() and info["_summary"].all()
    assert list(info["summary"]["seed"]) == seeds


def test_return_is_minus_the_guide_cost_of_the_visitors_walk(scene1):
    env = _make(config=CONFIG, planner="mcts")
    policy = GuidePolicy.from_registry("mcts", env)
    _, rewards, info, terminated, truncated = _episode(env, 2, lambda obs, i: policy.act(i))
    assert terminated and not truncated and info["summary"]["success"]
    result = env.unwrapped.result
    ticks = round(CONFIG.decision_period / CONFIG.execution.control_dt)
    walk = _decision_walk(result, ticks)
    assert len(walk) == len(rewards) == info["summary"]["decisions"]
    final = GuideCost(scene1, CONFIG).terms(walk).final
    assert sum(rewards) == pytest.approx(-final, rel=1e-12)
    assert all(r < 0 for r in rewards)


def test_truncated_at_the_time_limit_with_the_summary():
    env = _make(time_limit=3.0)
    env.reset(seed=0)
    flags = [env.step({"behavior": 0, "target": np.zeros(2)})[2:4] for _ in range(3)]
    assert flags == [(False, False), (False, False), (False, True)]
    summary = env.unwrapped.result.summary
    assert summary.time_limit == 3.0 and not summary.success and summary.decisions == 3
    with pytest.raises(ResetNeeded):
        env.unwrapped.step({"behavior": 0, "target": np.zeros(2)})


@pytest.mark.parametrize("planner, seed, plant", [
    ("mcts", 0, "kinematic"), ("mcts", 4, "kinematic"), ("apf", 1, "kinematic"),
    ("mcts-beckoning", 0, "kinematic"), ("mcts", 0, "physics")])
@pytest.mark.physics
def test_a_guide_through_the_env_is_the_same_trial_as_guide_sim_run(planner, seed, plant):
    env = _make(config=CONFIG, planner=planner, plant=plant,
                time_limit=6.0 if plant == "physics" else None)
    policy = GuidePolicy.from_registry(planner, env)
    *_, info, _, _ = _episode(env, seed, lambda obs, i: policy.act(i))
    ref = run_trial(env.unwrapped.scene, planner, seed, config=CONFIG,
                    kinematic=plant == "kinematic").summary.to_dict()
    through_env = _strip(info["summary"])
    # The search statistics are the guide's, not part of the action: the policy keeps them.
    iterations = np.mean(policy.iterations) if policy.iterations else None
    through_env |= {"mcts_iterations": iterations,
                    "time_capped_decisions": sum(policy.time_capped)}
    assert through_env == _strip(ref)
    assert policy.clipped == 0
    if planner == "mcts":
        assert ref["behavior_time"].get("pointing", 0.0) > 0  # gestures went through too
        assert ref["utterances"] > 0
    if planner == "mcts-beckoning":
        assert ref["behavior_time"].get("beckoning", 0.0) > 0  # and calls


def test_observation_units_and_the_local_grid(scene1):
    env = _make()
    obs, info = env.reset(seed=0)
    x0, y0 = scene1.task.robot_start
    np.testing.assert_array_equal(obs["robot"], [x0, y0, 0.0])
    np.testing.assert_array_equal(obs["visitor"], scene1.task.human_start)
    np.testing.assert_array_equal(obs["visitor_velocity"], [0.0, 0.0])
    np.testing.assert_array_equal(obs["destination"], scene1.destination.view_point)
    g = obs["grid"]
    c = 20  # centre cell of 41, at the robot; cell (i, j) at robot + ((j - c), (i - c)) 0.2 m
    assert g[:, c, c].tolist() == [0, 0]
    assert g[0, :, : c - 12].all()  # x = 2.5 - 2.6 m and less: outside the hall (x < 0)
    assert g[0, c - 12, c + 5] == 1  # (3.5, 2.6): inside the round display case at (3.5, 2.5)
    assert not g[1].any()  # the wet floor starts at x = 7.2, beyond the grid's 4.5 m
    grid = LocalGrid(scene1.layout, EnvParams())(np.array([7.0, 7.0]))
    assert grid[1, c, c + 8] == 1 and grid[1, c, c - 5] == 0  # x = 8.6 inside, 6.0 outside
    assert grid[1].sum() > 100
    obs1, *_ = env.step({"behavior": 0, "target": np.array([2.0, 0.0])})
    moved = obs1["visitor"] - obs["visitor"]
    np.testing.assert_allclose(obs1["visitor_velocity"], moved / 1.0, atol=1e-9)
    assert obs1["time"][0] == pytest.approx(1.0)
    assert set(info["guide_observation"]) == {"time", "visitor_history_xy", "robot_xy", "seed"}


@pytest.mark.parametrize("action, what", [
    ({"behavior": 3, "target": np.zeros(2)}, "action['behavior']"),
    ({"behavior": -1, "target": np.zeros(2)}, "action['behavior']"),
    ({"behavior": "leading", "target": np.zeros(2)}, "action['behavior']"),
    ({"behavior": 0, "target": np.array([17.0, 0.0])}, "action['target']"),
    ({"behavior": 0, "target": np.array([np.nan, 0.0])}, "action['target']"),
    ({"behavior": 0, "target": np.zeros(3)}, "action['target']"),
    ({"behavior": 0}, "keys 'behavior' and 'target'"),
    (np.zeros(3), "keys 'behavior' and 'target'"),
])
def test_an_action_outside_the_space_is_refused(action, what):
    env = GuideEnv("scene1", "kinematic")
    env.reset(seed=0)
    with pytest.raises(InvalidAction, match=what.replace("[", r"\[")):
        env.step(action)
    assert env.step({"behavior": 1, "target": [1.0, -1.0]})[0] in env.observation_space


@pytest.mark.parametrize("kw, message", [
    ({"plant": "rigid"}, "plant: unknown 'rigid'"),
    ({"visitor": "nobody"}, "visitor: unknown 'nobody'"),
    ({"scene": "no_such_scene"}, "no such scene"),
    ({"time_limit": 0.0}, "time_limit"),
    ({"render_mode": "human"}, "render_mode"),
])
def test_bad_arguments_are_refused_with_their_name(kw, message):
    with pytest.raises(GuideSimError, match=message):
        GuideEnv(**({"scene": "scene1", "plant": "kinematic"} | kw))


def test_step_before_reset_is_refused():
    with pytest.raises(ResetNeeded):
        GuideEnv("scene1", "kinematic").step({"behavior": 0, "target": np.zeros(2)})


RENDER_SCRIPT = r"""
import json, os, warnings
import gymnasium
from gymnasium.utils.env_checker import check_env
import numpy as np

# Found without importing guide_sim.env first; that import sets MUJOCO_GL=egl (headless).
env = gymnasium.make("guide_sim.env:guide_sim/Guide-v0", scene="scene1", plant="kinematic",
                     time_limit=5.0, render_mode="rgb_array")
check_env(env.unwrapped)  # with the rendering checks
out = {"gl": os.environ.get("MUJOCO_GL")}
for plant in ("physics", "kinematic"):
    env = gymnasium.make("guide_sim/Guide-v0", scene="scene1", plant=plant,
                         time_limit=5.0, render_mode="rgb_array")
    obs, info = env.reset(seed=0)
    first = env.render()
    obs, r, term, trunc, info = env.step({"behavior": 0, "target": np.array([2.5, 0.0])})
    img = env.render()
    env.close()
    out[plant] = {"shape": list(img.shape), "dtype": str(img.dtype),
                  "changed": float(np.abs(img.astype(int) - first).mean()),
                  "colours": int(len(np.unique(img.reshape(-1, 3), axis=0))),
                  "robot": obs["robot"].tolist(), "reward": r,
                  "in_space": bool(obs in env.observation_space)}
print(json.dumps(out))
"""


@pytest.mark.processes
def test_physics_and_kinematic_render_headless_and_pass_check_env_with_rendering():
    env = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    proc = subprocess.run([sys.executable, "-c", RENDER_SCRIPT], capture_output=True, text=True,
                          env=env, check=False, timeout=300)
    assert proc.returncode == 0, proc.stderr
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["gl"] == "egl"
    for plant in ("physics", "kinematic"):
        r = out[plant]
        assert r["shape"] == [480, 640, 3] and r["dtype"] == "uint8"
        assert r["colours"] > 100  # a scene, not a blank frame
        assert r["changed"] > 0.0  # the bodies moved between the frames
        assert r["in_space"] and r["reward"] < 0
    assert out["physics"]["robot"][0] > 2.6  # the base drove towards its target


# --- hostile: arguments, seeds and actions the environment refuses ----------------------------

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
@pytest.mark.hostile
def test_environment_arguments_refused(kw, needle):
    with pytest.raises(GuideSimError, match=needle.replace(".", r"\.").replace("(", r"\(")):
        GuideEnv(**({"scene": "scene1", "plant": "kinematic"} | kw))


@pytest.mark.hostile
def test_human_render_mode_through_make_is_refused_not_wrapped():  # N40
    with pytest.raises(GuideSimError, match="render_mode: unknown 'human'"):
        gymnasium.make("guide_sim/Guide-v0", scene="scene1", plant="kinematic",
                       render_mode="human")


@pytest.mark.parametrize("seed", [True, False, -1, 2**63, 1.5, "0", np.float64(2.0)])
@pytest.mark.hostile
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
@pytest.mark.hostile
def test_action_targets_of_the_wrong_type_are_invalid(target):
    env = GuideEnv("scene1", "kinematic")
    env.reset(seed=0)
    with pytest.raises(InvalidAction, match=r"action\['target'\]"):
        env.step({"behavior": 0, "target": target})


@pytest.mark.hostile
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


# --- hostile overrides: numpy values as the command line takes numbers ------------------------


@pytest.mark.hostile
@pytest.mark.parametrize(("key", "value", "expected"), [
    ("prediction.motion.speeds", np.array([0.0, 0.6, 1.2]), (0.0, 0.6, 1.2)),
    ("prediction.motion.speeds", np.array([0, 1, 2], dtype=np.int32), (0.0, 1.0, 2.0)),
    ("prediction.motion.speeds", [np.float32(0.0), np.float64(0.5), 1], (0.0, 0.5, 1.0)),
    ("gesture.natural_pose", np.zeros(6), (0.0,) * 6),
    ("execution.arm_gestures", np.bool_(False), False),
    ("execution.arm_gestures", np.array(True), True),
    ("planner.iterations", np.int64(30), 30),
    ("planner.iterations", np.uint16(30), 30),
    ("cost.w_d", np.float32(0.5), 0.5),
    ("cost.w_d", np.float64(2.0), 2.0),
    ("cost.w_d", np.int8(3), 3.0),
    ("cost.w_d", np.array(4.0), 4.0),
])
def test_overrides_take_numpy_scalars_and_arrays_as_numbers(key, value, expected):
    env = GuideEnv("scene1", "kinematic", overrides={key: value})
    got = env.config
    for part in key.split("."):
        got = getattr(got, part)
    assert got == expected and type(got) is type(expected)
    assert json.loads(json.dumps(env.config.to_dict()))  # plain values, written as JSON


@pytest.mark.hostile
@pytest.mark.parametrize(("overrides", "words"), [
    ({"prediction.motion.speeds": np.array([[0.0, 0.6, 1.2]])}, "3 numbers"),
    ({"prediction.motion.speeds": np.array([0.0, 0.6])}, "3 numbers"),
    ({"prediction.motion.speeds": np.array(["a", "b", "c"])}, "3 numbers"),
    ({"execution.arm_gestures": np.int64(1)}, "true or false"),
    ({"planner.iterations": np.float64(30.5)}, "an integer"),
    ({"planner.iterations": np.float64(30.0)}, "an integer"),
    ({"cost.w_d": np.complex128(1j)}, "a number"),
    ({"cost.w_d": np.float64("nan")}, "a number"),
    ({"cost.w_d": np.array([1.0, 2.0])}, "a number"),
    ({"cost.w_d": None}, "a number"),
    ({"cost.w_d": {"a": 1}}, "a number"),
    (5, "a list of KEY=VALUE texts or a mapping"),
    ("cost.w_d=1", "a list of KEY=VALUE texts or a mapping"),
])
def test_overrides_of_the_wrong_type_are_refused_with_the_documented_error(overrides, words):
    with pytest.raises(GuideSimError) as e:
        GuideEnv("scene1", "kinematic", overrides=overrides)
    text = str(e.value)
    assert text.startswith("overrides") and words in text and "\n" not in text

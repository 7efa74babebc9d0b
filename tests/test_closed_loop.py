"""Closed-loop physics trials, their summaries, recordings and bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from guide_sim.recording.reader import read_recording
from guide_sim.scene import SCENES_DIR, load_scene
from guide_sim.sim.arm.gestures import pointing_error_deg
from guide_sim.sim.plants.mujoco_plant import MujocoPlant
from guide_sim.summary.results import WALL_CLOCK_FIELDS
from guide_sim.trial.loop import Speech, TrialHooks, run_trial

SHORT = 12.0  # s of simulated time per test trial

FIELDS = ("scene", "planner", "seed", "success", "arrival_time", "duration", "time_limit",
          "ambiguity_ratio", "discomfort_intimate_ratio", "discomfort_personal_ratio",
          "behavior_time", "decisions", "plan_latency_ms", "mcts_iterations", "collisions",
          "sim_time", "wall_time", "min_distance", "path_length", "time_not_moving")


@pytest.fixture(scope="module")
def short_scene(tmp_path_factory):
    text = (SCENES_DIR / "scene1.toml").read_text().replace("time_limit = 90.0",
                                                            f"time_limit = {SHORT}")
    path = tmp_path_factory.mktemp("scenes") / "scene1.toml"
    path.write_text(text)
    return load_scene(path)


def _cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "guide_sim", *args], capture_output=True,
                          text=True, check=False, cwd=cwd)


@pytest.mark.parametrize("planner", ["mcts", "mcts-leading", "apf"])
@pytest.mark.physics
def test_short_physics_trial_has_every_field_in_range(short_scene, planner):
    s = run_trial(short_scene, planner, 3).summary.to_dict()
    for f in FIELDS:
        assert f in s, f
    assert s["planner"] == planner and s["kinematic"] is False
    assert 0 < s["duration"] <= SHORT + 1e-9 and s["sim_time"] == pytest.approx(s["duration"])
    for f in ("ambiguity_ratio", "discomfort_intimate_ratio", "discomfort_personal_ratio"):
        assert 0.0 <= s[f] <= 1.0
    assert s["discomfort_intimate_ratio"] <= s["discomfort_personal_ratio"]
    assert sum(s["behavior_time"].values()) == pytest.approx(s["duration"])
    assert s["decisions"] == pytest.approx(s["duration"], abs=1.0)
    assert set(s["collisions"]) >= {"robot_obstacle", "robot_human"}
    assert s["collisions"]["robot_obstacle"] == 0
    assert s["min_distance"] > 0.45, "the base never drives into the visitor"
    if planner == "apf":
        assert s["mcts_iterations"] is None and set(s["behavior_time"]) == {"leading"}
    else:
        assert s["mcts_iterations"] == 300


@pytest.mark.physics
def test_same_seed_same_summary_different_seed_differs(short_scene):
    def strip(d):
        return {k: v for k, v in d.items() if k not in WALL_CLOCK_FIELDS}

    a = strip(run_trial(short_scene, "mcts", 5).summary.to_dict())
    b = strip(run_trial(short_scene, "mcts", 5).summary.to_dict())
    c = strip(run_trial(short_scene, "mcts", 6).summary.to_dict())
    assert a == b
    assert a != c


@pytest.mark.physics
def test_pointing_axis_hits_its_target_and_arms_rest_while_leading(short_scene):
    """While a gesture is executed (servo targets at the IK solution, arm joints still,
    the base not turning: one turning to its facing has the arm solved for where it will
    stand), the
    hand's pointing axis is within 5 degrees of its target in the simulated state; while
    leading, both arms settle at rest once lowered (a gesture's duration and the servos'
    settling). Two seeds."""
    errors, rest_dev = [], []
    pointing = 0.0
    for seed in (1, 2):
        plant = MujocoPlant(short_scene)
        rest = plant.solver.rest_pose("left")
        lowered = plant.solver.params.gesture_duration + 0.3  # time to lower the arm, settle
        state = {"leading_since": None}

        def on_tick(p, rest=rest, lowered=lowered, state=state):
            g = (p.gesture_motion.aim_xyz if p.gesture_motion is not None else None)
            if g is not None and p.gesturing_arm is not None:
                state["leading_since"] = None
                arm = p.gesturing_arm
                u = p.robot.arm_actuator_ids(arm)
                executed = np.abs(p.data.ctrl[u] - p.arm_goal(arm)).max() < 1e-9
                still = abs(p.robot.base_velocity(p.data)[2]) < 0.1  # not turning
                if executed and still and np.abs(p.robot.arm_qvel(p.data, arm)).max() < 0.1:
                    errors.append(pointing_error_deg(p.model, p.data, arm, g))
            elif g is None:
                if state["leading_since"] is None:
                    state["leading_since"] = p.sim_time
                if p.sim_time - state["leading_since"] > lowered:
                    for side in ("left", "right"):
                        rest_dev.append(np.abs(p.robot.arm_qpos(p.data, side) - rest).max())

        result = run_trial(short_scene, "mcts", seed, plant=plant,
                           hooks=TrialHooks(on_tick=on_tick))
        pointing += result.summary.behavior_time.get("pointing", 0)
    assert pointing > 0
    assert len(errors) >= 5, "executed pointing gestures were observed"
    assert max(errors) <= 5.0, max(errors)
    assert rest_dev and max(rest_dev) < 0.05


@pytest.mark.processes
def test_run_records_an_rrd_that_reads_back(tmp_path, short_scene):
    rrd, js = tmp_path / "t.rrd", tmp_path / "t.json"
    out = _cli("run", short_scene.path, "--seed", "1", "--record", str(rrd), "--summary", str(js))
    assert out.returncode == 0, out.stderr
    assert "SUCCESS" in out.stdout or "FAILURE" in out.stdout
    summary = json.loads(js.read_text())
    rec = read_recording(rrd)
    ticks = round(summary["duration"] / 0.02)
    # MuJoCo body names carry the attach prefix "robot/": it is a level of the entity tree.
    assert not any("\\" in e for e in rec.entities)
    robot = {e for e in rec.rows if e.startswith("world/robot/")}
    assert {"world/robot/base", "world/robot/torso", "world/robot/left_forearm",
            "world/robot/right_forearm"} <= robot
    for e in [*robot, "world/visitor/visitor"]:
        assert rec.rows[e]["sim_time"] == ticks, e
    assert {"world/boards/A", "world/avoid/0", "planner/plan/robot", "planner/fan",
            "log/speech"} <= set(rec.entities)
    assert rec.rows["planner/fan"]["sim_time"] == summary["decisions"]
    speech = rec.values("log/speech", "TextLog:text")
    assert len(speech) == summary["utterances"] > 0 and "board c" in speech[0][0].lower()
    # Every control period of a gesture: the executed ray, its aim, where the visitor reads
    # it to land, and the error's time series (broken by a NaN where each gesture ends).
    rays = rec.rows["world/pointing/ray"]["sim_time"]
    assert rays > 0 and rec.rows["world/pointing/perceived"]["sim_time"] == rays
    errors = [v[0] for v in rec.values("metrics/pointing_error_deg", "Scalars:scalars")]
    held = [e for e in errors if e == e]
    assert len(held) == rays and min(held) < 5.0 and len(errors) > len(held)
    origins = np.array(rec.values("world/pointing/ray", "Arrows3D:origins"))[:, 0]
    assert origins[:, 2].min() > 0.2 and origins[:, 2].max() < 1.8, "from the fingertip"
    # The same seed without recording gives the same summary.
    out2 = _cli("run", short_scene.path, "--seed", "1", "--summary", str(tmp_path / "u.json"))
    assert out2.returncode == 0
    again = json.loads((tmp_path / "u.json").read_text())
    for k in WALL_CLOCK_FIELDS:
        summary.pop(k), again.pop(k)
    assert summary == again


@pytest.mark.parametrize(("args", "needle"), [
    (["run", "nosuchscene"], "no such scene file"),
    (["run", "scene1", "--planner", "greedy"], "--planner"),
    (["run", "scene1", "--record", "/nonexistent/dir/x.rrd"], "--record"),
    (["run", "scene1", "--summary", "/nonexistent/dir/x.json"], "--summary"),
])
@pytest.mark.processes
def test_bad_input_exits_2_with_one_line(args, needle):
    out = _cli(*args)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0] and "Traceback" not in out.stderr


@pytest.mark.processes
def test_broken_scene_leaves_no_partial_files(tmp_path):
    bad = tmp_path / "broken.toml"
    bad.write_text("[hall\nsize = [1, 2]\n")
    rrd = tmp_path / "x.rrd"
    out = _cli("run", str(bad), "--record", str(rrd), "--summary", str(tmp_path / "x.json"))
    assert out.returncode == 2 and "TOML syntax error" in out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["broken.toml"]


@pytest.mark.processes
def test_export_mjcf_and_gesture_commands(tmp_path):
    out = _cli("export-mjcf", "scene1", "-o", str(tmp_path / "s.xml"))
    assert out.returncode == 0 and Path(tmp_path / "s.xml").exists()
    out = _cli("gesture", "scene1", "--target", "C", "--json")
    assert out.returncode == 0, out.stderr
    g = json.loads(out.stdout)
    assert g["pointing_error_deg"] <= 3.0 and g["arm"] in ("left", "right")
    bad = _cli("gesture", "scene1", "--target", "Z")
    assert bad.returncode == 2 and "unknown board" in bad.stderr


def test_speech_says_a_sentence_once_per_gesture():
    """Speech.say: a gesture step that continues one repeats no sentence; a change, or a step
    after one that did not gesture, says it again (and tells the hook)."""
    heard = []
    speech = Speech(on_utterance=lambda t, text: heard.append((t, text)))
    speech.say(0.0, "Board C is there.", continuing_gesture=False)
    speech.say(1.0, "Board C is there.", continuing_gesture=True)
    speech.say(2.0, None, continuing_gesture=False)
    speech.say(3.0, "Board C is there.", continuing_gesture=False)
    speech.say(4.0, "Follow me.", continuing_gesture=True)
    assert speech.said == heard == [(0.0, "Board C is there."), (3.0, "Board C is there."),
                                    (4.0, "Follow me.")]


@pytest.mark.physics
def test_pointing_steps_point_right_and_report_it(short_scene):
    """With the base kept on its heading the arm holds its target: the summary's pointing
    fields, measured on the executed ray, meet issue 19's targets on these trials, and the
    same numbers are null in a kinematic trial (no arm is simulated)."""
    within, onsets = [], []
    for seed in (1, 2):
        s = run_trial(short_scene, "mcts", seed).summary
        assert s.behavior_time.get("pointing", 0) > 0
        within.append(s.pointing_within_5deg)
        onsets.append(s.gesture_onset_s["mean"])
        assert 0 <= s.pointing_error_deg["mean"] <= s.pointing_error_deg["p90"]
        assert 0 < s.gesture_onset_s["mean"] <= s.gesture_onset_s["max"] <= 1.0 + 1e-9
    assert min(within) >= 0.9 and np.median(onsets) <= 1.0
    k = run_trial(short_scene, "mcts", 1, kinematic=True).summary
    assert k.pointing_error_deg is k.pointing_within_5deg is k.gesture_onset_s is None


@pytest.mark.physics
def test_without_arm_gestures_the_visitor_is_guided_worse(scenes):
    """The ablation (execution.arm_gestures false): the robot still stops and speaks at its
    pointing steps, its arms stay down, and the model visitor, perceiving no pointing ray,
    spends more time in the avoid areas than with the same seeds and the gestures on. Six
    paired trials of scene2 (seeds 1-6; with the gestures on none enters the cordoned zone,
    off four of them do, 0.1-0.35 of the time; since the visitor's body yields to the robot
    instead of shoving it, seeds 1 and 3 keep out of it either way)."""
    from guide_sim.config.trial_config import TrialConfig

    off = TrialConfig().with_overrides(["execution.arm_gestures=false"])
    raised = []

    def on_tick(p):
        if p.gesturing_arm is not None:
            raised.append(p.sim_time)

    worse = []
    for seed in (1, 2, 3, 4, 5, 6):
        on = run_trial(scenes["scene2"], "mcts", seed).summary
        without = run_trial(scenes["scene2"], "mcts", seed, config=off,
                            hooks=TrialHooks(on_tick=on_tick)).summary
        assert without.behavior_time.get("pointing", 0) > 0 and without.utterances > 0
        assert without.pointing_within_5deg is None and without.gesture_onset_s is None
        worse.append(without.ambiguity_ratio - on.ambiguity_ratio)
    assert raised == [], "no arm is raised without arm gestures"
    assert np.mean(worse) > 0.05 and sum(w > 0 for w in worse) >= 4 and min(worse) >= 0, worse


@pytest.mark.processes
def test_a_bad_arm_gestures_value_is_one_line_naming_the_key(tmp_path):
    out = _cli("run", "scene1", "--kinematic", "--set", "execution.arm_gestures=maybe",
               "--summary", str(tmp_path / "s.json"))
    lines = out.stderr.strip().splitlines()
    assert out.returncode == 2 and len(lines) == 1
    assert "execution.arm_gestures" in lines[0] and "true or false" in lines[0]
    assert not (tmp_path / "s.json").exists()

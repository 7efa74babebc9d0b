"""Hostile cases of the gesture bench and of `--robot` (issue 25 item 3; the QA round's R, G and
X cases, with variants): diverged physics, unstable servos, giant arms and NaN kinematics end a
gesture as invalid, never as numbers; unusable robot files and sweep ranges are one line and
exit 2 before anything is allocated or written.

Every robot variant is made here from the shipped guide_sim/data/models/robot.xml by a few
textual edits, each checked to have changed the file.
"""

from __future__ import annotations

import json
import math
import os
import re
import resource
import subprocess
import sys
import tracemalloc
from pathlib import Path

import mink
import mujoco
import numpy as np
import pytest

from guide_sim.cli import main as cli_main
from guide_sim.common.errors import GuideSimError
from guide_sim.gesture_bench import sweep as sweep_mod
from guide_sim.gesture_bench.report import REPORT_FILE
from guide_sim.gesture_bench.sweep import (
    GESTURES_FILE,
    AngleRange,
    SweepSpec,
    check_sweep,
    parse_distances,
    parse_range,
)
from guide_sim.recording.reader import read_recording
from guide_sim.scene import load_scene
from guide_sim.sim import names, world
from guide_sim.sim.gesture_trial import MAX_LIMIT_VIOLATION, GestureRunner
from guide_sim.sim.gestures import GestureSolver
from guide_sim.sim.params import GestureParams
from guide_sim.sim.robot_checks import servo_stability_ratio, unstable_servos

SHIPPED = Path(world.ROBOT_XML).read_text()
KP = r'(<position [^>]*?)kp="[^"]*"'


def _edit(text: str, old: str, new: str, regex: bool = False) -> str:
    out, n = re.subn(old, new, text) if regex else (text.replace(old, new), text.count(old))
    assert n > 0, f"fixture edit found nothing to change: {old!r}"
    return out


def _forearms(length: float) -> list[tuple[str, str]]:
    return [('fromto="0 0 -0.06 0 0 -0.22"', f'fromto="0 0 -0.06 0 0 -{length}"'),
            ('name="left_wrist" pos="0 0 -0.25"', f'name="left_wrist" pos="0 0 -{length}"'),
            ('name="right_wrist" pos="0 0 -0.25"', f'name="right_wrist" pos="0 0 -{length}"')]


def _reverse_all(text: str) -> str:
    def swap(m: re.Match) -> str:
        lo, hi = m.group(2).split()
        return f'{m.group(1)}range="{hi} {lo}"'
    return _edit(text, r'(<joint [^>]*?)range="([^"]*)"', swap, regex=True)


VARIANTS = {
    # servos
    "stiff": [(KP, r'\1kp="1e9"', True)],
    "stiff_no_force_limit": [(KP, r'\1kp="1e9"', True), (r' forcerange="[^"]*"', "", True)],
    "stiff_wrist": [('<position kp="40" forcerange="-8 8"/>',
                     '<position kp="1e5" forcerange="-8 8"/>')],
    "wrist_3e4": [('<position kp="40" forcerange="-8 8"/>',
                   '<position kp="3e4" forcerange="-8 8"/>')],
    "wrist_1e4": [('<position kp="40" forcerange="-8 8"/>',
                   '<position kp="1e4" forcerange="-8 8"/>')],
    "geared_elbow": [('<position name="left_elbow" joint="left_elbow" class="elbow"/>',
                      '<position name="left_elbow" joint="left_elbow" class="elbow" gear="100"/>')],
    "pushing_elbow": [('<position name="left_elbow" joint="left_elbow" class="elbow"/>',
                       '<general name="left_elbow" joint="left_elbow" class="elbow" '
                       'biastype="affine" gainprm="150" biasprm="0 150 -5"/>')],
    # giant arms
    "giant": _forearms(25),
    "giant_5m": _forearms(5),
    "giant_upper": [('fromto="0 0 -0.07 0 0 -0.25" size="0.045" mass="1.4"',
                     'fromto="0 0 -0.07 0 0 -25" size="0.045" mass="1.4"'),
                    ('name="left_forearm" pos="0 0 -0.27"', 'name="left_forearm" pos="0 0 -25"'),
                    ('name="right_forearm" pos="0 0 -0.27"',
                     'name="right_forearm" pos="0 0 -25"')],
    # NaN kinematics
    "nan_site": [('<site name="left_hand" pos="0 0.02 -0.17"',
                  '<site name="left_hand" pos="nan 0.02 -0.17"')],
    "inf_site": [('<site name="left_hand" pos="0 0.02 -0.17"',
                  '<site name="left_hand" pos="inf 0.02 -0.17"')],
    "nan_right_quat": [('<site name="right_hand" pos="0 -0.02 -0.17" quat="0.70710678',
                        '<site name="right_hand" pos="0 -0.02 -0.17" quat="nan')],
    "nan_gaze": [('<site name="gaze" pos="0.125 0 0"', '<site name="gaze" pos="0.125 nan 0"')],
    "far_site": [('<site name="left_hand" pos="0 0.02 -0.17"',
                  '<site name="left_hand" pos="1e300 0.02 -0.17"')],
    # ranges
    "one_reversed": [('range="-1.5 1.5"/>\n                <joint name="left_wrist_pitch"',
                      'range="1.5 -1.5"/>\n                <joint name="left_wrist_pitch"')],
    "reversed_ctrl": [('<velocity name="base_vx" joint="base_x" kv="400" ctrlrange="-1.5 1.5"',
                       '<velocity name="base_vx" joint="base_x" kv="400" ctrlrange="1.5 -1.5"')],
    "reversed_force": [('<position kp="150" forcerange="-30 30"/>',
                        '<position kp="150" forcerange="30 -30"/>')],
    "nan_range": [('range="0 2.3"', 'range="0 nan"')],
    "inf_ctrl": [('ctrlrange="-1.5 1.5" forcerange="-8 8"',
                  'ctrlrange="-inf 1.5" forcerange="-8 8"')],
    "empty_range": [('<velocity name="base_vy" joint="base_y" kv="400" ctrlrange="-1.5 1.5"',
                     '<velocity name="base_vy" joint="base_y" kv="400" ctrlrange="0.5 0.5"')],
    "nan_home": [('qpos="0 0 0  0 0  0 0.05', 'qpos="0 0 0  0 0  0 nan')],
    "nan_home_ctrl": [('ctrl="0 0 0  0 0', 'ctrl="nan 0 0  0 0')],
    # angles read in degrees
    "degrees": [('<compiler angle="radian"', '<compiler angle="degree"')],
    "no_compiler_angle": [('<compiler angle="radian" autolimits="true"/>',
                           '<compiler autolimits="true"/>')],
    "narrow_elbow": [('range="0 2.3"', 'range="0.1 0.2"')],
    "short_elbow": [('range="0 2.3"', 'range="0 0.9"')],
}


def _variant_text(name: str) -> str:
    text = SHIPPED
    if name == "reversed_limits":
        return _reverse_all(text)
    for edit in VARIANTS[name]:
        text = _edit(text, edit[0], edit[1], regex=len(edit) > 2)
    return text


@pytest.fixture(scope="module")
def robots(tmp_path_factory) -> dict[str, Path]:
    """Every variant as FILE.xml, and with_include.xml: the shipped robot with its actuators
    in part.xml."""
    d = tmp_path_factory.mktemp("rb")
    out = {}
    for name in [*VARIANTS, "reversed_limits"]:
        out[name] = d / f"{name}.xml"
        out[name].write_text(_variant_text(name))
    start, end = SHIPPED.index("  <actuator>"), SHIPPED.index("  </actuator>") + 13
    (d / "part.xml").write_text(f"<mujoco>\n{SHIPPED[start:end]}\n</mujoco>\n")
    out["with_include"] = d / "with_include.xml"
    out["with_include"].write_text(SHIPPED[:start] + '  <include file="part.xml"/>\n'
                                   + SHIPPED[end:])
    return out


@pytest.fixture(scope="module")
def scene():
    return load_scene("scene1")


def _run(capsys, *argv) -> tuple[int, list[str], str]:
    code = cli_main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.err.strip().splitlines(), out.out


def _gesture_json(capsys, robot: Path, target: str = "C") -> tuple[dict, list[str]]:
    code, err, out = _run(capsys, "gesture", "scene1", "--target", target, "--json",
                          "--robot", robot)
    assert code == 0, err
    return json.loads(out), err


MEASURED = ("pointing_error_deg", "settle_time", "joint_limit_margin_deg",
            "min_joint_limit_margin_deg", "peak_joint_speed", "hand_jerk_rms",
            "hand_dimensionless_jerk", "gaze_error_deg", "self_contact")


def _assert_invalid(rec: dict, *needles: str) -> None:
    assert rec["valid"] is False, rec
    assert all(n in rec["invalid_reason"] for n in needles), rec["invalid_reason"]
    assert all(rec[k] is None for k in MEASURED), rec


# --- R08, R10, R30: unstable servos and giant arms ---------------------------------------------

@pytest.mark.parametrize(("variant", "needle"), [
    ("stiff", "servo head_pan is unstable"), ("stiff_no_force_limit", "is unstable"),
    ("stiff_wrist", "servo left_wrist_yaw is unstable"),
    ("wrist_3e4", "servo left_wrist_yaw is unstable"),
    ("geared_elbow", "servo left_elbow is unstable"),
    ("pushing_elbow", "servo left_elbow is unstable"),
    ("giant", "overlap by 24"), ("giant_5m", "floor and left_hand_collision overlap"),
    ("giant_upper", "overlap by"),
])
@pytest.mark.processes
def test_unstable_or_giant_robot_gives_an_invalid_gesture(capsys, robots, variant, needle):
    rec, _ = _gesture_json(capsys, robots[variant])
    _assert_invalid(rec, needle, "the gesture is not run")


@pytest.mark.physics
def test_servo_stability_boundary_is_where_the_servo_starts_to_chatter(scene, robots):
    """kp dt^2 / (4 M + 2 dt b) crosses 1 between a wrist gain of 1e4 (it holds still: a
    disturbance dies out) and 3e4 (it grows into an oscillation), as the criterion says."""
    for variant, stable in (("wrist_1e4", True), ("wrist_3e4", False)):
        runner = GestureRunner(scene, world=world.WorldParams(robot_xml=str(robots[variant])))
        m, d = runner.model, runner.data
        wrist = m.actuator(names.ROBOT_PREFIX + "left_wrist_yaw").id
        full = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, d, full)
        assert bool(servo_stability_ratio(m, full, wrist) < 1.0) is stable
        assert (not unstable_servos(m, d)) is stable
        dof = m.joint(names.ROBOT_PREFIX + "left_wrist_yaw").dofadr[0]
        d.qvel[dof] = 1e-6
        for _ in range(500):  # 2 s at the 4 ms step, servos holding the rest pose
            mujoco.mj_step(m, d)
        assert bool(abs(d.qvel[dof]) < 1e-7) is stable, d.qvel[dof]
    shipped = GestureRunner(scene)
    assert shipped.unstable_servos == []


@pytest.mark.parametrize(("variant", "servo"), [("stiff", "head_pan"),
                                             ("stiff_wrist", "left_wrist_yaw")])
@pytest.mark.processes
def test_a_guided_trial_with_unstable_servos_is_invalid_and_runs_no_step(
        tmp_path, capsys, robots, variant, servo):
    """``run --robot`` with a servo unstable at the physics step: the trial is recorded
    invalid with the servo named (no decision, no step), never as a result."""
    short = tmp_path / "short.toml"
    short.write_text(Path(load_scene("scene1").path).read_text().replace(
        "time_limit = 90.0", "time_limit = 3.0"))
    summary = tmp_path / "s.json"
    code, err, text = _run(capsys, "run", short, "--robot", robots[variant], "--summary",
                           summary)
    assert code == 0, err
    s = json.loads(summary.read_text())
    assert s["valid"] is False and s["success"] is False and s["decisions"] == 0
    assert f"servo {servo} is unstable" in s["invalid_reason"]
    assert "the trial is not run" in s["invalid_reason"] and "INVALID" in text
    assert s["min_distance"] is None


@pytest.mark.physics
def test_a_robot_with_stable_servos_is_usable(scene, robots):
    from guide_sim.sim.mujoco_plant import MujocoPlant
    from guide_sim.sim.params import WorldParams

    assert MujocoPlant(scene).unusable is None
    stable = WorldParams(robot_xml=str(robots["wrist_1e4"]))
    assert MujocoPlant(scene, world=stable).unusable is None
    unstable = WorldParams(robot_xml=str(robots["wrist_3e4"]))
    assert "left_wrist_yaw" in MujocoPlant(scene, world=unstable).unusable


@pytest.mark.processes
def test_stiff_robot_sweep_counts_every_gesture_invalid(tmp_path, capsys, robots):
    """R10: the sweep's rows and report say invalid, with the reason; no speeds or margins."""
    out = tmp_path / "o"
    code, err, text = _run(capsys, "gestures", "scene1", "--azimuth", "-90:90:90",
                           "--elevation", "0:0:1", "--distance", "2", "--boards", "--robot",
                           robots["stiff"], "--out", out, "--no-progress")
    assert code == 0, err
    rows = [json.loads(x) for x in (out / GESTURES_FILE).read_text().splitlines()]
    assert len(rows) == 3 + 4
    for r in rows:
        _assert_invalid(r, "is unstable")
        assert r["on_target"] is False and r["picked_board"] is None
    md = (out / REPORT_FILE).read_text()
    assert "| all | 7 | 7 | 0 | - | - | - | - | - | 0 |" in md
    assert "## Invalid gestures" in md and "| 7 | servo head_pan is unstable" in md
    assert "all: 7 targets, 7 invalid, 0 unreachable" in text


@pytest.mark.processes
def test_giant_robot_sweep_writes_valid_json_and_no_measurements(tmp_path, capsys, robots):
    """R30: 25 m forearms; every line parses as strict JSON (no NaN)."""
    out = tmp_path / "o"
    code, err, _ = _run(capsys, "gestures", "scene1", "--azimuth", "-90:90:90", "--elevation",
                        "0:0:1", "--distance", "2", "--robot", robots["giant"], "--out", out,
                        "--no-progress")
    assert code == 0, err
    for line in (out / GESTURES_FILE).read_text().splitlines():
        rec = json.loads(line, parse_constant=lambda c: pytest.fail(f"{c} in a line"))
        _assert_invalid(rec, "start pose is not a physical state")


# --- R12, R32: NaN kinematics --------------------------------------------------------------

@pytest.mark.parametrize(("variant", "target", "needle"), [
    ("nan_site", "C", "site left_hand of the robot model not finite"),
    ("inf_site", "C", "site left_hand of the robot model not finite"),
    ("nan_right_quat", "D", "site right_hand of the robot model not finite"),
    ("far_site", "C", "site left_hand at [9.89e+299"),  # finite, but its distance overflows
])
@pytest.mark.processes
def test_non_finite_hand_site_is_invalid_not_zero_degrees(capsys, robots, variant, target,
                                                          needle):
    rec, _ = _gesture_json(capsys, robots[variant], target)
    _assert_invalid(rec, "non-finite kinematics", needle)
    assert rec["ik_error_deg"] is None
    code, err, text = _run(capsys, "gesture", "scene1", "--target", target, "--robot",
                           robots[variant])
    assert code == 0 and "INVALID (non-finite kinematics" in text and "0.00 deg" not in text
    assert sum("MuJoCo" in line for line in err) <= 1  # the parser's NaN note, once


@pytest.mark.processes
def test_the_other_arm_of_a_nan_site_robot_still_measures(capsys, robots):
    rec, _ = _gesture_json(capsys, robots["nan_site"], "D")  # D is on the right
    assert rec["valid"] and rec["arm"] == "right" and rec["pointing_error_deg"] < 3.0


@pytest.mark.processes
def test_nan_gaze_site_is_invalid_in_gesture_and_gives_strict_json_rows(tmp_path, capsys,
                                                                       robots):
    rec, _ = _gesture_json(capsys, robots["nan_gaze"])
    _assert_invalid(rec, "gaze_error_deg not finite", "site gaze")
    out = tmp_path / "o"
    code, err, _ = _run(capsys, "gestures", "scene1", "--azimuth", "0:0:1", "--elevation",
                        "0:0:1", "--distance", "2", "--boards", "--robot", robots["nan_gaze"],
                        "--out", out, "--no-progress")
    assert code == 0, err
    rows = [json.loads(x, parse_constant=lambda c: pytest.fail(c))
            for x in (out / GESTURES_FILE).read_text().splitlines()]
    assert all(not r["valid"] for r in rows)
    assert rows[0]["target"] == [None, None, None]  # the targets start at the NaN eyes


# --- R31, R19 and friends: unusable robot files are refused ---------------------------------

@pytest.mark.parametrize(("variant", "needles"), [
    ("reversed_limits", ("joint head_pan: range [1.57, -1.57] is reversed", "more")),
    ("one_reversed", ("joint left_wrist_yaw: range [1.5, -1.5] is reversed",)),
    ("reversed_ctrl", ("actuator base_vx: ctrlrange [1.5, -1.5] is reversed",)),
    ("reversed_force", ("forcerange [30, -30] is reversed",)),
    ("nan_range", ("joint left_elbow: range [0, nan] is not finite",)),
    ("inf_ctrl", ("ctrlrange [-inf, 1.5] is not finite",)),
    ("empty_range", ("actuator base_vy: ctrlrange [0.5, 0.5] is empty",)),
    ("nan_home", ("keyframe home: joint left_shoulder_roll is not finite",)),
    ("nan_home_ctrl", ("keyframe home: ctrl of actuator base_vx is not finite",)),
    ("degrees", ("outside its range", "read in degrees")),
    ("no_compiler_angle", ("outside its range", "read in degrees")),
    ("narrow_elbow", ("joint left_elbow: range [0.1, 0.2] is not wider than twice",
                      "gesture.limit_margin")),
])
@pytest.mark.processes
def test_unusable_robot_file_is_one_line_exit_2_in_every_command(tmp_path, capsys, robots,
                                                                 variant, needles):
    out = tmp_path / "o"
    for argv in (["gesture", "scene1", "--target", "C", "--json"],
                 ["gestures", "scene1", "--out", out],
                 ["run", "scene1", "--summary", tmp_path / "s.json"]):
        code, err, text = _run(capsys, *argv, "--robot", robots[variant])
        assert code == 2 and len(err) == 1 and text == "", (argv, err)
        assert err[0].startswith(f"guide-sim: error: {robots[variant]}: --robot: ")
        assert all(n in err[0] for n in needles), err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", ["directory", "fifo", "device"])
@pytest.mark.processes
def test_robot_path_of_the_wrong_kind_says_so(tmp_path, capsys, kind):
    """R05, R24, R28: never read (a FIFO would block), never 'no such file'."""
    path = tmp_path / "r.xml"
    if kind == "directory":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    else:
        path = Path("/dev/null")
    code, err, _ = _run(capsys, "gesture", "scene1", "--target", "C", "--robot", path)
    assert code == 2 and len(err) == 1
    assert ("is a directory" if kind == "directory" else "not a regular file") in err[0]


def test_ik_without_room_is_a_clear_error_not_no_solution_found(scene, robots):
    """R19 through the Python API: an elbow range of 0.9 rad passes the door with the default
    4-degree margin, not with a 0.5-rad one (the shipped robot passes both)."""
    wide = GestureParams(limit_margin=0.5)
    assert world.check_robot_file(robots["short_elbow"]) == robots["short_elbow"]
    with pytest.raises(GuideSimError, match=r"joint left_elbow: range \[0, 0\.9\] is not wider"):
        world.check_robot_file(robots["short_elbow"], gesture=wide)
    with pytest.raises(GuideSimError, match=r"left_elbow.*gesture\.limit_margin = 0\.5 rad"):
        GestureRunner(scene, wide, world=world.WorldParams(robot_xml=str(robots["short_elbow"])))
    assert GestureRunner(scene, wide).run(scene.panel_center("C"))["valid"]


def test_a_qp_without_solution_keeps_the_best_iterate(scene, monkeypatch):
    """mink's NoSolutionFound in a later iteration ends the iterations; the solve returns."""
    solver = GestureSolver(world.build_model(scene))
    q = world.make_data(solver.model).qpos.copy()
    target = scene.panel_center("C")
    calls = {"n": 0}
    real = mink.solve_ik

    def flaky(*args, **kwargs):
        calls["n"] += 1
        if calls["n"] > 1:
            raise mink.NoSolutionFound("daqp")
        return real(*args, **kwargs)

    monkeypatch.setattr(mink, "solve_ik", flaky)
    g = solver.solve_pointing(q, target)
    assert g.iterations == 1 and calls["n"] == 2
    assert math.isfinite(g.ik_error_deg)


@pytest.mark.processes
def test_robot_with_include_measures_as_the_shipped_one(capsys, robots):
    """The with_include fixture of the QA round is a usable robot: same numbers."""
    rec, _ = _gesture_json(capsys, robots["with_include"])
    ref, _ = _gesture_json(capsys, Path(world.ROBOT_XML))
    for r in (rec, ref):
        del r["ik_solve_ms"]
    assert rec == ref and rec["valid"]


# --- divergence and broken constraints during the motion -----------------------------------

def test_divergence_mid_gesture_is_invalid_and_recorded(scene, tmp_path):
    """A NaN velocity injected mid-motion: MuJoCo warns, the gesture ends there as invalid,
    the recording carries the reason and no state of MuJoCo's reset; the runner measures the
    next gesture as a fresh one does."""
    from guide_sim.recording.writer import Recorder

    runner = GestureRunner(scene)
    target = scene.panel_center("C")
    seen: list[float] = []

    def inject(t, d):
        seen.append(t)
        if len(seen) == 60:
            d.qvel[runner.robot.arm_dof_adr("left")[3]] = np.nan

    path = tmp_path / "g.rrd"
    with Recorder(path, runner.model, scene) as rec:
        out = runner.run(target, observer=rec.log_state, step_observer=inject)
        rec.log_invalid(out["duration"], out["invalid_reason"])
    _assert_invalid(out, "physics diverged", "MuJoCo warning")
    assert 0.2 < out["duration"] <= 60 * 0.004
    assert seen == sorted(seen) and len(seen) == 60  # no state after MuJoCo's reset
    contents = read_recording(path)
    assert contents.values("log/validity", "TextLog:text") == [
        [f"INVALID: {out['invalid_reason']}"]]
    times = contents.rows["world/robot/left_forearm"]["sim_time"]
    assert times == 1 + 5  # t = 0 and every 10th step until the divergence (step 60)
    again, fresh = runner.run(target), GestureRunner(scene).run(target)
    for r in (again, fresh):
        del r["ik_solve_ms"]
    assert again == fresh and again["valid"]


def test_a_joint_pushed_past_its_limit_ends_the_gesture_invalid(scene):
    runner = GestureRunner(scene)
    elbow = runner.model.joint(names.ROBOT_PREFIX + "left_elbow")
    steps = {"n": 0}

    def push(t, d):
        steps["n"] += 1
        if steps["n"] == 40:
            d.qpos[elbow.qposadr[0]] = elbow.range[1] + 3 * MAX_LIMIT_VIOLATION

    out = runner.run(scene.panel_center("C"), step_observer=push)
    _assert_invalid(out, "constraints gave way", "joint left_elbow", "past its range")


def test_nan_target_is_invalid_without_physics(scene):
    out = GestureRunner(scene).run(np.array([np.nan, 1.0, 1.0]))
    _assert_invalid(out, "the target is not finite")
    assert out["target"] == [None, 1.0, 1.0] and out["duration"] == 0.0


# --- G05, G06, G16: sweep ranges -------------------------------------------------------------

@pytest.mark.parametrize(("args", "needle"), [
    (["--azimuth", "0:180:1e-320"], "uncountably many targets, more than 5000"),  # G05
    (["--azimuth", "0:180:5e-324"], "more than 5000"),
    (["--azimuth", "0:0:1e-320"], "STEP must lie within [0.01, 360]"),
    (["--elevation", "0:0:0.001"], "STEP must lie within"),
    (["--azimuth", "0:0:1e300"], "STEP must lie within"),
    (["--azimuth", "-180:180:3.6e-7"], "gives 1e+09 targets, more than 5000"),  # G06
    (["--elevation", "-90:90:0.02"], "gives 9e+03 targets"),
    (["--azimuth", "-180:180:0.01", "--elevation", "-90:90:0.01"], "more than 5000"),
    (["--azimuth", "0:0:1", "--elevation", "0:0:1", "--distance", "1e300"],  # G16
     "within [0.1, 1000] m"),
    (["--distance", "1e4"], "within [0.1, 1000] m"),
    (["--distance", "0.01"], "within [0.1, 1000] m"),
    (["--distance", "1e-320"], "within [0.1, 1000] m"),
    (["--distance", "2,5,2.0"], "distance 2 m given twice"),
    (["--distance", ",".join(["2"] * 6000)], "more than 5000"),
    (["--azimuth", "0:10:5:1"], "START:STOP:STEP"),
])
@pytest.mark.processes
def test_bad_ranges_are_one_line_and_nothing_written(tmp_path, capsys, args, needle):
    out = tmp_path / "o"
    code, err, _ = _run(capsys, "gestures", "scene1", "--out", out, *args)
    assert code == 2 and len(err) == 1, err
    assert needle in err[0] and "--" in err[0]
    assert not out.exists()


def test_targets_are_counted_before_anything_is_allocated(scene):
    """2.6e9 grid targets of a SweepSpec made in Python (the CLI refuses each range alone):
    the count is a product of range lengths, no array is made."""
    spec = SweepSpec(azimuth=AngleRange(-180.0, 180.0, 0.01),
                     elevation=AngleRange(-90.0, 90.0, 0.01),
                     distances=parse_distances("2,5,10,15"))
    with pytest.raises(GuideSimError, match="more than 5000"):
        parse_range("-180:180:0.01", "--azimuth", -180, 180)
    tracemalloc.start()
    try:
        with pytest.raises(GuideSimError, match="more than 5000"):
            check_sweep(scene, spec)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert spec.grid_size() == 36001 * 18001 * 4 and peak < 1_000_000
    assert AngleRange(-180, 180, 0.01).count() == len(AngleRange(-180, 180, 0.01).values())


@pytest.mark.processes
def test_huge_sweep_is_refused_under_a_memory_limit(tmp_path):
    """G06 as the QA round ran it: in a process limited to 4 GB of address space, one line and
    exit 2 (the old code allocated three 7.45 GiB arrays first)."""
    def limit() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (4_000_000_000, 4_000_000_000))

    res = subprocess.run([sys.executable, "-m", "guide_sim", "gestures", "scene1",
                          "--azimuth=-180:180:0.01", "--elevation=-90:90:0.01",
                          "--out", str(tmp_path / "o")], capture_output=True, text=True,
                         preexec_fn=limit, check=False, timeout=120)
    assert res.returncode == 2 and len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "more than 5000" in res.stderr and not (tmp_path / "o").exists()


def test_documented_bounds_are_the_code_s(tmp_path):
    doc = (Path(__file__).parent.parent / "docs" / "gestures.md").read_text()
    for text in (f"[{sweep_mod.MIN_STEP_DEG:g}, {sweep_mod.MAX_STEP_DEG:g}] deg",
                 f"[{sweep_mod.MIN_DISTANCE_M:g}, {sweep_mod.MAX_DISTANCE_M:g}] m",
                 f"at most {sweep_mod.MAX_TARGETS} targets"):
        assert text in doc, text

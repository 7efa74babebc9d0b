"""The gesture bench: sweeps in physics, their report, bad input, and another robot model."""

from __future__ import annotations

import json
import math
import os
import re
import resource
import signal
import statistics
import subprocess
import sys
import time
import tracemalloc
from pathlib import Path

import mujoco
import numpy as np
import pytest

from guide_sim.cli import main as cli_main
from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import TrialConfig
from guide_sim.gesture_bench import sweep as sweep_mod
from guide_sim.gesture_bench.report import ERROR_MAP, REPORT_FILE, SETTLE_MAP, write_report
from guide_sim.gesture_bench.sweep import (
    GESTURES_FILE,
    AngleRange,
    GestureSweep,
    SweepSpec,
    check_sweep,
    parse_distances,
    parse_range,
    run_sweep,
    view_angles_deg,
)
from guide_sim.recording.reader import read_recording
from guide_sim.scene import SCENES_DIR, load_scene
from guide_sim.sim import names, robot_file, world
from guide_sim.sim.arm.gestures import GestureSolver
from guide_sim.sim.gesture_trial import MAX_LIMIT_VIOLATION, GestureRunner
from guide_sim.sim.params import GestureParams
from guide_sim.sim.plants.mujoco_plant import MujocoPlant
from guide_sim.sim.robot_checks import servo_stability_ratio, unstable_servos
from guide_sim.sim.world import WorldParams
from tests.hostile import GOOD, listing, one_line, popen_cli, scene_workdir

DATA = Path(__file__).parent / "data"
LONG_ARMS = DATA / "robot_long_arms.xml"
ROBOT_XML = Path(robot_file.ROBOT_XML)

FRONT = SweepSpec(azimuth=AngleRange(-75.0, 75.0, 30.0), elevation=AngleRange(-10.0, 30.0, 20.0),
                  distances=(2.0, 7.0, 15.0), boards=True)
"""54 grid targets in the front hemisphere at 2-15 m (none on the midline) and the 4 boards."""


@pytest.fixture(scope="module")
def scene():
    return load_scene("scene1")


@pytest.fixture(scope="module")
def front(scene, tmp_path_factory):
    out = tmp_path_factory.mktemp("front")
    records = run_sweep(scene, FRONT, out)
    write_report(records, out, {"scene": scene.name})
    return out, records


def _lateral(scene, xyz) -> float:
    """y of a point in the robot's start frame (independent of the solver's helper)."""
    (x, y), h = scene.task.robot_start, scene.task.robot_heading
    return -math.sin(h) * (xyz[0] - x) + math.cos(h) * (xyz[1] - y)


@pytest.mark.physics
def test_front_sweep_points_within_3_deg_with_the_arm_on_the_targets_side(scene, front):
    _, records = front
    assert len(records) == 6 * 3 * 3 + len(scene.boards)
    T = FRONT.gesture.gesture_duration
    for r in records:
        assert r["reachable"], r  # the front hemisphere at these elevations is reachable
        assert r["settle_time"] is not None and r["pointing_error_deg"] <= 3.0, r
        assert r["arm"] == ("left" if _lateral(scene, r["target"]) > 0 else "right"), r
        assert not r["self_contact"] and r["self_contact_pairs"] == []
        assert r["min_joint_limit_margin_deg"] > 0.0  # no joint at its limit, all the way
        assert r["joint_limit_margin_deg"] >= 2.0
        # a hand path starting and ending at rest within settle_time has at least the
        # minimum-jerk value over that time, 720 (T / settle)^5; executed, it stays smooth
        dj = r["hand_dimensionless_jerk"]
        assert 720.0 * (T / r["settle_time"]) ** 5 <= dj < 10 * 720.0, r
    boards = [r for r in records if r["kind"] == "board"]
    assert {r["board"] for r in boards} == {b.name for b in scene.boards}
    for r in boards:
        assert r["picked_board"] == r["board"] and r["board_correct"] is True
        assert r["board_view_deg"][r["board"]] == min(r["board_view_deg"].values())
        assert r["target"] == pytest.approx(list(scene.panel_center(r["board"])))


@pytest.mark.physics
def test_grid_targets_are_where_their_angles_say(scene, front):
    _, records = front
    sweep = GestureSweep(scene, SweepSpec(azimuth=AngleRange(0, 0, 1),
                                          elevation=AngleRange(0, 0, 1), distances=(1.0,)))
    eye, heading = sweep.eye, scene.task.robot_heading
    grid = [r for r in records if r["kind"] == "grid"]
    for r in grid:
        rel = np.asarray(r["target"]) - eye
        assert np.linalg.norm(rel) == pytest.approx(r["distance_m"])
        az = math.degrees(math.atan2(rel[1], rel[0]) - heading)
        assert az == pytest.approx(r["azimuth_deg"], abs=1e-9)
        assert math.degrees(math.asin(rel[2] / np.linalg.norm(rel))) == pytest.approx(
            r["elevation_deg"], abs=1e-9)
    assert sorted({r["azimuth_deg"] for r in grid}) == [-75.0, -45.0, -15.0, 15.0, 45.0, 75.0]


def _table(md: str, heading: str) -> dict[str, list[str]]:
    """Rows of the markdown table under ``heading``: first cell -> the other cells."""
    part = md.split(f"## {heading}", 1)[1].split("\n## ", 1)[0]
    rows = [line for line in part.splitlines() if line.startswith("| ")]
    return {cells[0]: cells[1:] for cells in
            ([c.strip() for c in row.strip("|").split("|")] for row in rows[1:])}


def _recount(lines: list[dict], group: str) -> list[str]:
    """The table's cells for ``group``, recomputed from the JSON lines with the standard
    library."""
    if group == "all":
        sel = lines
    elif group == "boards":
        sel = [r for r in lines if r["kind"] == "board"]
    else:
        d = float(group.removesuffix(" m"))
        sel = [r for r in lines if r["kind"] == "grid" and r["distance_m"] == d]
    valid = [r for r in sel if r["valid"]]
    ok = [r for r in valid if r["reachable"]]
    err = [r["pointing_error_deg"] for r in ok]
    settle = [r["settle_time"] for r in ok if r["settle_time"] is not None]
    return [str(len(sel)), str(len(sel) - len(valid)), str(len(valid) - len(ok)),
            f"{statistics.median(err):.2f}",
            f"{max(err):.2f}", f"{100 * sum(e <= 3.0 for e in err) / len(err):.1f}%",
            f"{statistics.median(settle):.2f}", f"{max(settle):.2f}",
            str(sum(r["settle_time"] is None for r in ok))]


@pytest.mark.physics
def test_report_numbers_equal_a_recount_of_gestures_jsonl(front):
    out, _ = front
    lines = [json.loads(x) for x in (out / GESTURES_FILE).read_text().splitlines()]
    md = (out / REPORT_FILE).read_text()
    table = _table(md, "Pointing by distance")
    assert list(table) == ["2 m", "7 m", "15 m", "boards", "all"]
    for group, cells in table.items():
        assert cells == _recount(lines, group), group
    motion = _table(md, "Motion")
    assert motion["all"][0] == f"{max(r['peak_joint_speed'] for r in lines):.2f}"
    assert motion["all"][1] == f"{min(r['joint_limit_margin_deg'] for r in lines):.1f}"
    assert motion["all"][2] == f"{min(r['min_joint_limit_margin_deg'] for r in lines):.1f}"
    assert motion["all"][3] == str(sum(r["self_contact"] for r in lines))
    jerk = [r["hand_dimensionless_jerk"] for r in lines if r["kind"] == "grid"
            and r["distance_m"] == 7.0]
    assert motion["7 m"][4] == f"{statistics.median(jerk):.0f}"
    boards = _table(md, "Boards")
    for r in lines:
        if r["kind"] == "board":
            assert boards[r["board"]][4] == r["picked_board"]  # no "(wrong)"
    for png in (ERROR_MAP, SETTLE_MAP):
        assert (out / png).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_view_angle_to_a_ray_matches_dense_sampling():
    rng = np.random.default_rng(4)
    s = np.r_[0.0, np.geomspace(1e-4, 1e5, 40_000)]
    for _ in range(20):
        eye, origin = rng.normal(size=3) * 3, rng.normal(size=3) * 3
        u = rng.normal(size=3)
        u /= np.linalg.norm(u)
        pts = rng.normal(size=(5, 3)) * 6
        closed = view_angles_deg(eye, origin, u, pts)
        ray = origin + s[:, None] * u - eye
        ray = np.vstack([ray / np.linalg.norm(ray, axis=1, keepdims=True), u])  # + far end
        b = (pts - eye) / np.linalg.norm(pts - eye, axis=1, keepdims=True)
        sampled = np.degrees(np.arccos(np.clip(b @ ray.T, -1, 1))).min(axis=1)
        assert closed == pytest.approx(sampled, abs=1e-2)
        assert np.all(closed <= sampled + 1e-9)  # the exact minimum is never above a sample
    # a point on the ray is on it; one behind the hand is seen off it
    eye = np.zeros(3)
    ang = view_angles_deg(eye, np.array([1.0, 1, 0]), np.array([1.0, 0, 0]),
                          np.array([[5.0, 1, 0], [-3.0, 1, 0]]))
    assert ang[0] == pytest.approx(0.0, abs=1e-6)
    # behind the hand the closest ray point is the hand itself, 45 deg from the eye's x axis
    assert ang[1] == pytest.approx(180.0 - math.degrees(math.atan2(1, 3)) - 45.0, abs=1e-6)


@pytest.mark.physics
def test_another_robot_model_runs_the_bench(scene):
    spec = SweepSpec(azimuth=AngleRange(-60.0, 60.0, 40.0),
                     elevation=AngleRange(0.0, 20.0, 20.0), distances=(2.0, 10.0), boards=True,
                     world=WorldParams(robot_xml=str(LONG_ARMS)))
    sweep = GestureSweep(scene, spec)
    shipped = GestureSweep(scene, SweepSpec(azimuth=AngleRange(0, 0, 1),
                                            elevation=AngleRange(0, 0, 1), distances=(1.0,)))
    assert sweep.eye[2] > shipped.eye[2] + 0.15  # the taller torso
    m = sweep.runner.model
    upper = m.body(names.ROBOT_PREFIX + "left_forearm").pos[2]
    assert upper == pytest.approx(-0.35)  # the longer upper arm of the test model
    records = list(sweep.records())
    assert len(records) == 4 * 2 * 2 + len(scene.boards)
    for r in records:
        assert r["reachable"], r
        assert r["pointing_error_deg"] <= 3.0 and r["settle_time"] is not None, r
        assert r["arm"] == ("left" if _lateral(scene, r["target"]) > 0 else "right")
        assert not r["self_contact"] and r["min_joint_limit_margin_deg"] > 0.0
    assert all(r["board_correct"] for r in records if r["kind"] == "board")
    # the robot file is part of the configuration a trial records
    cfg = TrialConfig(world=WorldParams(robot_xml=str(LONG_ARMS)))
    assert cfg.to_dict()["world"]["robot_xml"] == str(LONG_ARMS)
    assert cfg.digest() != TrialConfig().digest()
    plant = MujocoPlant(scene, world=cfg.world)
    assert plant.model.body(names.ROBOT_PREFIX + "left_forearm").pos[2] == pytest.approx(-0.35)


def _robot_without(tmp_path: Path, *patterns: str) -> Path:
    """The shipped robot.xml without the lines matching ``patterns`` (regular expressions)."""
    lines = [x for x in ROBOT_XML.read_text().splitlines()
             if not any(re.search(p, x) for p in patterns)]
    path = tmp_path / "robot_missing.xml"
    path.write_text("\n".join(lines) + "\n")
    return path


def _run(capsys, *argv) -> tuple[int, list[str], str]:
    code = cli_main(list(argv))
    out = capsys.readouterr()
    return code, out.err.strip().splitlines(), out.out


def test_a_robot_missing_names_is_refused_with_one_line_listing_them(tmp_path, capsys):
    bad = _robot_without(tmp_path, r'<site name="gaze"', r'<position name="left_elbow"')
    out = tmp_path / "out"
    for argv in (["gestures", "scene1", "--robot", str(bad), "--out", str(out)],
                 ["run", "scene1", "--robot", str(bad)],
                 ["gesture", "scene1", "--target", "A", "--robot", str(bad)]):
        code, err, _ = _run(capsys, *argv)
        assert code == 2 and len(err) == 1, err
        assert "--robot" in err[0] and "site gaze" in err[0] and "actuator left_elbow" in err[0]
        assert str(bad) in err[0]
    assert not out.exists()
    code, err, _ = _run(capsys, "run", "scene1", "--robot", str(LONG_ARMS), "--kinematic")
    assert code == 2 and len(err) == 1 and "--kinematic" in err[0]
    code, err, _ = _run(capsys, "gestures", "scene1", "--robot", str(tmp_path / "none.xml"))
    assert code == 2 and len(err) == 1 and "no such robot model file" in err[0]
    broken = tmp_path / "broken.xml"
    broken.write_text("<mujoco><worldbody><body name='base'>\n")
    code, err, _ = _run(capsys, "gestures", "scene1", "--robot", str(broken))
    assert code == 2 and len(err) == 1 and "not a usable MJCF model" in err[0]


@pytest.mark.parametrize(("args", "needle"), [
    (["--azimuth", "a:b:c"], "--azimuth"),
    (["--azimuth", "0:10"], "--azimuth"),
    (["--azimuth", "0:10:0"], "STEP must be > 0"),
    (["--azimuth", "0:10:-5"], "STEP must be > 0"),
    (["--azimuth", "nan:10:5"], "finite"),
    (["--azimuth", "10:0:5"], "below START"),
    (["--azimuth", "-200:0:10"], "within [-180, 180]"),
    (["--elevation", "0:100:10"], "within [-90, 90]"),
    (["--elevation", "0:inf:10"], "finite"),
    (["--distance", "0"], "> 0"),
    (["--distance", "2,-1"], "> 0"),
    (["--distance", "inf"], "finite"),
    (["--distance", "x"], "--distance"),
    (["--distance", ""], "--distance"),
    (["--azimuth", "-180:180:0.01"], "more than"),
])
def test_bad_sweep_arguments_exit_2_with_one_line(tmp_path, capsys, args, needle):
    out = tmp_path / "out"
    code, err, _ = _run(capsys, "gestures", "scene1", "--out", str(out), *args)
    assert code == 2 and len(err) == 1, err
    assert needle in err[0]
    assert not out.exists()


def test_bad_scene_or_output_directory_exit_2(tmp_path, capsys):
    afile = tmp_path / "afile"
    afile.write_text("x")
    code, err, _ = _run(capsys, "gestures", "scene1", "--out", str(afile))
    assert code == 2 and len(err) == 1 and "not a directory" in err[0]
    code, err, _ = _run(capsys, "gestures", "scene1", "--out", str(tmp_path / "a" / "b"))
    assert code == 2 and len(err) == 1 and "does not exist" in err[0]
    code, err, _ = _run(capsys, "gestures", "nosuchscene", "--out", str(tmp_path / "o"))
    assert code == 2 and len(err) == 1 and "no such scene file" in err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


@pytest.mark.processes
def test_gestures_command_writes_the_sweep_and_report(tmp_path):
    out = tmp_path / "g"
    res = subprocess.run([sys.executable, "-m", "guide_sim", "gestures", "scene1", "--azimuth",
                          "-30:30:30", "--elevation", "0:10:10", "--distance", "3", "--boards",
                          "--out", str(out), "--json"], capture_output=True, text=True,
                         check=False)
    assert res.returncode == 0, res.stderr
    summary = json.loads(res.stdout)
    assert summary["targets"] == 3 * 2 + 4
    groups = {g["group"]: g for g in summary["groups"]}
    assert set(groups) == {"3 m", "boards", "all"} and groups["all"]["targets"] == 10
    assert groups["all"]["within_tol"] == 1.0 and groups["boards"]["board_correct"] == 4
    assert "gestures" in res.stderr  # progress
    lines = (out / GESTURES_FILE).read_text().splitlines()
    assert len(lines) == 10 and {json.loads(x)["index"] for x in lines} == set(range(10))
    assert {p.name for p in out.iterdir()} == {GESTURES_FILE, REPORT_FILE, ERROR_MAP,
                                               SETTLE_MAP}


@pytest.mark.processes
def test_run_and_gesture_take_another_robot(tmp_path):
    text = (SCENES_DIR / "scene1.toml").read_text().replace("time_limit = 90.0",
                                                            "time_limit = 4.0")
    short = tmp_path / "scene1.toml"
    short.write_text(text)
    res = subprocess.run([sys.executable, "-m", "guide_sim", "run", str(short), "--robot",
                          str(LONG_ARMS), "--summary", str(tmp_path / "s.json")],
                         capture_output=True, text=True, check=False)
    assert res.returncode == 0, res.stderr
    assert json.loads((tmp_path / "s.json").read_text())["duration"] == pytest.approx(4.0)
    res = subprocess.run([sys.executable, "-m", "guide_sim", "gesture", "scene1", "--target",
                          "C", "--robot", str(LONG_ARMS), "--json"], capture_output=True,
                         text=True, check=False)
    assert res.returncode == 0, res.stderr
    assert json.loads(res.stdout)["pointing_error_deg"] <= 3.0


def test_gesture_commands_live_in_modules_named_for_what_they_run():
    """`gesture` (one gesture) is cli/single_gesture.py, `gestures` (a sweep) is
    cli/gesture_sweep.py."""
    from guide_sim.cli import build_parser, gesture_sweep, single_gesture

    sub = next(a for a in build_parser()._actions if a.dest == "command")
    assert sub.choices["gesture"].get_default("func") is single_gesture.main
    assert sub.choices["gestures"].get_default("func") is gesture_sweep.main


@pytest.mark.physics
def test_the_documented_reference_sweep_is_the_code_s(scene):
    """docs/gestures.md quotes `guide-sim gestures scene1 --boards` and docs/cli.md the gesture
    at board C: the numbers are those of a sweep run now."""
    from guide_sim.gesture_bench.report import summarise

    records = list(GestureSweep(scene, SweepSpec(boards=True)).records())
    rows = {s.group: s for s in summarise(records)}
    a = motion = rows["all"]
    worst_err = max(records, key=lambda r: r["pointing_error_deg"])
    worst_settle = max(records, key=lambda r: r["settle_time"])
    boards = [r["pointing_error_deg"] for r in records if r["kind"] == "board"]
    doc = " ".join((Path(__file__).parent.parent / "docs" / "gestures.md").read_text().split())
    quoted = (f"all {a.targets} gestures valid and reachable; pointing error median "
              f"{a.median_error_deg:.2f} deg, worst {a.worst_error_deg:.2f} deg "
              f"({worst_err['distance_m']:g} m), {100 * a.within_tol:.0f} % within 3 deg; "
              f"settle time median {a.median_settle_s:.2f} s, worst {a.worst_settle_s:.2f} s "
              f"({worst_settle['distance_m']:g} m), every gesture settled; peak joint speed "
              f"{motion.peak_joint_speed:.2f} rad/s; smallest joint-limit margin "
              f"{motion.pose_joint_limit_margin_deg:.1f} deg at a pointing pose and "
              f"{motion.min_joint_limit_margin_deg:.1f} deg along the motion (the rest pose); "
              f"no self-contact; median dimensionless jerk {motion.median_dimensionless_jerk:.0f};"
              f" the visitor picks every board right (errors {min(boards):.2f}-"
              f"{max(boards):.2f} deg)")
    assert a.invalid == a.unreachable == a.not_settled == a.self_contacts == 0
    assert a.board_correct == len(scene.boards) and quoted in doc, quoted
    c = next(r for r in records if r["board"] == "C")
    line = (f"{c['arm']} arm: pointing error {c['pointing_error_deg']:.2f} deg, settled "
            f"{c['settle_time']:.2f} s, joint-limit margin {c['joint_limit_margin_deg']:.1f} deg")
    for page in ("gestures.md", "cli.md"):
        assert line in (Path(__file__).parent.parent / "docs" / page).read_text(), (page, line)


# --- hostile: diverged physics, unstable servos, giant arms, NaN sites, bad robots ------------

SHIPPED = Path(robot_file.ROBOT_XML).read_text()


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


def _run_str(capsys, *argv) -> tuple[int, list[str], str]:
    code = cli_main([str(a) for a in argv])
    out = capsys.readouterr()
    return code, out.err.strip().splitlines(), out.out


def _gesture_json(capsys, robot: Path, target: str = "C") -> tuple[dict, list[str]]:
    code, err, out = _run_str(capsys, "gesture", "scene1", "--target", target, "--json",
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


@pytest.mark.parametrize(("variant", "needle"), [
    ("stiff", "servo head_pan is unstable"), ("stiff_no_force_limit", "is unstable"),
    ("stiff_wrist", "servo left_wrist_yaw is unstable"),
    ("wrist_3e4", "servo left_wrist_yaw is unstable"),
    ("geared_elbow", "servo left_elbow is unstable"),
    ("pushing_elbow", "servo left_elbow is unstable"),
    ("giant", "overlap by 24"), ("giant_5m", "floor and left_hand_collision overlap"),
    ("giant_upper", "overlap by"),
])
@pytest.mark.hostile
def test_unstable_or_giant_robot_gives_an_invalid_gesture(capsys, robots, variant, needle):
    rec, _ = _gesture_json(capsys, robots[variant])
    _assert_invalid(rec, needle, "the gesture is not run")


@pytest.mark.physics
@pytest.mark.hostile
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
@pytest.mark.hostile
def test_a_guided_trial_with_unstable_servos_is_invalid_and_runs_no_step(
        tmp_path, capsys, robots, variant, servo):
    """``run --robot`` with a servo unstable at the physics step: the trial is recorded
    invalid with the servo named (no decision, no step), never as a result."""
    short = tmp_path / "short.toml"
    short.write_text(Path(load_scene("scene1").path).read_text().replace(
        "time_limit = 90.0", "time_limit = 3.0"))
    summary = tmp_path / "s.json"
    code, err, text = _run_str(capsys, "run", short, "--robot", robots[variant], "--summary",
                           summary)
    assert code == 0, err
    s = json.loads(summary.read_text())
    assert s["valid"] is False and s["success"] is False and s["decisions"] == 0
    assert f"servo {servo} is unstable" in s["invalid_reason"]
    assert "the trial is not run" in s["invalid_reason"] and "INVALID" in text
    assert s["min_distance"] is None


@pytest.mark.hostile
def test_a_robot_with_stable_servos_is_usable(scene, robots):
    from guide_sim.sim.params import WorldParams
    from guide_sim.sim.plants.mujoco_plant import MujocoPlant

    assert MujocoPlant(scene).unusable is None
    stable = WorldParams(robot_xml=str(robots["wrist_1e4"]))
    assert MujocoPlant(scene, world=stable).unusable is None
    unstable = WorldParams(robot_xml=str(robots["wrist_3e4"]))
    assert "left_wrist_yaw" in MujocoPlant(scene, world=unstable).unusable


@pytest.mark.hostile
def test_stiff_robot_sweep_counts_every_gesture_invalid(tmp_path, capsys, robots):
    """R10: the sweep's rows and report say invalid, with the reason; no speeds or margins."""
    out = tmp_path / "o"
    code, err, text = _run_str(capsys, "gestures", "scene1", "--azimuth", "-90:90:90",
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


@pytest.mark.hostile
def test_giant_robot_sweep_writes_valid_json_and_no_measurements(tmp_path, capsys, robots):
    """R30: 25 m forearms; every line parses as strict JSON (no NaN)."""
    out = tmp_path / "o"
    code, err, _ = _run_str(capsys, "gestures", "scene1", "--azimuth", "-90:90:90", "--elevation",
                        "0:0:1", "--distance", "2", "--robot", robots["giant"], "--out", out,
                        "--no-progress")
    assert code == 0, err
    for line in (out / GESTURES_FILE).read_text().splitlines():
        rec = json.loads(line, parse_constant=lambda c: pytest.fail(f"{c} in a line"))
        _assert_invalid(rec, "start pose is not a physical state")


@pytest.mark.parametrize(("variant", "target", "needle"), [
    ("nan_site", "C", "site left_hand of the robot model not finite"),
    ("inf_site", "C", "site left_hand of the robot model not finite"),
    ("nan_right_quat", "D", "site right_hand of the robot model not finite"),
    ("far_site", "C", "site left_hand at [9.89e+299"),  # finite, but its distance overflows
])
@pytest.mark.hostile
def test_non_finite_hand_site_is_invalid_not_zero_degrees(capsys, robots, variant, target,
                                                          needle):
    rec, _ = _gesture_json(capsys, robots[variant], target)
    _assert_invalid(rec, "non-finite kinematics", needle)
    assert rec["ik_error_deg"] is None
    code, err, text = _run_str(capsys, "gesture", "scene1", "--target", target, "--robot",
                           robots[variant])
    assert code == 0 and "INVALID (non-finite kinematics" in text and "0.00 deg" not in text
    assert sum("MuJoCo" in line for line in err) <= 1  # the parser's NaN note, once


@pytest.mark.processes
@pytest.mark.hostile
def test_the_other_arm_of_a_nan_site_robot_still_measures(capsys, robots):
    rec, _ = _gesture_json(capsys, robots["nan_site"], "D")  # D is on the right
    assert rec["valid"] and rec["arm"] == "right" and rec["pointing_error_deg"] < 3.0


@pytest.mark.processes
@pytest.mark.hostile
def test_nan_gaze_site_is_invalid_in_gesture_and_gives_strict_json_rows(tmp_path, capsys,
                                                                       robots):
    rec, _ = _gesture_json(capsys, robots["nan_gaze"])
    _assert_invalid(rec, "gaze_error_deg not finite", "site gaze")
    out = tmp_path / "o"
    code, err, _ = _run_str(capsys, "gestures", "scene1", "--azimuth", "0:0:1", "--elevation",
                        "0:0:1", "--distance", "2", "--boards", "--robot", robots["nan_gaze"],
                        "--out", out, "--no-progress")
    assert code == 0, err
    rows = [json.loads(x, parse_constant=lambda c: pytest.fail(c))
            for x in (out / GESTURES_FILE).read_text().splitlines()]
    assert all(not r["valid"] for r in rows)
    assert rows[0]["target"] == [None, None, None]  # the targets start at the NaN eyes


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
@pytest.mark.hostile
def test_unusable_robot_file_is_one_line_exit_2_in_every_command(tmp_path, capsys, robots,
                                                                 variant, needles):
    out = tmp_path / "o"
    for argv in (["gesture", "scene1", "--target", "C", "--json"],
                 ["gestures", "scene1", "--out", out],
                 ["run", "scene1", "--summary", tmp_path / "s.json"]):
        code, err, text = _run_str(capsys, *argv, "--robot", robots[variant])
        assert code == 2 and len(err) == 1 and text == "", (argv, err)
        assert err[0].startswith(f"guide-sim: error: {robots[variant]}: --robot: ")
        assert all(n in err[0] for n in needles), err[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == []


@pytest.mark.parametrize("kind", ["directory", "fifo", "device"])
@pytest.mark.hostile
def test_robot_path_of_the_wrong_kind_says_so(tmp_path, capsys, kind):
    """R05, R24, R28: never read (a FIFO would block), never 'no such file'."""
    path = tmp_path / "r.xml"
    if kind == "directory":
        path.mkdir()
    elif kind == "fifo":
        os.mkfifo(path)
    else:
        path = Path("/dev/null")
    code, err, _ = _run_str(capsys, "gesture", "scene1", "--target", "C", "--robot", path)
    assert code == 2 and len(err) == 1
    assert ("is a directory" if kind == "directory" else "not a regular file") in err[0]


@pytest.mark.hostile
def test_ik_without_room_is_a_clear_error_not_no_solution_found(scene, robots):
    """R19 through the Python API: an elbow range of 0.9 rad passes the door with the default
    4-degree margin, not with a 0.5-rad one (the shipped robot passes both)."""
    wide = GestureParams(limit_margin=0.5)
    assert robot_file.check_robot_file(robots["short_elbow"]) == robots["short_elbow"]
    with pytest.raises(GuideSimError, match=r"joint left_elbow: range \[0, 0\.9\] is not wider"):
        robot_file.check_robot_file(robots["short_elbow"], gesture=wide)
    with pytest.raises(GuideSimError, match=r"left_elbow.*gesture\.limit_margin = 0\.5 rad"):
        GestureRunner(scene, wide, world=world.WorldParams(robot_xml=str(robots["short_elbow"])))
    assert GestureRunner(scene, wide).run(scene.panel_center("C"))["valid"]


@pytest.mark.hostile
def test_a_qp_without_solution_keeps_the_best_iterate(scene, monkeypatch):
    """A QP without solution (DAQP's exit flag; mink's NoSolutionFound) in a later iteration
    ends the iterations; the solve returns."""
    from guide_sim.sim.arm import gestures

    solver = GestureSolver(world.build_model(scene))
    q = world.make_data(solver.model).qpos.copy()
    target = scene.panel_center("C")
    calls = {"n": 0}
    real = gestures.daqp.solve

    def flaky(*args, **kwargs):
        calls["n"] += 1
        x, obj, exitflag, info = real(*args, **kwargs)
        return (x, obj, -1, info) if calls["n"] > 1 else (x, obj, exitflag, info)

    monkeypatch.setattr(gestures.daqp, "solve", flaky)
    g = solver.solve_pointing(q, target)
    assert g.iterations == 1 and calls["n"] == 2
    assert math.isfinite(g.ik_error_deg)


@pytest.mark.processes
@pytest.mark.hostile
def test_robot_with_include_measures_as_the_shipped_one(capsys, robots):
    """The with_include fixture of the QA round is a usable robot: same numbers."""
    rec, _ = _gesture_json(capsys, robots["with_include"])
    ref, _ = _gesture_json(capsys, Path(robot_file.ROBOT_XML))
    for r in (rec, ref):
        del r["ik_solve_ms"]
    assert rec == ref and rec["valid"]


@pytest.mark.hostile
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


@pytest.mark.hostile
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


@pytest.mark.hostile
def test_nan_target_is_invalid_without_physics(scene):
    out = GestureRunner(scene).run(np.array([np.nan, 1.0, 1.0]))
    _assert_invalid(out, "the target is not finite")
    assert out["target"] == [None, 1.0, 1.0] and out["duration"] == 0.0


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
@pytest.mark.hostile
def test_bad_ranges_are_one_line_and_nothing_written(tmp_path, capsys, args, needle):
    out = tmp_path / "o"
    code, err, _ = _run_str(capsys, "gestures", "scene1", "--out", out, *args)
    assert code == 2 and len(err) == 1, err
    assert needle in err[0] and "--" in err[0]
    assert not out.exists()


@pytest.mark.hostile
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
@pytest.mark.hostile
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


@pytest.mark.hostile
def test_documented_bounds_are_the_code_s(tmp_path):
    doc = (Path(__file__).parent.parent / "docs" / "gestures.md").read_text()
    for text in (f"[{sweep_mod.MIN_STEP_DEG:g}, {sweep_mod.MAX_STEP_DEG:g}] deg",
                 f"[{sweep_mod.MIN_DISTANCE_M:g}, {sweep_mod.MAX_DISTANCE_M:g}] m",
                 f"at most {sweep_mod.MAX_TARGETS} targets"):
        assert text in doc, text


# --- hostile: a full disk or a signal during the gesture sweep --------------------------------

SHORT = GOOD.replace("time_limit = 90.0", "time_limit = 3.0")


@pytest.fixture
def workdir(tmp_path):
    return scene_workdir(tmp_path, SHORT)


@pytest.mark.processes
@pytest.mark.hostile
def test_a_full_disk_leaves_no_partial_gesture_set(workdir):
    """D06, D18: gestures.jsonl, gestures.md and the heat maps all appear or none does; an
    --out directory the run created is removed again."""
    args = ["gestures", "S.toml", "--azimuth", "-30:30:30", "--elevation", "0:0:1",
            "--distance", "2", "--out", "o", "--no-progress"]
    proc = popen_cli(args, workdir, tmpdir=workdir / "tmp", limit=12_000)
    one_line(proc, 2, "cannot write")
    assert listing(workdir) == {"S.toml", "tmp"}
    (workdir / "o").mkdir()
    (workdir / "o" / "gestures.md").write_text("old report\n")
    proc = popen_cli(args, workdir, tmpdir=workdir / "tmp", limit=12_000)
    one_line(proc, 2, "cannot write")
    assert listing(workdir / "o") == {"gestures.md"}  # the old set untouched, nothing added
    assert (workdir / "o" / "gestures.md").read_text() == "old report\n"


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGHUP, signal.SIGINT],
                         ids=["SIGTERM", "SIGHUP", "SIGINT"])
@pytest.mark.processes
@pytest.mark.hostile
def test_a_signal_during_gestures_leaves_no_new_directory(workdir, sig):
    """SG05, SG06: the new, empty --out directory is removed with the temporary files."""
    proc = popen_cli(["gestures", "S.toml", "--out", "o", "--no-progress"], workdir)
    deadline = time.monotonic() + 60
    while not (workdir / "o").exists() and time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        time.sleep(0.05)
    time.sleep(1.0)  # into the sweep
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(sig)
    one_line(proc, 130 if sig == signal.SIGINT else 128 + sig, timeout=60)
    assert listing(workdir) == {"S.toml", "tmp"}

"""The gesture bench: sweeps in physics, their report, bad input, and another robot model."""

from __future__ import annotations

import json
import math
import re
import statistics
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from guide_sim.cli import main as cli_main
from guide_sim.gesture_bench.report import ERROR_MAP, REPORT_FILE, SETTLE_MAP, write_report
from guide_sim.gesture_bench.sweep import (
    GESTURES_FILE,
    AngleRange,
    GestureSweep,
    SweepSpec,
    run_sweep,
    view_angles_deg,
)
from guide_sim.scene import SCENES_DIR, load_scene
from guide_sim.sim import names, world
from guide_sim.sim.mujoco_plant import MujocoPlant
from guide_sim.sim.world import WorldParams
from guide_sim.trial.config import TrialConfig

DATA = Path(__file__).parent / "data"
LONG_ARMS = DATA / "robot_long_arms.xml"
ROBOT_XML = Path(world.ROBOT_XML)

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


@pytest.mark.processes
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
@pytest.mark.processes
def test_bad_sweep_arguments_exit_2_with_one_line(tmp_path, capsys, args, needle):
    out = tmp_path / "out"
    code, err, _ = _run(capsys, "gestures", "scene1", "--out", str(out), *args)
    assert code == 2 and len(err) == 1, err
    assert needle in err[0]
    assert not out.exists()


@pytest.mark.processes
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

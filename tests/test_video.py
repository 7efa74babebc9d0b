"""Videos of trials and gestures: frames and rate, decoding, camera, captions, bad input."""

from __future__ import annotations

import json
import math
import os
import subprocess
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest
from PIL import Image

from guide_sim import cli
from guide_sim.common import palette
from guide_sim.recording.video import (
    DEFAULT_VIDEO,
    Caption,
    CaptionDrawer,
    FrameClock,
    read_video,
)
from guide_sim.scene import SCENES_DIR, Scene, load_scene
from guide_sim.sim import names
from guide_sim.sim.render import HallRenderer, RenderingUnavailableError
from guide_sim.sim.world import build_model, make_data
from guide_sim.summary.results import WALL_CLOCK_FIELDS
from tests.hostile import GOOD, listing, one_line, popen_cli, scene_workdir

SHORT = 4.0  # s of simulated time per filmed trial (its still is at 3 s)


def _gl_works() -> bool:
    try:
        HallRenderer(build_model(load_scene("scene1")), 64, 48).close()
    except RenderingUnavailableError:
        return False
    return True


@pytest.fixture(scope="module")
def gl() -> None:
    """Skip where no OpenGL backend works (the bad-input tests run regardless)."""
    if not _gl_works():
        pytest.skip("no OpenGL backend (EGL) on this machine")


needs_gl = pytest.mark.usefixtures("gl")


@pytest.fixture(scope="module")
def short_scene(tmp_path_factory: pytest.TempPathFactory) -> Scene:
    text = (SCENES_DIR / "scene1.toml").read_text().replace("time_limit = 90.0",
                                                            f"time_limit = {SHORT}")
    path = tmp_path_factory.mktemp("scenes") / "short.toml"
    path.write_text(text)
    return load_scene(path)


def _cli(*args: str, env: dict | None = None) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "guide_sim", *args], capture_output=True,
                          text=True, check=False, env=env)


def _frames(path: Path) -> tuple[dict, list[np.ndarray]]:
    meta, frames = read_video(path)
    return meta, list(frames)


@pytest.fixture(scope="module")
def filmed(gl: None, tmp_path_factory: pytest.TempPathFactory, short_scene: Scene) -> dict:
    """One short trial filmed with a still at 3 s, and its summary."""
    d = tmp_path_factory.mktemp("film")
    out = _cli("run", short_scene.path, "--seed", "1", "--video", str(d / "t.mp4"),
               "--still", "3", str(d / "t3.png"), "--summary", str(d / "t.json"))
    assert out.returncode == 0, out.stderr
    return {"dir": d, "summary": json.loads((d / "t.json").read_text()),
            "video": _frames(d / "t.mp4")}


@needs_gl
@pytest.mark.processes
def test_video_has_30_frames_per_simulated_second_and_decodes(filmed: dict) -> None:
    meta, frames = filmed["video"]
    duration = filmed["summary"]["duration"]
    assert meta["fps"] == DEFAULT_VIDEO.fps == 30
    assert meta["size"] == (DEFAULT_VIDEO.width, DEFAULT_VIDEO.height)
    assert abs(len(frames) - duration * 30) <= 1, (len(frames), duration)
    assert meta["duration"] == pytest.approx(len(frames) / 30, abs=0.05)  # real-time playback
    assert all(f.shape == (480, 640, 3) for f in frames)
    # Real images that change as the trial goes on (the robot and visitor move).
    assert min(float(f.std()) for f in frames) > 10.0
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 2.0
    assert sorted(p.name for p in filmed["dir"].iterdir()) == ["t.json", "t.mp4", "t3.png"]


@needs_gl
@pytest.mark.processes
def test_still_is_the_video_frame_of_its_time(filmed: dict) -> None:
    _, frames = filmed["video"]
    still = np.asarray(Image.open(filmed["dir"] / "t3.png").convert("RGB")).astype(int)
    diffs = [np.abs(f.astype(int) - still).mean() for f in frames]
    assert int(np.argmin(diffs)) == 3 * 30
    assert diffs[90] < 4.0  # only H.264 compression apart


@needs_gl
@pytest.mark.processes
def test_stills_without_a_video_are_the_same_frames(filmed: dict, short_scene: Scene,
                                                    tmp_path: Path) -> None:
    out = _cli("run", short_scene.path, "--seed", "1", "--still", "3", str(tmp_path / "a.png"),
               "--still", "1000", str(tmp_path / "end.png"))
    assert out.returncode == 0, out.stderr
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.png", "end.png"]

    def png(p: Path) -> np.ndarray:
        return np.asarray(Image.open(p).convert("RGB")).astype(int)

    assert np.abs(png(tmp_path / "a.png") - png(filmed["dir"] / "t3.png")).mean() < 0.5
    _, frames = filmed["video"]
    assert np.abs(png(tmp_path / "end.png") - frames[-1]).mean() < 4.0  # the last frame


@needs_gl
@pytest.mark.processes
def test_filming_does_not_change_the_trial(filmed: dict, short_scene: Scene,
                                            tmp_path: Path) -> None:
    out = _cli("run", short_scene.path, "--seed", "1", "--summary", str(tmp_path / "u.json"))
    assert out.returncode == 0, out.stderr
    again = json.loads((tmp_path / "u.json").read_text())
    filmed_summary = dict(filmed["summary"])
    for k in WALL_CLOCK_FIELDS:
        filmed_summary.pop(k), again.pop(k)
    assert filmed_summary == again


@needs_gl
@pytest.mark.processes
def test_gesture_video_covers_the_motion_and_a_held_second(tmp_path: Path) -> None:
    out = _cli("gesture", "scene1", "--target", "C", "--json", "--video",
               str(tmp_path / "g.mp4"))
    assert out.returncode == 0, out.stderr
    g = json.loads(out.stdout)
    assert g["settle_time"] is not None
    _, frames = _frames(tmp_path / "g.mp4")
    expected = math.floor(g["settle_time"] * 30 + 1e-6) + 1 + 30  # motion + 1 s held
    assert abs(len(frames) - expected) <= 1
    def changed(a: np.ndarray, b: np.ndarray) -> int:
        """Pixels below the caption band that differ clearly."""
        return int((np.abs(a[50:].astype(int) - b[50:].astype(int)).max(axis=2) > 40).sum())

    assert changed(frames[-1], frames[-2]) == 0  # held
    assert changed(frames[-1], frames[0]) > 150  # the arm rose


@needs_gl
@pytest.mark.parametrize("separation", [0.8, 4.0, 9.0, 14.0])
def test_tracking_camera_keeps_robot_and_visitor_in_view(separation: float) -> None:
    scene = load_scene("scene1")
    model = build_model(scene)
    data = make_data(model)
    robot = np.array([1.5, 2.0])
    visitor = robot + separation * np.array([np.cos(0.6), np.sin(0.6)])
    for joint, v in ((names.BASE_X, robot[0]), (names.BASE_Y, robot[1]),
                     (names.VISITOR_X, visitor[0]), (names.VISITOR_Y, visitor[1])):
        data.qpos[model.joint(joint).qposadr[0]] = v
    mujoco.mj_forward(model, data)
    with HallRenderer(model, 320, 240) as r:
        img = r.render(data)
        pos, fwd, up = r.camera_pose()
        tan_v = math.tan(math.radians(r.fovy) / 2)
    assert img.shape == (240, 320, 3)
    right = np.cross(fwd, up)
    for xy in (robot, visitor):
        for z in (0.0, 1.7):  # feet and head
            d = np.array([xy[0], xy[1], z]) - pos
            depth = d @ fwd
            assert depth > 0
            assert abs(d @ up) / depth < tan_v
            assert abs(d @ right) / depth < tan_v * 320 / 240


def test_frame_clock_counts_frames_of_simulated_time() -> None:
    clock = FrameClock(30)
    ticks = np.arange(1, 301) * 0.02  # 6 s of 50 Hz control periods
    counts = [clock.due(t) for t in ticks]
    assert sum(counts) == 181 and max(counts) == 1  # frames 0 .. 180 (t = 0 .. 6 s)
    assert clock.due(6.0) == 0
    slow = FrameClock(30)
    assert slow.due(0.1) == 4  # a long step owes every frame it skipped (0, 1/30, 2/30, 3/30)


def test_caption_shows_the_behavior_in_its_colour() -> None:
    drawer = CaptionDrawer()
    black = np.zeros((480, 640, 3), np.uint8)
    for behavior in ("pointing", "leading"):
        img = drawer.draw(black, 12.0, Caption(behavior=behavior, utterance="Board C."))
        want = np.array(palette.rgb8(palette.behavior_color(behavior)))
        close = np.abs(img.astype(int) - want).max(axis=2) < 12
        assert close[:40].sum() > 300, behavior  # the badge, in the top band
        assert close[100:].sum() == 0
        assert img[30:60].max() > 200  # the utterance line is drawn


# --- bad input: one line, exit 2, nothing written, before the trial ------------------------


@pytest.mark.parametrize(("extra", "needle"), [
    (["--video", "{d}"], "is a directory"),
    (["--video", "{d}/x.avi"], "expected a .mp4"),
    (["--video", "{d}/missing/x.mp4"], "does not exist"),
    (["--video", "{d}/x.mp4", "--summary", "{d}/x.mp4"], "name the same file"),
    (["--video", "{scene}"], "--video"),
    (["--video", "{d}/x.mp4", "--kinematic"], "needs physics"),
    (["--still", "2", "{d}/x.jpg"], "expected a .png"),
    (["--still", "soon", "{d}/x.png"], "number of seconds"),
    (["--still", "-1", "{d}/x.png"], ">= 0"),
    (["--video", "{d}/x.mp4", "--still", "1", "{d}/x.mp4"], "expected a .png"),
])
def test_bad_video_input_exits_2_with_one_line_and_no_files(
        tmp_path: Path, capsys: pytest.CaptureFixture, extra: list[str], needle: str) -> None:
    scene = tmp_path / "s.toml"
    scene.write_text((SCENES_DIR / "scene1.toml").read_text())
    args = [a.format(d=tmp_path, scene=scene) for a in extra]
    assert cli.main(["run", str(scene), *args]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and needle in err[0], err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


@pytest.mark.parametrize("command", [["run", "scene1", "--summary", "{d}/x.json"],
                                     ["gesture", "scene1", "--target", "C", "--json"]])
@pytest.mark.processes
def test_no_gl_backend_is_one_line_before_the_run(tmp_path: Path, command: list[str]) -> None:
    env = {**os.environ, "MUJOCO_GL": "disable"}  # MuJoCo then loads no OpenGL backend
    args = [a.format(d=tmp_path) for a in command]
    out = _cli(*args, "--video", str(tmp_path / "x.mp4"), env=env)
    assert out.returncode == 2, out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "--video" in lines[0] and "OpenGL" in lines[0], lines
    assert out.stdout == ""  # no trial summary: nothing ran
    assert list(tmp_path.iterdir()) == []


# --- hostile: a full disk while filming -------------------------------------------------------

SHORT_TOML = GOOD.replace("time_limit = 90.0", "time_limit = 3.0")


@pytest.fixture
def workdir(tmp_path):
    return scene_workdir(tmp_path, SHORT_TOML)


@needs_gl
@pytest.mark.parametrize(("case", "args", "limit"), [
    ("D03 run video", ["run", "S.toml", "--planner", "apf", "--video", "v.mp4"], 60_000),
    ("D19 video and summary", ["run", "S.toml", "--planner", "apf", "--video", "v.mp4",
                               "--summary", "s.json"], 60_000),
    ("D20 gesture video", ["gesture", "S.toml", "--target", "C", "--video", "g.mp4"], 30_000),
], ids=lambda x: x if isinstance(x, str) else "")
@pytest.mark.processes
@pytest.mark.hostile
def test_a_full_disk_leaves_no_truncated_video(workdir, case, args, limit):
    """One line (no ffmpeg messages), exit 2, no .mp4 and no temporary file."""
    proc = popen_cli(args, workdir, tmpdir=workdir / "tmp", limit=limit)
    one_line(proc, 2, "cannot write")
    assert listing(workdir) == {"S.toml", "tmp"}

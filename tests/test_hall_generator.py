"""Guiding halls drawn from a seed (guide_sim.scene.halls, hall_checks, names): valid, at
stake, the same bytes for the same seed, and every refusal one line naming what is wrong."""

from __future__ import annotations

import hashlib
from pathlib import Path

import numpy as np
import pytest

from guide_sim import cli
from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.scene import load_scene, scene_from_bytes, scene_sources
from guide_sim.scene.hall_checks import (
    ROUTE_INSIDE_MIN,
    hall_refusal,
    inside_length,
    straight_route,
)
from guide_sim.scene.hall_params import HallParams
from guide_sim.scene.halls import DRAWS, generate, hall_name
from guide_sim.scene.names import MAX_HALLS, generated_seeds
from planner.params import ParameterError

SEEDS = range(30)
HARD = HallParams(size_min=20.0, size_max=30.0, clutter=5.0, avoid_count=4, avoid_size=3.0)


@pytest.fixture(scope="module")
def halls():
    return {s: generate(s) for s in SEEDS}


def test_the_same_seed_gives_the_same_bytes_on_every_machine():
    """A fixed digest: integers drawn from PCG64 and written as n / 20 (no trigonometry, no
    platform-dependent formatting); a change that moves it moves every generated hall."""
    h = hashlib.sha256()
    for s in range(5):
        h.update(generate(s).text.encode())
    assert h.hexdigest() == "3fe1464d837bea24b68ee5760463ccefb535d36b54ca1a3bbd8d2dfe1fca55db"
    h = hashlib.sha256()
    for s in (123456789, 2**32 - 1):  # seeds no other test uses, other knobs
        h.update(generate(s, HARD).text.encode())
    assert h.hexdigest() == "2ffa3398164d5d06d219feeacf7e3cc3570636f1877df588012564be9add84a1"
    assert generate(7).text == generate(7).text
    assert len({generate(s).text for s in range(10)}) == 10


@pytest.mark.parametrize("seed", SEEDS)
def test_a_generated_hall_is_a_guiding_task(halls, seed):
    g = halls[seed]
    scene = g.scene
    assert scene.name == f"generated{seed}"
    assert scene_from_bytes(g.text.encode(), "x.toml").boards == scene.boards  # a scene file
    assert 3 <= len(scene.boards) <= 6
    assert 1 <= len(scene.avoid) <= 2
    w, h = scene.hall_size
    assert 12.0 <= w <= 18.0 and 12.0 <= h <= 18.0
    assert round(w / 0.2) * 0.2 == pytest.approx(w)
    assert hall_refusal(scene) is None
    route, length = straight_route(scene)
    assert np.isfinite(length) and inside_length(scene, route) >= ROUTE_INSIDE_MIN - 0.2
    start, goal = np.array(scene.task.human_start), scene.destination.view_point
    assert np.hypot(*(start - goal)) >= 0.5 * np.hypot(w, h) - 0.1
    assert not scene.in_avoid(np.array([start, goal])).any()


def test_the_halls_hold_thin_partitions_and_display_cases(halls):
    boxes = [min(o.size) for g in halls.values() for o in g.scene.obstacles if o.size]
    cylinders = [o for g in halls.values() for o in g.scene.obstacles if o.shape == "cylinder"]
    assert sum(t <= 0.4 for t in boxes) >= 20 and any(t <= 0.15 for t in boxes)
    assert len(cylinders) >= 20
    assert any(o.height >= 1.5 for g in halls.values() for o in g.scene.obstacles)
    assert all(g.draws >= 1 and len(g.refusals) == g.draws - 1 for g in halls.values())


def test_the_knobs_move_the_halls():
    big = [generate(s, HARD).scene for s in range(5)]
    assert all(min(s.hall_size) >= 20.0 and max(s.hall_size) <= 30.0 for s in big)
    assert np.mean([len(s.obstacles) for s in big]) > 2 * np.mean(
        [len(generate(s).scene.obstacles) for s in range(5)])
    assert all(hall_name(3, HARD).startswith("generated3-") for _ in range(2))
    assert generate(3, HARD).scene.name == hall_name(3, HARD) != "generated3"


# --- the checks, on halls drawn by hand ------------------------------------------------------

_PASSAGE = """name = "passage"
[hall]
size = [10.0, 6.0]
[[obstacles]]
shape = "box"
center = [5.0, 2.0]
size = [0.2, 4.0]
height = 2.0
[[boards]]
name = "A"
position = [9.85, 1.5]
view_point = [8.8, 1.5]
[[boards]]
name = "B"
position = [0.15, 5.0]
view_point = [1.2, 5.0]
[[avoid]]
shape = "box"
center = {center}
size = {size}
[task]
destination = "A"
human_start = [1.5, 1.5]
robot_start = [1.5, 2.7]
"""
"""A wall across the hall with one 2 m gap at its north end (y 4-6)."""


@pytest.mark.parametrize(("center", "size", "refusal"), [
    ("[5.0, 5.0]", "[2.0, 2.0]", "the avoid areas close the visitor's only way"),
    ("[5.0, 4.8]", "[2.0, 1.6]", "the robot's base does not fit a passage"),  # 0.4 m left
    ("[8.5, 5.0]", "[1.0, 1.0]", "a straight walker's route crosses 0.00 m of avoid area"),
    ("[5.0, 4.6]", "[2.0, 1.2]", None),  # 0.8 m left beside the area: both pass
])
def test_each_check_refuses_its_hall(center, size, refusal):
    scene = scene_from_bytes(_PASSAGE.format(center=center, size=size).encode(), "p.toml")
    got = hall_refusal(scene)
    assert (got is None) if refusal is None else got.startswith(refusal), got


def test_knobs_that_make_no_hall_are_one_line_naming_the_seed():
    cramped = HallParams(size_min=8.0, size_max=8.0, clutter=8.0, avoid_count=6,
                         avoid_size=6.0)
    with pytest.raises(GuideSimError, match=rf"^generated:1: no valid hall in {DRAWS} draws"):
        generate(1, cramped)


@pytest.mark.parametrize(("key", "value"), [("halls.clutter", "9"), ("halls.size_min", "7"),
                                            ("halls.avoid_count", "0"),
                                            ("halls.avoid_size", "6.5")])
def test_knobs_out_of_range_are_refused(key, value):
    with pytest.raises(GuideSimError, match=key.replace(".", r"\.")):
        DEFAULT_CONFIG.with_overrides([f"{key}={value}"])
    with pytest.raises(ParameterError, match="size_min"):
        HallParams(size_min=20.0, size_max=12.0)


# --- the names ------------------------------------------------------------------------------

def test_generated_names_one_hall_or_a_range():
    assert generated_seeds("generated:7") == range(7, 8)
    assert generated_seeds("generated:3-5") == range(3, 6)
    assert generated_seeds(f"generated:0-{MAX_HALLS - 1}") == range(MAX_HALLS)
    assert load_scene("generated:4").boards == generate(4).scene.boards
    assert load_scene("generated:4", HARD).name == hall_name(4, HARD)
    sources = scene_sources("generated:2-3")
    assert [s.spec for s in sources] == ["generated:2", "generated:3"]
    assert sources[1].data == generate(3).text.encode()
    assert scene_sources("scene1")[0].data is None


@pytest.mark.parametrize(("spec", "message"), [
    ("generated:abc", "expected generated:SEED or generated:A-B"),
    ("generated:5-2", "the range ends (2) before it starts (5)"),
    ("generated:-3", "expected generated:SEED"),
    ("generated:0-10000", "10,001 halls; a range names at most 10,000"),
    ("generated:4294967296", "seeds are at most"),
])
def test_a_bad_generated_name_is_one_line(spec, message):
    with pytest.raises(GuideSimError) as e:
        generated_seeds(spec)
    assert str(e.value).startswith(spec) and message in str(e.value)
    assert "\n" not in str(e.value)


def test_load_scene_refuses_a_range():
    with pytest.raises(GuideSimError, match="names 2 halls; give one seed"):
        load_scene("generated:1-2")


# --- the commands -----------------------------------------------------------------------------

def test_halls_writes_scene_files_and_previews(tmp_path: Path, capsys):
    out = tmp_path / "halls"
    assert cli.main(["halls", "--seeds", "2-3", "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == [
        "generated2.png", "generated2.toml", "generated3.png", "generated3.toml"]
    assert (out / "generated3.toml").read_bytes() == generate(3).text.encode()
    assert load_scene(out / "generated2.toml").avoid == generate(2).scene.avoid
    assert (out / "generated2.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "2 halls" in capsys.readouterr().out


@pytest.mark.parametrize(("argv", "message"), [
    (["halls", "--seeds", "abc"], "--seeds abc: expected generated:SEED or generated:A-B"),
    (["halls", "--seeds", "5-2"], "--seeds 5-2: the range ends (2) before it starts (5)"),
    (["halls", "--seeds", "0-10000"], "10,001 halls"),
    (["halls", "--seeds", "1", "--set", "halls.clutter=9"], "halls.clutter"),
    (["halls", "--seeds", "1", "--set", "halls.size_min=8", "--set", "halls.size_max=8",
      "--set", "halls.avoid_count=6", "--set", "halls.avoid_size=6", "--set",
      "halls.clutter=8"], "generated:1: no valid hall in 100 draws"),
    (["run", "generated:abc", "--kinematic"], "generated:abc: expected"),
    (["run", "generated:5-2", "--kinematic"], "the range ends"),
    (["show", "generated:1-3", "-o", "{d}/x.png"], "names 3 halls; give one seed"),
    (["experiment", "--scenes", "scene1,generated:abc", "--kinematic", "--out", "{d}/s"],
     "generated:abc: expected"),
    (["experiment", "--scenes", "generated:0-10000", "--kinematic", "--out", "{d}/s"],
     "10,001 halls"),
    (["experiment", "--scenes", "generated:0-1", "--kinematic", "--set",
      "halls.avoid_size=0.1", "--out", "{d}/s"], "halls.avoid_size"),
])
def test_bad_hall_input_is_one_line_exit_2_nothing_written(tmp_path: Path, capsys, argv,
                                                           message):
    out = tmp_path / "out"
    argv = [a.format(d=tmp_path) for a in argv]
    if argv[0] == "halls":
        argv += ["--out", str(out)]
    assert cli.main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert sorted(tmp_path.iterdir()) == []


def test_run_and_env_take_a_generated_hall(capsys):
    assert cli.main(["run", "generated:0", "--kinematic", "--planner", "apf"]) == 0
    assert capsys.readouterr().out.startswith("generated0 apf seed=0: ")
    from guide_sim.env import GuideEnv

    env = GuideEnv("generated:5", plant="kinematic", overrides={"halls.avoid_count": 3})
    assert env.scene.name == hall_name(5, HallParams(avoid_count=3))
    env.close()


@pytest.mark.processes
def test_an_experiment_runs_on_a_range_of_generated_halls(tmp_path: Path):
    out = tmp_path / "study"
    argv = ["experiment", "--scenes", "generated:0-1", "--planners", "mcts,apf", "--trials", "1",
            "--kinematic", "--workers", "1", "--no-progress", "--out", str(out)]
    assert cli.main(argv) == 0
    rows = (out / "trials.jsonl").read_text().splitlines()
    assert sorted(r.split('"scene": "')[1].split('"')[0] for r in rows) == [
        "generated0", "generated0", "generated1", "generated1"]
    assert (out / "scenes" / "generated1.toml").read_bytes() == generate(1).text.encode()
    assert cli.main(argv) == 0  # resumes: the same bytes, nothing to run
    assert len((out / "trials.jsonl").read_text().splitlines()) == 4
    tables = (out / "tables.md").read_text()
    assert "### Pooled over 2 generated halls" in tables
    assert "| mcts - apf | ambiguity_ratio | 2 | 2 |" in tables
    assert (out / "halls_differences_kinematic.png").read_bytes()[:4] == b"\x89PNG"
    sweep = argv[:-2] + ["--out", str(tmp_path / "b"), "--set", "halls.clutter=1,2"]
    assert cli.main(sweep) == 2


def test_halls_refuses_an_out_that_is_a_file(tmp_path: Path, capsys):
    target = tmp_path / "f"
    target.write_text("x")
    assert cli.main(["halls", "--seeds", "1", "--out", str(target)]) == 2
    assert "exists and is not a directory" in capsys.readouterr().err
    assert target.read_text() == "x" and sorted(tmp_path.iterdir()) == [target]

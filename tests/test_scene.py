"""Scene files: the shipped scenes load; every refusal names the file, the key and the problem."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from guide_sim.common.errors import SceneError
from guide_sim.scene import SCENES_DIR, load_scene
from tests.conftest import SCENE_NAMES

GOOD = (SCENES_DIR / "scene1.toml").read_text()


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_shipped_scene_loads_with_reachable_destination(scenes, name):
    scene = scenes[name]
    assert len(scene.boards) == 4
    assert scene.avoid, "every scene has an inconspicuous affordance space"
    layout = scene.layout
    assert layout.shape == (60, 80)
    assert layout.lookup(layout.free_human, np.array(scene.task.human_start))
    assert layout.lookup(layout.free_human, np.array(scene.destination.view_point))


def _write(tmp_path: Path, text: str) -> Path:
    p = tmp_path / "bad.toml"
    p.write_text(text)
    return p


REFUSALS = [
    ("unknown top key", GOOD + "\ncolour = 1\n", "colour", "unknown key"),
    ("unknown nested key", GOOD.replace('label = "wet floor"', 'label = "wet floor"\nwet = 1'),
     "avoid[0].wet", "unknown key"),
    ("wrong type", GOOD.replace("time_limit = 90.0", 'time_limit = "long"'),
     "task.time_limit", "expected a number"),
    ("start in obstacle", GOOD.replace("human_start = [1.5, 6.0]", "human_start = [4.5, 9.5]"),
     "task.human_start", "inside an obstacle"),
    ("start outside hall", GOOD.replace("human_start = [1.5, 6.0]", "human_start = [-3.0, 6.0]"),
     "task.human_start", "outside the hall"),
    ("view point in obstacle", GOOD.replace("view_point = [3.0, 10.8]", "view_point = [4.5, 9.5]"),
     "boards[0].view_point", "inside an obstacle"),
    ("view point outside", GOOD.replace("view_point = [3.0, 10.8]", "view_point = [3.0, 30.0]"),
     "boards[0].view_point", "outside the hall"),
    ("unknown destination", GOOD.replace('destination = "C"', 'destination = "Z"'),
     "task.destination", "unknown board"),
    ("polygon too small", GOOD.replace(
        'shape = "box"\ncenter = [8.5, 7.2]\nsize = [2.6, 4.4]',
        'shape = "polygon"\npoints = [[1.0, 1.0], [2.0, 2.0]]'),
     "avoid[0].points", "at least 3 points"),
    ("non-positive size", GOOD.replace("size = [2.4, 0.8]", "size = [2.4, 0.0]"),
     "obstacles[1].size", "positive"),
    ("non-positive radius", GOOD.replace("radius = 0.45", "radius = -0.45"),
     "obstacles[0].radius", "positive"),
    ("syntax error", GOOD.replace("[task]", "[task"), "(syntax)", "TOML syntax error"),
    ("unreachable destination", GOOD + """
[[obstacles]]
shape = "box"
center = [13.5, 6.0]
size = [0.3, 11.9]
height = 2.0
""", "task.destination", "unreachable"),
]


@pytest.mark.parametrize(("case", "text", "key", "problem"), REFUSALS, ids=[r[0] for r in REFUSALS])
def test_refusals_name_file_key_problem(tmp_path, case, text, key, problem):
    path = _write(tmp_path, text)
    with pytest.raises(SceneError) as info:
        load_scene(path)
    msg = str(info.value)
    assert str(path) in msg and key in msg and problem in msg, msg
    assert "\n" not in msg


def test_missing_file_lists_builtin_scenes(tmp_path):
    with pytest.raises(SceneError, match="scene1, scene2, scene3"):
        load_scene(tmp_path / "nope.toml")


@pytest.mark.processes
def test_cli_bad_scene_exits_2_with_one_line(tmp_path):
    path = _write(tmp_path, GOOD.replace('destination = "C"', 'destination = "Z"'))
    out = subprocess.run([sys.executable, "-m", "guide_sim", "predict", str(path)],
                         capture_output=True, text=True, check=False)
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1 and "task.destination" in lines[0] and "Traceback" not in out.stderr


def test_layout_masks(scene1):
    layout = scene1.layout
    centers = layout.cell_centers()
    # A cell inside the wet floor is avoid, one far outside is not; avoid does not block walking.
    assert layout.lookup(layout.avoid, np.array([8.5, 6.0]))
    assert not layout.lookup(layout.avoid, np.array([3.0, 6.0]))
    assert layout.lookup(layout.free_human, np.array([8.5, 6.0]))
    # Walls are inflated by the body radius.
    assert not layout.free_human[:, 0].any() and not layout.free_human[0, :].any()
    assert centers.shape == (60, 80, 2)


def test_planner_memory_estimate_covers_the_real_arrays(scene1):
    """The bound on boards x cells (MAX_PLANNER_BYTES) uses planner_bytes: it must cover what
    the visitor model really keeps (transitions, Q and advantage) plus its temporaries, without
    overstating it by much."""
    from guide_sim.scene.loader import planner_bytes
    from planner.mdp import MotionModel, solved

    values, _, tr = solved(scene1.layout, MotionModel())
    kept = values.Q.nbytes + values.advantage.nbytes + tr.next_cell.nbytes + tr.blocked.nbytes
    estimate = planner_bytes(scene1.layout.n_cells, len(scene1.boards))
    assert kept < estimate < 3 * kept


@pytest.mark.parametrize(("heading", "stored"), [(0.0, 0.0), (3.5, 3.5 - 2 * np.pi),
                                                 (-6.0, -6.0 + 2 * np.pi)])
def test_headings_are_stored_wrapped(tmp_path, heading, stored):
    path = _write(tmp_path, GOOD.replace("robot_heading = 0.0", f"robot_heading = {heading}"))
    assert load_scene(path).task.robot_heading == pytest.approx(stored)


@pytest.mark.parametrize("name", SCENE_NAMES)
def test_clearance_skipping_far_footprints_is_exact(scenes, name):
    """Scene.clearance skips footprints whose bounding disc is farther than the walls, and
    Scene.clearance_xy computes it on floats; both equal the minimum over every footprint,
    bit for bit (NaN points stay NaN)."""
    scene = scenes[name]
    rng = np.random.default_rng(3)
    w, h = scene.hall_size
    for boards in (False, True):
        shapes = [o.footprint for o in scene.obstacles] + (
            [b.panel_footprint(scene.hall) for b in scene.boards] if boards else [])
        for n in (1, 5, 40):
            xy = rng.uniform([-0.5, -0.5], [w + 0.5, h + 0.5], size=(n, 2))
            xy[0] = [np.nan, 1.0] if n == 40 else xy[0]
            every = np.minimum.reduce([xy[:, 0], xy[:, 1], w - xy[:, 0], h - xy[:, 1],
                                       *(s.signed_distance(xy) for s in shapes)])
            assert scene.clearance(xy, boards=boards).tobytes() == every.tobytes()
            # the float version, point by point (NaN points go through the numpy one)
            floats = np.array(scene.clearance_xy([tuple(p) for p in xy.tolist()],
                                                 boards=boards))
            assert floats.tobytes() == every.tobytes()
            near = np.array(shapes[n % len(shapes)].bounds()[0]) + rng.normal(0, 0.5, (5, 2))
            assert np.array(scene.clearance_xy([tuple(p) for p in near.tolist()],
                                               boards=boards)).tobytes() == \
                scene.clearance(near, boards=boards).tobytes()
    for shape in shapes:  # a bounding disc holds its footprint
        c, r = shape.bounds()
        ring = c + (r + 1e-9) * np.column_stack([np.cos(t := np.linspace(0, 6.3, 50)), np.sin(t)])
        assert (shape.signed_distance(ring) > 0).all()

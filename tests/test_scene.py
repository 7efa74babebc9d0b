"""Scene files: the shipped scenes load; every refusal names the file, the key and the problem."""

from __future__ import annotations

import resource
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from guide_sim.common.errors import SceneError
from guide_sim.scene import SCENES_DIR, load_scene
from tests.conftest import SCENE_NAMES
from tests.hostile import assert_refused, listing, run_cli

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


# --- hostile: scene files that are broken, huge, directories or BOM-led -----------------------

@pytest.fixture
def workdir(tmp_path, monkeypatch):
    """An empty current directory; the test checks that nothing appears in it."""
    monkeypatch.chdir(tmp_path)
    return tmp_path


def _sub(old: str, new: str) -> str:
    assert old in GOOD, old
    return GOOD.replace(old, new)


def _with_obstacles(n: int) -> str:
    block = ('\n[[obstacles]]\nshape = "cylinder"\ncenter = [15.5, 0.5]\nradius = 0.1\n'
             'height = 1.0\n')
    return GOOD + block * n


def _with_boards(n: int) -> str:
    block = ('\n[[boards]]\nname = "X{i}"\nposition = [0.15, {y}]\n'
             'view_point = [1.2, {y}]\n')
    return GOOD + "".join(block.format(i=i, y=3.0 + 0.1 * (i % 40)) for i in range(n))


WALLED_IN = GOOD + "".join(
    f'\n[[obstacles]]\nshape = "box"\ncenter = [{x}, {y}]\nsize = [{sx}, {sy}]\nheight = 1.0\n'
    for x, y, sx, sy in ((2.5, 5.75, 1.2, 0.1), (2.5, 4.25, 1.2, 0.1), (1.95, 5.0, 0.1, 1.6),
                         (3.05, 5.0, 0.1, 1.6)))


SCENE_CASES = [
    # (id, file text or bytes, key, problem)
    ("not utf-8", GOOD.encode() + b"\n# caf\xe9\n", "(file)", "not UTF-8"),
    ("nested arrays", "a = " + "[" * 3000 + "]" * 3000, "(syntax)", "nested too deeply"),
    ("too large", GOOD + "#" * (1 << 20), "(file)", "at most"),
    ("name with slash", _sub('name = "scene1"', 'name = "../../etc"'), "name",
     "not an identifier"),
    ("name dots", _sub('name = "scene1"', 'name = ".."'), "name", "not an identifier"),
    ("name hidden", _sub('name = "scene1"', 'name = ".hidden"'), "name", "not an identifier"),
    ("name newline", _sub('name = "scene1"', 'name = "a\\nb"'), "name", "printable"),
    ("name empty", _sub('name = "scene1"', 'name = ""'), "name", "empty"),
    ("name too long", _sub('name = "scene1"', f'name = "{"a" * 65}"'), "name", "longer"),
    ("board name control", _sub('name = "A"', 'name = "A\\u0007"'), "boards[0].name",
     "printable"),
    ("heading nan", _sub("robot_heading = 0.0", "robot_heading = nan"), "task.robot_heading",
     "finite"),
    ("heading inf", _sub("human_heading = 0.0", "human_heading = -inf"), "task.human_heading",
     "finite"),
    ("heading huge", _sub("robot_heading = 0.0", "robot_heading = 1e10"), "task.robot_heading",
     "radians"),
    ("heading degrees", _sub("robot_heading = 0.0", "robot_heading = 90"),
     "task.robot_heading", "radians"),
    ("time limit below a decision", _sub("time_limit = 90.0", "time_limit = 0.01"),
     "task.time_limit", ">= 1"),
    ("time limit huge", _sub("time_limit = 90.0", "time_limit = 1e9"), "task.time_limit",
     "<= 3600"),
    ("arrival radius tiny", _sub("arrival_radius = 0.8", "arrival_radius = 0.01"),
     "task.arrival_radius", ">= 0.2"),
    ("arrival radius covers hall", _sub("arrival_radius = 0.8", "arrival_radius = 100.0"),
     "task.arrival_radius", "already arrived"),
    ("visitor starts arrived", _sub("human_start = [1.5, 6.0]", "human_start = [14.5, 6.0]"),
     "task.arrival_radius", "already arrived"),
    ("hall 500 m", _sub("size = [16.0, 12.0]", "size = [500.0, 500.0]"), "hall.size",
     "at most 200"),
    ("hall too many cells", _sub("size = [16.0, 12.0]", "size = [150.0, 150.0]"), "hall.size",
     "100,000 cells"),
    ("hall huge", _sub("size = [16.0, 12.0]", "size = [1e308, 1e308]"), "hall.size",
     "at most 200 m"),
    ("too many boards for memory", _sub("size = [16.0, 12.0]", "size = [80.0, 50.0]")
     .replace("[[boards]]", "[[boards]]", 1) + _with_boards(8)[len(GOOD):], "boards",
     "MiB"),
    ("too many boards", _with_boards(40), "boards", "at most 32"),
    ("too many obstacles", _with_obstacles(501), "obstacles", "at most 500"),
    ("obstacle height huge", _sub("height = 1.1", "height = 1e300"), "obstacles[0].height",
     "<= 10"),
    ("obstacle radius zero-ish", _sub("radius = 0.45", "radius = 1e-300"),
     "obstacles[0].radius", ">= 0.01"),
    ("obstacle yaw huge", _sub("size = [2.4, 0.8]", "size = [2.4, 0.8]\nyaw = 1e10"),
     "obstacles[1].yaw", "radians"),
    ("obstacle far away", _sub("center = [4.5, 9.5]", "center = [4.5e9, 9.5]"),
     "obstacles[0].center", "far outside"),
    ("polygon too many points", _sub('shape = "box"\ncenter = [8.5, 7.2]\nsize = [2.6, 4.4]',
                                     'shape = "polygon"\npoints = ['
                                     + ", ".join(f"[{8 + (i % 2) * 0.1}, {i * 0.05}]"
                                                 for i in range(100)) + "]"),
     "avoid[0].points", "at most 64"),
    ("polygon no area", _sub('shape = "box"\ncenter = [8.5, 7.2]\nsize = [2.6, 4.4]',
                             'shape = "polygon"\npoints = [[1.0, 1.0], [2.0, 2.0], [3.0, 3.0]]'),
     "avoid[0].points", "no area"),
    ("polygon self-crossing", _sub('shape = "box"\ncenter = [8.5, 7.2]\nsize = [2.6, 4.4]',
                                   'shape = "polygon"\n'
                                   'points = [[6.0, 6.0], [10.0, 9.0], [10.0, 6.0], [6.0, 7.0]]'),
     "avoid[0].points", "cross"),
    ("robot walled in", WALLED_IN, "task.robot_start", "cannot drive"),
    ("robot on the visitor", _sub("robot_start = [2.5, 5.0]", "robot_start = [1.5, 6.0]"),
     "task.robot_start", "from the visitor"),
    ("robot touching the visitor", _sub("robot_start = [2.5, 5.0]", "robot_start = [2.1, 6.0]"),
     "task.robot_start", "more than 0.75 m"),
    ("robot start at a wall", _sub("robot_start = [2.5, 5.0]", "robot_start = [0.3, 5.0]"),
     "task.robot_start", "inside an obstacle or a wall"),
    ("value nested in a pair", _sub("center = [4.5, 9.5]", "center = " + "[" * 50 + "]" * 50),
     "obstacles[0].center", "expected [x, y]"),
]


@pytest.mark.parametrize(("case", "text", "key", "problem"), SCENE_CASES,
                         ids=[c[0] for c in SCENE_CASES])
@pytest.mark.hostile
def test_scene_file_refused(workdir, case, text, key, problem):
    scene = workdir / "bad.toml"
    if isinstance(text, bytes):
        scene.write_bytes(text)
    else:
        scene.write_text(text)
    before = listing(workdir)
    code, out, err = run_cli(["export-mjcf", str(scene), "-o", str(workdir / "out.xml")])
    line = assert_refused(code, err, str(scene), key, problem)
    assert len(line) < 400, line
    assert out == ""
    assert listing(workdir) == before


@pytest.mark.hostile
def test_scene_that_is_a_directory(workdir):
    (workdir / "d.toml").mkdir()
    assert_refused(*run_cli(["predict", str(workdir / "d.toml")])[::2], "not a regular file")


@pytest.mark.hostile
def test_shipped_scenes_still_load():
    from guide_sim.scene import BUILTIN_SCENES, load_scene

    for name in BUILTIN_SCENES:
        assert load_scene(name).name == name


@pytest.mark.hostile
def test_big_hall_is_refused_before_allocating(workdir):
    """A 500 x 500 m hall would need ~30 GB; the refusal costs no memory to speak of."""
    scene = workdir / "big.toml"
    scene.write_text(_sub("size = [16.0, 12.0]", "size = [199.0, 199.0]"))
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    code, _, err = run_cli(["predict", str(scene)])
    assert_refused(code, err, "hall.size", "100,000 cells")
    assert resource.getrusage(resource.RUSAGE_SELF).ru_maxrss - rss0 < 50_000  # kB


@pytest.mark.hostile
def test_heading_is_wrapped(workdir):
    from guide_sim.scene import load_scene

    scene = workdir / "turned.toml"
    scene.write_text(_sub("robot_heading = 0.0", "robot_heading = 6.0"))
    assert load_scene(scene).task.robot_heading == pytest.approx(6.0 - 2 * 3.141592653589793)


@pytest.mark.parametrize("prefix", [b"\xef\xbb\xbf", b"\xef\xbb\xbf\n\n", b"\xef\xbb\xbf# c\n"])
@pytest.mark.hostile
def test_a_scene_with_a_byte_order_mark_says_so(workdir, prefix):
    """C30: a UTF-8 BOM (some editors write one) was 'Invalid statement (at line 1,
    column 1)'; the one line names the BOM."""
    (workdir / "bom.toml").write_bytes(prefix + GOOD.encode())
    code, _, err = run_cli(["run", "bom.toml", "--kinematic", "--summary", "s.json"])
    assert_refused(code, err, "bom.toml", "byte order mark (BOM)")
    assert listing(workdir) == {"bom.toml"}

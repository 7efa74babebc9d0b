"""Scene files (TOML): load and validate into a Scene; one line naming file, key and problem.

The format, every key, its units and defaults: docs/scene-format.md. What is refused and every
bound below, with its reason: docs/input-validation.md. Bounds are checked where a number
enters, before anything is allocated from it (the grid, the planner's arrays, the MuJoCo model).
"""

from __future__ import annotations

import stat
import tomllib
from pathlib import Path

import numpy as np

from guide_sim.common.errors import SceneError
from guide_sim.scene.builtin import builtin_scene_names, resolve_scene_path
from guide_sim.scene.hall import GRID_CELL
from guide_sim.scene.model import AvoidArea, Board, Obstacle, Scene, Task
from guide_sim.scene.placement import check_placement
from guide_sim.scene.reader import (
    TableReader,
    array_of_tables,
    check_scene_name,
    in_box,
    pair,
    short,
)
from planner.geometry import Box
from planner.mdp import MotionModel, make_actions

# The keys each table may hold (anything else is refused as an unknown key).
TOP_KEYS = frozenset({"name", "description", "hall", "obstacles", "boards", "avoid", "task",
                      "bystanders", "group"})
HALL_KEYS = frozenset({"size"})
BYSTANDER_KEYS = frozenset({"count"})
GROUP_KEYS = frozenset({"size"})
OBSTACLE_KEYS = {"box": frozenset({"shape", "center", "size", "yaw", "height"}),
                 "cylinder": frozenset({"shape", "center", "radius", "height"})}
"""Keys of an [[obstacles]] table, by its shape."""
BOARD_KEYS = frozenset({"name", "position", "view_point"})
AVOID_KEYS = {"polygon": frozenset({"label", "shape", "points"}),
              "box": frozenset({"label", "shape", "center", "size", "yaw"})}
"""Keys of an [[avoid]] table, by its shape."""
TASK_KEYS = frozenset({"destination", "human_start", "robot_start", "human_heading",
                       "robot_heading", "time_limit", "arrival_radius"})

MAX_FILE_BYTES = 1 << 20
"""A scene file is at most 1 MiB (the shipped ones are ~1.5 kB)."""
MAX_HALL_SIDE = 200.0
"""Largest hall side [m]."""
MAX_GRID_CELLS = 100_000
"""Largest planner grid (cells of GRID_CELL = 0.2 m: e.g. 80 m x 50 m); the shipped halls have
4,800."""
MAX_PLANNER_BYTES = 512 * 2**20
"""Largest estimated peak of the visitor model's arrays (:func:`planner_bytes`): 512 MiB."""
MAX_BOARDS = 32
MAX_BYSTANDERS = 32
"""Most bystanders a hall may hold (``[bystanders] count``, ``bystanders.count``): each is
walked by navground every update period."""
MAX_GROUP = 5
"""Most visitors guided together (``[group] size``, ``group.size``): Moussaid et al. 2010
(PLoS ONE 5(4):e10047) observed groups of up to 5."""
MAX_OBSTACLES = 500
MAX_AVOID_AREAS = 100
MAX_POLYGON_POINTS = 64
"""Avoid polygons: at most this many points (ear clipping is cubic in them)."""
MIN_SIZE = 0.01
"""Smallest obstacle or avoid-box dimension [m] (MuJoCo geoms of zero size are refused)."""
MAX_OBSTACLE_HEIGHT = 10.0
"""Tallest obstacle [m] (the walls are 2.5 m)."""
MIN_TIME_LIMIT = 1.0
"""Shortest time limit [s]: one decision period of the guide (t_per_step = 1 s), i.e. 50
control periods of 20 ms."""
MAX_TIME_LIMIT = 3600.0
"""Longest time limit [s] (one hour: 180,000 control periods of trajectory)."""
MIN_ARRIVAL_RADIUS = GRID_CELL
"""Smallest arrival radius [m]: one grid cell, so that standing on the view point's cell can
count as arrived."""


def planner_bytes(n_cells: int, n_goals: int) -> int:
    """Estimated peak memory [bytes] of the visitor model on a grid (planner.mdp), the largest
    allocation a scene causes: per cell and action (n_a = 33), the transitions (next cell int64
    and blocked flags, with as many temporaries while they are built) and, per goal, the Q and
    advantage arrays (float64) with their temporaries while solving: about 8 n_a (4 G + 3)
    bytes per cell (measured: 5.0 kB per cell with 4 boards, 18 kB with 16)."""
    n_a = make_actions(MotionModel(), GRID_CELL).n
    return 8 * n_a * (4 * n_goals + 3) * n_cells


def _read_obstacle(r: TableReader, hall: tuple[float, float]) -> Obstacle:
    shape = r.string("shape")
    height = dict(positive=True, low=MIN_SIZE, high=MAX_OBSTACLE_HEIGHT)
    side = max(hall)
    if shape == "box":
        r.check_keys(OBSTACLE_KEYS["box"])
        ob = Obstacle(
            "box",
            r.pair("center"),
            r.number("height", **height),
            size=r.pair("size", positive=True, low=MIN_SIZE, high=2 * side),
            yaw=r.angle("yaw", 0.0),
        )
    elif shape == "cylinder":
        r.check_keys(OBSTACLE_KEYS["cylinder"])
        ob = Obstacle(
            "cylinder",
            r.pair("center"),
            r.number("height", **height),
            radius=r.number("radius", positive=True, low=MIN_SIZE, high=side),
        )
    else:
        raise r.fail("shape", f"unknown shape {short(shape)} (choose box or cylinder)")
    in_box(r.path, r.key("center"), ob.center, hall, 1.0, "an obstacle's centre")
    return ob


def _polygon_area(poly: tuple[tuple[float, float], ...]) -> float:
    p = np.asarray(poly, float)
    return 0.5 * abs(float(np.dot(p[:, 0], np.roll(p[:, 1], -1))
                           - np.dot(np.roll(p[:, 0], -1), p[:, 1])))


def _segments_cross(a: np.ndarray, b: np.ndarray, c: np.ndarray, d: np.ndarray) -> bool:
    """Whether segments ab and cd properly intersect (touching at a shared vertex is not)."""
    def orient(p: np.ndarray, q: np.ndarray, r: np.ndarray) -> float:
        return float((q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0]))
    d1, d2 = orient(c, d, a), orient(c, d, b)
    d3, d4 = orient(a, b, c), orient(a, b, d)
    return d1 * d2 < 0 and d3 * d4 < 0


def _check_simple(path: str, key: str, poly: tuple[tuple[float, float], ...]) -> None:
    """A polygon encloses an area and its edges do not cross (the floor patch is triangulated
    into a MuJoCo mesh, the planner tests points against it)."""
    if _polygon_area(poly) < MIN_SIZE**2:
        raise SceneError(path, key, "the polygon encloses no area (collinear or repeated points)")
    p = np.asarray(poly, float)
    n = len(p)
    for i in range(n):
        for j in range(i + 2, n):
            if i == 0 and j == n - 1:
                continue  # neighbours through the closing edge
            if _segments_cross(p[i], p[(i + 1) % n], p[j], p[(j + 1) % n]):
                raise SceneError(path, key, f"edges {i} and {j} cross: the polygon must be "
                                 "simple (list its points around its boundary)")


def _read_avoid(r: TableReader, hall: tuple[float, float]) -> AvoidArea:
    shape = r.string("shape")
    label = r.name("label", "avoid area")
    if shape == "polygon":
        r.check_keys(AVOID_KEYS["polygon"])
        pts = r.get("points")
        if not isinstance(pts, list):
            raise r.fail("points", "expected a list of [x, y]")
        if len(pts) < 3:
            raise r.fail("points", f"a polygon needs at least 3 points, got {len(pts)}")
        if len(pts) > MAX_POLYGON_POINTS:
            raise r.fail("points", f"{len(pts)} points, at most {MAX_POLYGON_POINTS} allowed")
        poly = tuple(pair(r.path, f"{r.key('points')}[{i}]", p) for i, p in enumerate(pts))
        for i, p in enumerate(poly):
            in_box(r.path, f"{r.key('points')}[{i}]", p, hall, 1.0, "an avoid area's point")
        _check_simple(r.path, r.key("points"), poly)
        return AvoidArea(label, poly)
    if shape == "box":
        r.check_keys(AVOID_KEYS["box"])
        center = r.pair("center")
        in_box(r.path, r.key("center"), center, hall, 1.0, "an avoid area's centre")
        box = Box(center, r.pair("size", positive=True, low=MIN_SIZE, high=2 * max(hall)),
                  r.angle("yaw", 0.0))
        return AvoidArea(label, tuple((float(x), float(y)) for x, y in box.corners()))
    raise r.fail("shape", f"unknown shape {short(shape)} (choose polygon or box)")


def load_scene(name_or_path: str | Path) -> Scene:
    """Load and validate a scene; raise SceneError naming the file, key and problem."""
    path = resolve_scene_path(name_or_path)
    return _load(path, _read_text(path))


def scene_from_bytes(data: bytes, path: str | Path) -> Scene:
    """The scene whose file, read at ``path``, held ``data``: checked as :func:`load_scene`
    checks a file, without reading or writing one (a study's worker gets the bytes its
    parent read; ``path`` need not exist here)."""
    where = str(path)
    if len(data) > MAX_FILE_BYTES:
        raise SceneError(where, "(file)", f"a scene file is at most {MAX_FILE_BYTES} bytes")
    return _load(Path(path), _decode(where, data))


def _load(path: Path, text: str) -> Scene:
    where = str(path)
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise SceneError(where, "(syntax)", f"TOML syntax error: {e}") from None
    except RecursionError:
        raise SceneError(where, "(syntax)", "arrays or tables nested too deeply") from None
    return _parse(where, doc, default_name=path.stem)


def _read_text(path: Path) -> str:
    """The file's text: a regular file of at most MAX_FILE_BYTES, UTF-8."""
    where = str(path)
    try:
        info = path.stat()
        if not stat.S_ISREG(info.st_mode):
            raise SceneError(where, "(file)", "not a regular file")
        if info.st_size > MAX_FILE_BYTES:
            raise SceneError(where, "(file)", f"{info.st_size} bytes; a scene file is at most "
                             f"{MAX_FILE_BYTES} bytes")
        with path.open("rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except FileNotFoundError:
        builtin = ", ".join(builtin_scene_names())
        raise SceneError(
            where, "(file)", f"no such scene file (built-in scenes: {builtin})"
        ) from None
    except OSError as e:
        raise SceneError(where, "(file)", f"cannot read: {e.strerror}") from None
    if len(data) > MAX_FILE_BYTES:
        raise SceneError(where, "(file)", f"a scene file is at most {MAX_FILE_BYTES} bytes")
    return _decode(where, data)


def _decode(where: str, data: bytes) -> str:
    if data.startswith(b"\xef\xbb\xbf"):  # TOML's parser calls it an invalid statement
        raise SceneError(where, "(file)", "starts with a UTF-8 byte order mark (BOM), which "
                         "TOML does not allow: save the file as UTF-8 without a BOM")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise SceneError(where, "(file)", f"not UTF-8 text (byte 0x{data[e.start]:02x} at "
                         f"offset {e.start})") from None


def _parse(where: str, doc: dict, default_name: str) -> Scene:
    top = TableReader(where, doc, "")
    top.check_keys(TOP_KEYS)
    name = top.string("name", default_name)
    check_scene_name(where, "name" if "name" in doc else
                     "name (none given: the file's name; set name = \"...\")", name)
    hall = TableReader(where, top.get("hall"), "hall")
    hall.check_keys(HALL_KEYS)
    size = hall.pair("size", positive=True)
    if max(size) > MAX_HALL_SIDE:
        raise SceneError(where, "hall.size", f"{size[0]:g} m x {size[1]:g} m: a side is at most "
                         f"{MAX_HALL_SIDE:g} m")
    n_cells = round(size[0] / GRID_CELL) * round(size[1] / GRID_CELL)
    if n_cells > MAX_GRID_CELLS:
        raise SceneError(where, "hall.size", f"{size[0]:g} m x {size[1]:g} m is {n_cells:,} grid "
                         f"cells of {GRID_CELL:g} m; at most {MAX_GRID_CELLS:,} cells allowed "
                         f"(the planner needs ~{planner_bytes(1, 4) / 1e3:.1f} kB per cell "
                         "with 4 boards)")

    obstacles = tuple(_read_obstacle(r, size) for r in array_of_tables(
        where, doc, "obstacles", required=False, limit=MAX_OBSTACLES))
    boards: list[Board] = []
    for r in array_of_tables(where, doc, "boards", required=True, limit=MAX_BOARDS):
        r.check_keys(BOARD_KEYS)
        boards.append(Board(r.name("name"), r.pair("position"), r.pair("view_point")))
    if len(boards) < 2:
        raise SceneError(where, "boards", f"need at least 2 boards, got {len(boards)}")
    names = [b.name for b in boards]
    if len(set(names)) != len(names):
        raise SceneError(where, "boards", f"board names must be unique, got {short(names)}")
    need = planner_bytes(n_cells, len(boards))
    if need > MAX_PLANNER_BYTES:
        raise SceneError(where, "boards", f"{len(boards)} boards on {n_cells:,} grid cells need "
                         f"~{need / 2**20:,.0f} MiB for the visitor model; at most "
                         f"{MAX_PLANNER_BYTES / 2**20:,.0f} MiB allowed (fewer boards or a "
                         "smaller hall)")
    avoid = tuple(_read_avoid(r, size) for r in array_of_tables(
        where, doc, "avoid", required=False, limit=MAX_AVOID_AREAS))

    t = TableReader(where, top.get("task"), "task")
    t.check_keys(TASK_KEYS)
    task = Task(
        destination=t.string("destination"),
        human_start=t.pair("human_start"),
        robot_start=t.pair("robot_start"),
        human_heading=t.angle("human_heading", 0.0),
        robot_heading=t.angle("robot_heading", 0.0),
        time_limit=t.number("time_limit", 90.0, low=MIN_TIME_LIMIT, high=MAX_TIME_LIMIT,
                            why=" s (one decision period at least, one hour at most)"),
        arrival_radius=t.number("arrival_radius", 0.8, low=MIN_ARRIVAL_RADIUS,
                                why=" m (one grid cell)"),
    )
    if task.destination not in names:
        raise SceneError(where, "task.destination",
                         f"unknown board {short(task.destination)} (boards: "
                         f"{short(', '.join(names))})")
    crowd = TableReader(where, top.get("bystanders", {}), "bystanders")
    crowd.check_keys(BYSTANDER_KEYS)
    bystanders = crowd.get("count", 0)
    if isinstance(bystanders, bool) or not isinstance(bystanders, int):
        raise crowd.fail("count", f"expected a whole number, got {short(bystanders)}")
    if not 0 <= bystanders <= MAX_BYSTANDERS:
        raise crowd.fail("count", f"must be >= 0 and <= {MAX_BYSTANDERS}, got {bystanders}")
    group = TableReader(where, top.get("group", {}), "group")
    group.check_keys(GROUP_KEYS)
    group_size = group.get("size", 1)
    if isinstance(group_size, bool) or not isinstance(group_size, int):
        raise group.fail("size", f"expected a whole number, got {short(group_size)}")
    if not 1 <= group_size <= MAX_GROUP:
        raise group.fail("size", f"must be >= 1 and <= {MAX_GROUP}, got {group_size}")
    scene = Scene(
        name=name,
        description=top.string("description", ""),
        path=where,
        hall_size=size,
        obstacles=obstacles,
        boards=tuple(boards),
        avoid=avoid,
        task=task,
        bystanders=bystanders,
        group_size=group_size,
    )
    check_placement(scene)
    return scene



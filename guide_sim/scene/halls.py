"""Guiding halls nobody designed: a scene file drawn from a seed (``generated:SEED``).

Every claim measured on the three shipped halls rests on halls their tuners drew; benchmarks
that researchers trust sample their environments instead (ProcTHOR, Deitke et al., NeurIPS
2022; Arena-Rosnav's random maps, Kaestner et al., IROS 2021). A generated hall holds walls
(the hall's own), display cases and partitions (thin ones too, some standing out of a wall),
3-6 boards on the walls, a visitor's start far from the destination board, the robot beside
it, and avoid areas where they are at stake: the first on the route a visitor walking
straight to the destination would take, the others on it or beside it.

A draw is refused, and the next one drawn from the same stream, when the loader refuses it
or a check of guide_sim.scene.hall_checks fails; :data:`DRAWS` refusals in a row are a
GuideSimError naming the seed. Every coordinate is a whole number of 0.05 m drawn with
``Generator.integers`` and written as ``n / 20``, so the same seed and knobs give the same
bytes on every machine (no trigonometry, no platform-dependent float formatting).
"""

from __future__ import annotations

import hashlib
import json
import math
from dataclasses import dataclass, fields

import numpy as np

from guide_sim.common.errors import GuideSimError, SceneError
from guide_sim.scene.hall_checks import hall_refusal, route_cells, straight_route
from guide_sim.scene.hall_params import HallParams
from guide_sim.scene.loader import scene_from_bytes
from guide_sim.scene.model import Scene

U = 20
"""Coordinates are whole numbers of 1 / U m (0.05 m)."""
CELL_U = 4
"""The planner's grid cell (0.2 m) in units: hall sides are multiples of it."""
DRAWS = 100
"""Draws per seed before the knobs are refused (each refused draw is drawn again)."""
SALT = 32
"""Mixed into every seed's stream (issue 32), so that a hall's stream differs from a trial's."""
VIEW_DEPTH = 21
"""A board's view point stands 1.05 m out of its wall (as in the shipped halls) [units]."""
BOARD_WALL = 3
"""A board's position: 0.15 m inside its wall (its panel's post) [units]."""
BOARD_GAP = 50
"""Boards on one wall stand at least 2.5 m apart, and 1.5 m from a corner [units]."""
CORNER = 30
KEEP_CLEAR = 14
"""Obstacles keep 0.7 m from the starts and the view points [units]."""
AVOID_CLEAR_START = 24
"""Avoid areas keep 1.2 m from the visitor's start ... [units]"""
AVOID_CLEAR_GOAL = 28
"""... and 1.4 m from the destination's view point (the arrival radius, 0.8 m, and a
body) [units]."""
AVOID_APART = 10
"""Avoid areas keep 0.5 m apart (a visitor's body passes between them) [units]."""
LABELS = ("wet floor", "cable trench", "freshly waxed floor", "cordoned zone",
          "restoration work", "fragile floor mosaic")
YAWS = ("0.0", "0.0", "0.0", "0.3", "-0.5")
"""Display cases stand mostly square to the walls; some turned (radians, written as is)."""
HEADINGS = ("0.0", "0.785", "1.571", "2.356", "-3.141", "-2.356", "-1.571", "-0.785")
"""The eight compass headings [rad], from +x counter-clockwise."""
OFFSETS = ((20, 0), (16, 12), (12, 16), (0, 20), (-12, 16), (-16, 12), (-20, 0), (-16, -12),
           (-12, -16), (0, -20), (12, -16), (16, -12))
"""Where the robot may start: 1 m from the visitor (3-4-5 triangles, exact) [units]."""


def _m(n: int) -> str:
    """Units as metres in TOML: ``n / 20`` is correctly rounded and repr() is the shortest
    text that reads back to it, on every machine."""
    return repr(int(n) / U)


def _pair(x: int, y: int) -> str:
    return f"[{_m(x)}, {_m(y)}]"


@dataclass(frozen=True)
class _Spot:
    """A point [units] that obstacles keep clear of."""

    x: int
    y: int


class _Draw:
    """One draw of a hall from ``rng``: its TOML text, built in the order of the file."""

    def __init__(self, rng: np.random.Generator, params: HallParams) -> None:
        self.rng, self.p = rng, params

    def whole(self, low: int, high: int) -> int:
        """A whole number in [low, high]."""
        return int(self.rng.integers(low, high + 1))

    def _pick(self, options: tuple[str, ...]) -> str:
        return options[self.whole(0, len(options) - 1)]

    def size(self) -> tuple[int, int]:
        lo = math.ceil(self.p.size_min * U / CELL_U - 1e-9)
        hi = math.floor(self.p.size_max * U / CELL_U + 1e-9)
        return self.whole(lo, hi) * CELL_U, self.whole(lo, hi) * CELL_U

    def boards(self, w: int, h: int) -> list[tuple[int, int, int, int]]:
        """3-6 boards on the walls, (x, y, view x, view y) [units]."""
        out: list[tuple[int, int, int, int]] = []
        want = self.whole(3, 6)
        for _ in range(40):
            if len(out) == want:
                break
            side = self.whole(0, 3)
            along = w if side < 2 else h
            t = self.whole(CORNER, along - CORNER)
            if side == 0:
                b = (t, BOARD_WALL, t, BOARD_WALL + VIEW_DEPTH)
            elif side == 1:
                b = (t, h - BOARD_WALL, t, h - BOARD_WALL - VIEW_DEPTH)
            elif side == 2:
                b = (BOARD_WALL, t, BOARD_WALL + VIEW_DEPTH, t)
            else:
                b = (w - BOARD_WALL, t, w - BOARD_WALL - VIEW_DEPTH, t)
            if all((b[0] - o[0]) ** 2 + (b[1] - o[1]) ** 2 >= BOARD_GAP**2 for o in out):
                out.append(b)
        return out

    def start(self, w: int, h: int, goal: tuple[int, int]) -> tuple[int, int] | None:
        """The visitor's start: inside, at least half the hall's diagonal from the goal."""
        need = (w * w + h * h) // 4
        for _ in range(50):
            x, y = self.whole(20, w - 20), self.whole(20, h - 20)
            if (x - goal[0]) ** 2 + (y - goal[1]) ** 2 >= need:
                return x, y
        return None

    def robot_start(self, w: int, h: int, human: tuple[int, int], goal: tuple[int, int]
                    ) -> tuple[int, int]:
        """1 m from the visitor, the direction most towards the goal that stays inside."""
        gx, gy = goal[0] - human[0], goal[1] - human[1]
        inside = [(dx, dy) for dx, dy in OFFSETS
                  if 14 <= human[0] + dx <= w - 14 and 14 <= human[1] + dy <= h - 14]
        dx, dy = max(inside, key=lambda o: o[0] * gx + o[1] * gy)
        return human[0] + dx, human[1] + dy

    def obstacle(self, w: int, h: int, spots: list[_Spot]) -> str | None:
        """A display case (box or round) or a partition (thin, tall; some out of a wall),
        clear of ``spots``; None when 20 places were all too near one."""
        kind = self.whole(0, 5)
        for _ in range(20):
            if kind <= 1:  # partition: 0.1-0.4 m thick, 1.5-4 m long, 1.5-2.2 m high
                t, length = self.whole(2, 8), self.whole(30, 80)
                height = self._pick(("1.5", "2.0", "2.2"))
                along_x = self.whole(0, 1) == 1
                sx, sy = (length, t) if along_x else (t, length)
                if kind == 1:  # out of a wall, leaving a passage at its free end
                    if along_x:
                        cx = sx // 2 if self.whole(0, 1) else w - sx // 2
                        cy = self.whole(40, h - 40)
                    else:
                        cy = sy // 2 if self.whole(0, 1) else h - sy // 2
                        cx = self.whole(40, w - 40)
                else:
                    cx, cy = self.whole(20 + sx // 2, w - 20 - sx // 2), \
                        self.whole(20 + sy // 2, h - 20 - sy // 2)
                text = (f'shape = "box"\ncenter = {_pair(cx, cy)}\nsize = {_pair(sx, sy)}\n'
                        f"height = {height}\n")
                reach = (sx * sx + sy * sy) ** 0.5 / 2
            elif kind <= 3:  # long display case, 0.6-2.4 m x 0.5-1.0 m, maybe turned
                a, b = self.whole(12, 48), self.whole(10, 20)
                sx, sy = (a, b) if self.whole(0, 1) else (b, a)
                cx, cy = self.whole(24, w - 24), self.whole(24, h - 24)
                text = (f'shape = "box"\ncenter = {_pair(cx, cy)}\nsize = {_pair(sx, sy)}\n'
                        f"yaw = {self._pick(YAWS)}\n"
                        f"height = {self._pick(('0.9', '1.0', '1.1'))}\n")
                reach = (sx * sx + sy * sy) ** 0.5 / 2
            else:  # round display case
                r = self.whole(6, 12)
                cx, cy = self.whole(20, w - 20), self.whole(20, h - 20)
                text = (f'shape = "cylinder"\ncenter = {_pair(cx, cy)}\nradius = {_m(r)}\n'
                        "height = 1.1\n")
                reach = float(r)
            if all(((cx - s.x) ** 2 + (cy - s.y) ** 2) ** 0.5 > reach + KEEP_CLEAR
                   for s in spots):
                return "[[obstacles]]\n" + text + "\n"
        return None

    def avoid(self, route: np.ndarray, human: tuple[int, int], goal: tuple[int, int],
              on_route: bool, placed: list[tuple[int, int, int, int]]
              ) -> tuple[str, tuple[int, int, int, int]] | None:
        """An avoid box centred on the route (between 30 % and 70 % of its cells) or beside
        it, clear of the visitor's start, the destination's view point and the boxes already
        ``placed`` (centre and size [units]): its TOML text and box; None when 10 places
        were all too near one."""
        s = self.p.avoid_size * U
        for _ in range(10):
            sx = self.whole(round(0.6 * s), round(1.4 * s))
            sy = self.whole(round(0.6 * s), round(1.4 * s))
            i = self.whole(len(route) * 3 // 10, max(len(route) * 7 // 10, len(route) * 3 // 10))
            cx, cy = round(route[i, 0] * U), round(route[i, 1] * U)
            if not on_route:  # beside: across the route's direction, just touching it
                j = min(i + 3, len(route) - 1)
                dx, dy = route[j] - route[max(i - 3, 0)]
                norm = float(np.sqrt(dx * dx + dy * dy)) or 1.0
                side = 1 if self.whole(0, 1) else -1
                off = (max(sx, sy) / 2 + self.whole(0, 10)) * side / norm
                cx, cy = round(cx - dy * off), round(cy + dx * off)
            apart = all(abs(cx - o[0]) * 2 >= sx + o[2] + 2 * AVOID_APART
                        or abs(cy - o[1]) * 2 >= sy + o[3] + 2 * AVOID_APART for o in placed)
            if (apart and _box_gap(cx, cy, sx, sy, human) > AVOID_CLEAR_START
                    and _box_gap(cx, cy, sx, sy, goal) > AVOID_CLEAR_GOAL):
                text = (f'[[avoid]]\nlabel = "{self._pick(LABELS)}"\nshape = "box"\n'
                        f"center = {_pair(cx, cy)}\nsize = {_pair(sx, sy)}\n\n")
                return text, (cx, cy, sx, sy)
        return None


def _box_gap(cx: int, cy: int, sx: int, sy: int, p: tuple[int, int]) -> float:
    """Distance [units] from point ``p`` to an axis-aligned box (0 inside)."""
    dx = max(abs(p[0] - cx) - sx / 2, 0.0)
    dy = max(abs(p[1] - cy) - sy / 2, 0.0)
    return (dx * dx + dy * dy) ** 0.5


def hall_name(seed: int, params: HallParams) -> str:
    """``generatedSEED`` with the default knobs, else ``generatedSEED-DIGEST`` (the knobs'
    8-hex digest), so that halls drawn with other knobs never share a name."""
    if params == HallParams():
        return f"generated{seed}"
    text = json.dumps({f.name: getattr(params, f.name) for f in fields(params)},
                      sort_keys=True)
    return f"generated{seed}-{hashlib.sha256(text.encode()).hexdigest()[:8]}"


def _draw(rng: np.random.Generator, seed: int, params: HallParams) -> tuple[str, str]:
    """One draw: the hall's TOML text, or ("", why it was refused)."""
    d = _Draw(rng, params)
    name = hall_name(seed, params)
    w, h = d.size()
    boards = d.boards(w, h)
    if len(boards) < 3:
        return "", "fewer than 3 boards fit on the walls"
    dest = d.whole(0, len(boards) - 1)
    goal = boards[dest][2:]
    human = d.start(w, h, goal)
    if human is None:
        return "", "no start far enough from the destination"
    robot = d.robot_start(w, h, human, goal)
    spots = [_Spot(*human), _Spot(*robot)] + [_Spot(b[2], b[3]) for b in boards]
    head = (f'name = "{name}"\ndescription = "generated:{seed}: a guiding hall drawn from its '
            f'seed (guide_sim.scene.halls)"\n\n[hall]\nsize = {_pair(w, h)}\n\n')
    n_obstacles = round(params.clutter * (w / U) * (h / U) / 100.0)
    obstacles = [o for o in (d.obstacle(w, h, spots) for _ in range(n_obstacles)) if o]
    board_text = [f'[[boards]]\nname = "{chr(65 + i)}"\nposition = {_pair(b[0], b[1])}\n'
                  f"view_point = {_pair(b[2], b[3])}\n\n" for i, b in enumerate(boards)]
    gx, gy = goal[0] - human[0], goal[1] - human[1]
    heading = HEADINGS[_sector(gx, gy)]
    task = (f'[task]\ndestination = "{chr(65 + dest)}"\nhuman_start = {_pair(*human)}\n'
            f"robot_start = {_pair(*robot)}\nhuman_heading = {heading}\n"
            f"robot_heading = {heading}\n")
    bare = head + "".join(obstacles) + "".join(board_text)
    try:
        plain = scene_from_bytes((bare + task).encode(), f"{name}.toml")
    except SceneError as e:
        return "", f"{e.key}: {e.problem}"
    route, _ = straight_route(plain)
    avoid: list[str] = []
    placed: list[tuple[int, int, int, int]] = []
    for k in range(params.avoid_count):
        a = d.avoid(route, human, goal, k == 0 or d.whole(0, 1) == 1, placed)
        if a is None and k == 0:
            return "", "no avoid area fits on the route clear of the start and the destination"
        if a is not None:
            avoid.append(a[0])
            placed.append(a[1])
    layout = plain.layout
    _, detour = route_cells(layout, layout.free_robot, np.asarray(plain.task.robot_start),
                            layout.destination_xy)
    limit = max(90, 10 * math.ceil(0.6 * detour)) if math.isfinite(detour) else 90
    text = bare + "".join(avoid) + task + f"time_limit = {limit}.0\n"
    return text, ""


def _sector(dx: int, dy: int) -> int:
    """The nearest of the eight compass headings to (dx, dy), by integer comparisons
    (tan 22.5 deg = 0.41421: 29 / 70 to 4e-5)."""
    ax, ay = abs(dx), abs(dy)
    if 70 * ay <= 29 * ax:
        base = 0
    elif 70 * ax <= 29 * ay:
        base = 2
    else:
        base = 1
    if dx >= 0 and dy >= 0:
        return base
    if dx < 0 and dy >= 0:
        return 4 - base
    if dx < 0:
        return (4 + base) % 8
    return (8 - base) % 8


@dataclass(frozen=True)
class GeneratedHall:
    """A generated hall: its scene file's text, the scene, and the draws it took."""

    seed: int
    text: str
    scene: Scene
    draws: int
    """How many draws it took (1: the first draw passed every check)."""
    refusals: tuple[str, ...]
    """Why each refused draw was refused, in order (``draw N: reason``)."""


def generate(seed: int, params: HallParams | None = None) -> GeneratedHall:
    """The guiding hall of ``seed``: draws from the seed's stream until one passes the loader
    and :func:`~guide_sim.scene.hall_checks.hall_refusal`; GuideSimError naming the seed
    after :data:`DRAWS` refusals."""
    params = params if params is not None else HallParams()
    rng = np.random.default_rng([seed, SALT])
    refusals = []
    for n in range(1, DRAWS + 1):
        text, why = _draw(rng, seed, params)
        if text:
            try:
                scene = scene_from_bytes(text.encode(), f"generated:{seed}")
            except SceneError as e:
                why = f"{e.key}: {e.problem}"
            else:
                why = hall_refusal(scene) or ""
                if not why:
                    return GeneratedHall(seed, text, scene, n, tuple(refusals))
        refusals.append(f"generated:{seed}: draw {n}: {why}")
    raise GuideSimError(f"generated:{seed}: no valid hall in {DRAWS} draws with these halls.* "
                        f"knobs (last refusal: {refusals[-1].split(': ', 2)[-1]})")


"""Random halls for robustness checks: thin partitions beside narrow passages, long walls at
the arm's height, boards on the hall's walls, seeded.

The shipped scenes were designed here and every fix was measured on them; halls nobody
designed find what those miss (robot-obstacle contacts of a pointing arm or a turning base
beside a partition). :func:`generate_hall` writes the TOML text of a scene file
(docs/scene-format.md), so a generated hall passes the same loader and placement checks as any
file; :func:`generated_scene` loads it. The same seed gives the same text. These halls have
no avoid areas and test contacts, not guides; the guiding halls of ``generated:SEED`` are
guide_sim.scene.halls.
"""

from __future__ import annotations

import math

import numpy as np

from guide_sim.common.errors import GuideSimError
from guide_sim.scene.loader import scene_from_bytes
from guide_sim.scene.model import Scene

HALL_SIZES = ((16.0, 12.0), (14.0, 10.0), (18.0, 12.0), (16.0, 14.0))
"""Hall extents [m] drawn from (multiples of the 0.2 m grid cell)."""
PARTITION_THICKNESS = (0.1, 0.4)
"""Range of a thin partition's thickness [m] (the hidden halls' partitions were 0.4 m)."""
PARTITION_LENGTH = (2.0, 3.6)
"""Range of a partition's length [m]."""
PASSAGE = (1.4, 2.4)
"""Range of the free width [m] between the two partitions of a passage."""
PARTITION_HEIGHTS = (1.0, 1.2, 1.5, 2.0)
"""Partition heights [m]: at and above the pointing arm's height (shoulder ~1.2 m)."""
LONG_WALL_LENGTH = (5.0, 8.0)
"""Range of a long wall's length [m]."""
LONG_WALL_HEIGHTS = (1.0, 1.2, 1.35, 1.5)
"""Long walls' heights [m]: at the arm's height, low enough to point over."""
VIEW_DEPTH = 1.05
"""Distance [m] of a board's view point from its wall (as in the shipped scenes)."""
ATTEMPTS = 200
"""Draws per seed before giving up (each refused by the loader is drawn again)."""


def _round(v: float, step: float = 0.05) -> float:
    return round(round(v / step) * step, 4)


def _box(center: tuple[float, float], size: tuple[float, float], height: float,
         yaw: float = 0.0) -> str:
    return ("[[obstacles]]\nshape = \"box\"\n"
            f"center = [{_round(center[0])}, {_round(center[1])}]\n"
            f"size = [{_round(size[0])}, {_round(size[1])}]\n"
            f"height = {height}\n" + (f"yaw = {yaw}\n" if yaw else "") + "\n")


def _passage(rng: np.random.Generator, w: float, h: float) -> list[str]:
    """Two thin parallel partitions with a narrow passage between them, somewhere inside."""
    t = rng.uniform(*PARTITION_THICKNESS)
    length = rng.uniform(*PARTITION_LENGTH)
    gap = rng.uniform(*PASSAGE)
    height = float(rng.choice(PARTITION_HEIGHTS))
    vertical = bool(rng.integers(2))
    span = gap + t  # centre to centre
    if vertical:  # partitions along y, the passage runs along y between them
        cx = rng.uniform(2.0 + span / 2, w - 2.0 - span / 2)
        cy = rng.uniform(1.5 + length / 2, h - 1.5 - length / 2)
        return [_box((cx - span / 2, cy), (t, length), height),
                _box((cx + span / 2, cy), (t, length), height)]
    cx = rng.uniform(1.5 + length / 2, w - 1.5 - length / 2)
    cy = rng.uniform(2.0 + span / 2, h - 2.0 - span / 2)
    return [_box((cx, cy - span / 2), (length, t), height),
            _box((cx, cy + span / 2), (length, t), height)]


def _barrier(rng: np.random.Generator, w: float, h: float) -> tuple[list[str], bool, float]:
    """A row of thin partitions across the hall with narrow passages between them (and the
    walls): every route from one side to the other passes beside a partition. Returns the
    boxes, whether the row is vertical (x = const) and its coordinate [m]."""
    t = rng.uniform(*PARTITION_THICKNESS)
    height = float(rng.choice(PARTITION_HEIGHTS))
    vertical = bool(rng.integers(2))
    across, along = (w, h) if vertical else (h, w)
    c = rng.uniform(0.35 * across, 0.65 * across)
    boxes, pos = [], rng.uniform(*PASSAGE)  # a passage at the wall first
    while True:
        length = rng.uniform(*PARTITION_LENGTH)
        if pos + length > along - PASSAGE[0]:
            break
        mid = pos + length / 2
        boxes.append(_box((c, mid), (t, length), height) if vertical
                     else _box((mid, c), (length, t), height))
        pos += length + rng.uniform(*PASSAGE)
    return boxes, vertical, c


def _partition_by_wall(rng: np.random.Generator, w: float, h: float) -> str:
    """A thin partition standing out of a hall wall, leaving a passage at its free end."""
    t = rng.uniform(*PARTITION_THICKNESS)
    length = rng.uniform(*PARTITION_LENGTH)
    height = float(rng.choice(PARTITION_HEIGHTS))
    side = int(rng.integers(4))
    if side in (0, 1):  # from the south (0) or north (1) wall
        x = rng.uniform(3.0, w - 3.0)
        y = length / 2 if side == 0 else h - length / 2
        return _box((x, y), (t, length), height)
    y = rng.uniform(3.0, h - 3.0)
    x = length / 2 if side == 2 else w - length / 2
    return _box((x, y), (length, t), height)


def _long_wall(rng: np.random.Generator, w: float, h: float) -> str:
    """A long, thin wall at the arm's height, parallel to a hall wall at a passage's width."""
    length = min(rng.uniform(*LONG_WALL_LENGTH), 0.6 * min(w, h) + 2.0)
    t = rng.uniform(0.1, 0.3)
    height = float(rng.choice(LONG_WALL_HEIGHTS))
    off = rng.uniform(*PASSAGE) + 0.5 * t + 0.6  # beyond the boards' view points too
    if rng.integers(2):
        x = rng.uniform(length / 2 + 1.0, w - length / 2 - 1.0)
        y = off if rng.integers(2) else h - off
        return _box((x, y), (length, t), height)
    y = rng.uniform(min(length / 2 + 1.0, h / 2), max(h - length / 2 - 1.0, h / 2))
    x = off if rng.integers(2) else w - off
    return _box((x, y), (t, length), height)


def _boards(rng: np.random.Generator, w: float, h: float) -> list[tuple[str, tuple, tuple]]:
    """Four boards, one per wall, at random places along it: (name, position, view point)."""
    out = []
    for name, side in zip("ABCD", rng.permutation(4), strict=True):
        if side in (0, 1):
            x = _round(rng.uniform(1.5, w - 1.5), 0.1)
            y, vy = (0.15, VIEW_DEPTH + 0.15) if side == 0 else (h - 0.15, h - 0.15 - VIEW_DEPTH)
            out.append((name, (x, y), (x, _round(vy, 0.05))))
        else:
            y = _round(rng.uniform(1.5, h - 1.5), 0.1)
            x, vx = (0.15, VIEW_DEPTH + 0.15) if side == 2 else (w - 0.15, w - 0.15 - VIEW_DEPTH)
            out.append((name, (x, y), (_round(vx, 0.05), y)))
    return out


def _draw(rng: np.random.Generator, seed: int) -> str:
    w, h = HALL_SIZES[int(rng.integers(len(HALL_SIZES)))]
    barrier, vertical, c = _barrier(rng, w, h)
    parts = [f'name = "hall{seed}"\n',
             'description = "generated: thin partitions beside narrow passages, long walls '
             'at the arm\'s height"\n\n', f"[hall]\nsize = [{w}, {h}]\n\n"]
    parts += barrier
    if rng.integers(2):
        parts += _passage(rng, w, h)
    for _ in range(int(rng.integers(0, 2))):
        parts.append(_partition_by_wall(rng, w, h))
    parts.append(_long_wall(rng, w, h))
    boards = _boards(rng, w, h)
    for name, (x, y), (vx, vy) in boards:
        parts.append(f'[[boards]]\nname = "{name}"\nposition = [{x}, {y}]\n'
                     f"view_point = [{vx}, {vy}]\n\n")
    dest = boards[int(rng.integers(len(boards)))]
    hx, hy = _round(rng.uniform(1.0, w - 1.0), 0.1), _round(rng.uniform(1.0, h - 1.0), 0.1)
    if c < 1.5 or (dest[2][0] if vertical else dest[2][1]) > c:  # start across the barrier
        lo, hi = 1.0, c - 0.8
    else:
        lo, hi = c + 0.8, (w if vertical else h) - 1.0
    if vertical:
        hx = _round(rng.uniform(lo, max(hi, lo + 0.1)), 0.1)
    else:
        hy = _round(rng.uniform(lo, max(hi, lo + 0.1)), 0.1)
    a = rng.uniform(-math.pi, math.pi)
    rx, ry = _round(hx + 1.0 * math.cos(a), 0.05), _round(hy + 1.0 * math.sin(a), 0.05)
    heading = round(math.atan2(dest[2][1] - hy, dest[2][0] - hx), 3)
    parts.append(f'[task]\ndestination = "{dest[0]}"\nhuman_start = [{hx}, {hy}]\n'
                 f"robot_start = [{rx}, {ry}]\nhuman_heading = {heading}\n"
                 f"robot_heading = {heading}\ntime_limit = 90.0\n")
    return "".join(parts)


def generate_hall(seed: int) -> str:
    """The TOML text of a valid random hall for ``seed`` (drawn again until the loader accepts
    it and the destination lies at least 6 m from the visitor's start, across the row of
    partitions)."""
    rng = np.random.default_rng([seed, 2026])
    for _ in range(ATTEMPTS):
        text = _draw(rng, seed)
        try:
            scene = scene_from_bytes(text.encode(), f"hall{seed}.toml")
        except GuideSimError:
            continue
        if math.dist(scene.task.human_start, scene.destination.view_point) >= 6.0:
            return text
    raise RuntimeError(f"no valid hall for seed {seed} in {ATTEMPTS} draws")


def generated_scene(seed: int) -> Scene:
    """:func:`generate_hall` loaded as a scene (its path ``hallSEED.toml``, not written)."""
    return scene_from_bytes(generate_hall(seed).encode(), f"hall{seed}.toml")

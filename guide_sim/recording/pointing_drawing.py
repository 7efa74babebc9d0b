"""A gesture's pointing in a recording: ``world/pointing/ray`` (the executed ray, from the
fingertip to where it lands), ``.../aim`` (the point it is meant for) and ``.../perceived``
(where the visitor reads it to land), one row per control period of a gesture, all cleared
when the gesture ends.

While the trial runs a row is only its time, the ray, the aim and the visitor's reader:
where the ray lands and where the visitor reads it to land are worked out, for all rows at
once (:func:`ray_hits`), and the rows converted, when they are sent
(:meth:`PointingRows.send`): the same values at the same times, every gesture's rows in
one chunk per entity and their clears in one, ordered as sending each gesture's rows at its
clear would have (gesture by gesture where that is the only way to keep that order).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numba
import numpy as np
import rerun as rr

from guide_sim.common import palette
from guide_sim.perception.pointing import Ray
from guide_sim.recording.columns import unit_columns
from guide_sim.recording.entities import sim_time_column
from guide_sim.scene import Scene

POINTING = "world/pointing"
RAY_RADIUS = 0.01
AIM_RADIUS = 0.06
PERCEIVED_RADIUS = 0.08

Reader = Callable[[Ray], Ray]
"""The ray as an observer reads it (drawing nothing: the same answer whenever asked); where
it lands in the recording's scene is where the observer reads the ray to land."""

_Row = tuple[float, ...]
"""(time, origin x y z, direction x y z, aim x y z or nan): one control period, as floats."""
_NO_AIM = (math.nan,) * 3


class PointingRows:
    """The pointing rows of one recording, buffered as gestures (each its rows, their
    readers and the time it ended, None while under way)."""

    def __init__(self, scene: Scene) -> None:
        self._scene = scene
        self._gestures: list[tuple[list[_Row], list[Reader | None], float | None]] = []
        self._rows: list[_Row] = []
        self._readers: list[Reader | None] = []

    def add(self, sim_time: float, ray: Ray, aim: np.ndarray | None,
            reader: Reader | None) -> None:
        """One control period of a gesture: its ``ray``, the point ``aim`` (3,) [m] it is
        meant for, and who reads it (``reader``); each may be None but the ray."""
        self._rows.append((float(sim_time), *np.asarray(ray.origin, float).tolist(),
                           *np.asarray(ray.direction, float).tolist(),
                           *(_NO_AIM if aim is None else np.asarray(aim, float).tolist())))
        self._readers.append(reader)

    def end(self, sim_time: float) -> None:
        """The gesture ended at ``sim_time`` [s]: its rows are cleared from then on."""
        self._gestures.append((self._rows, self._readers, float(sim_time)))
        self._rows, self._readers = [], []

    def send(self, rec: rr.RecordingStream) -> None:
        """Send the buffered rows: every gesture's rows in one chunk per entity, then their
        clears in one (four sends, not three or four per gesture), where that orders rows
        and clears in the stream as sending each gesture's rows and then its clear would:
        rows and clears of different times are ordered by time whatever the stream's order,
        so only a clear at the very time of a later gesture's row could tell the two apart
        (it would come after the row instead of before); then gesture by gesture."""
        gestures, self._gestures = self._gestures, []
        if self._rows:
            gestures.append((self._rows, self._readers, None))
            self._rows, self._readers = [], []
        if len(gestures) > 1 and _clears_apart(gestures):
            gestures = [([r for rows, _, _ in gestures for r in rows],
                         [x for _, readers, _ in gestures for x in readers],
                         [end for _, _, end in gestures if end is not None])]
        else:
            gestures = [(rows, readers, [] if end is None else [end])
                        for rows, readers, end in gestures]
        for rows, readers, ends in gestures:
            if rows:
                self._send_rows(rec, np.array(rows, float), readers)
            if ends:  # as rr.log(Clear) at each end, sent the same way as the rows
                rec.send_columns(POINTING, indexes=[sim_time_column(ends)],
                                 columns=rr.Clear.columns(is_recursive=[True] * len(ends)))

    def _send_rows(self, rec: rr.RecordingStream, rows: np.ndarray,
                   readers: list[Reader | None]) -> None:
        n = len(rows)
        times, origins, directions, aims = rows[:, 0], rows[:, 1:4], rows[:, 4:7], rows[:, 7:10]
        lands = ray_hits(origins, directions, self._scene)
        rec.send_columns(f"{POINTING}/ray", indexes=[sim_time_column(times)],
                         columns=unit_columns(rr.Arrows3D,
                             origins=origins, vectors=lands - origins,
                             radii=np.full(n, RAY_RADIUS),
                             colors=np.tile(palette.rgba8(palette.POINTING_RAY), (n, 1))))
        aimed = ~np.isnan(aims[:, 0])
        if aimed.any():
            m = int(aimed.sum())
            rec.send_columns(f"{POINTING}/aim", indexes=[sim_time_column(times[aimed])],
                             columns=unit_columns(rr.Points3D,
                                 positions=aims[aimed], radii=np.full(m, AIM_RADIUS),
                                 colors=np.tile(palette.rgba8(palette.POINTING_AIM), (m, 1))))
        read = [i for i, r in enumerate(readers) if r is not None]
        if read:
            k = len(read)
            rays = [readers[i](Ray(origins[i], directions[i])) for i in read]  # type: ignore[misc]
            seen = ray_hits(np.array([np.asarray(r.origin, float) for r in rays]),
                            np.array([np.asarray(r.direction, float) for r in rays]),
                            self._scene)
            rec.send_columns(
                f"{POINTING}/perceived", indexes=[sim_time_column(times[read])],
                columns=unit_columns(rr.Points3D,
                    positions=seen, radii=np.full(k, PERCEIVED_RADIUS),
                    colors=np.tile(palette.rgba8(palette.PERCEIVED_TARGET), (k, 1)),
                    labels=["perceived"] * k))


def _clears_apart(gestures: list[tuple[list[_Row], list[Reader | None], float | None]]
                  ) -> bool:
    """Whether no gesture's clear falls at the time of a later gesture's row."""
    later: set[float] = set()
    for rows, _, end in reversed(gestures):
        if end is not None and end in later:
            return False
        later.update(r[0] for r in rows)
    return True


def ray_hits(origins: np.ndarray, directions: np.ndarray, scene: Scene) -> np.ndarray:
    """Where each ray lands, (n, 3) [m]: guide_sim.perception.pointing.ray_hit's point, for
    n rays at once (origins, unit directions (n, 3)).

    The same operations in the same order, row by row (one compiled loop, numba without
    fastmath: nothing fused or reordered); its 3-vector dot products (numpy's BLAS ``ddot``)
    are written as products summed left to right, which is what ``ddot`` computes on this
    project's machines (a BLAS that fuses them would differ in the last bit of a float64, not
    in the float32 a recording holds; tests/test_recording_buffers.py compares).
    """
    o = np.ascontiguousarray(origins, float).reshape(-1, 3)
    d = np.ascontiguousarray(directions, float).reshape(-1, 3)
    w, h = scene.hall_size
    return _ray_hits(o, d, float(w), float(h), _board_table(scene))


def _board_table(scene: Scene) -> np.ndarray:
    """Per board (in the scene's order): its panel's normal (x, y), centre (x, y, z), the
    panel's horizontal axis (x, y), half width and half height: what ``_board_hit`` uses."""
    hall = scene.hall
    rows = []
    for b in scene.boards:
        yaw = b.facing_yaw
        centre = np.asarray(b.panel_center(hall), float)
        rows.append([math.cos(yaw), math.sin(yaw), *centre.tolist(), -math.sin(yaw),
                     math.cos(yaw), hall.board_width / 2, hall.board_height / 2])
    return np.array(rows, float).reshape(-1, 9)


@numba.njit(numba.float64(numba.float64, numba.float64), cache=True, inline="always")
def _minimum(a: float, b: float) -> float:
    """np.minimum of two floats (nan if either is)."""
    if a != a or b != b:
        return math.nan
    return b if b < a else a


@numba.njit(numba.float64(numba.float64, numba.float64), cache=True, inline="always")
def _maximum(a: float, b: float) -> float:
    """np.maximum of two floats (nan if either is)."""
    if a != a or b != b:
        return math.nan
    return b if b > a else a


@numba.njit(numba.float64[:, ::1](numba.float64[:, ::1], numba.float64[:, ::1],
                                  numba.float64, numba.float64, numba.float64[:, ::1]),
            cache=True, error_model="numpy")
def _ray_hits(o: np.ndarray, d: np.ndarray, w: float, h: float,
              boards: np.ndarray) -> np.ndarray:
    """:func:`ray_hits` of rays (o, d) in a hall ``w`` x ``h`` [m] with ``boards``
    (:func:`_board_table`)."""
    n = o.shape[0]
    out = np.empty((n, 3))
    inf = math.inf
    for i in range(n):
        o0, o1, o2 = o[i, 0], o[i, 1], o[i, 2]
        d0, d1, d2 = d[i, 0], d[i, 1], d[i, 2]
        t_floor = -o2 / d2 if d2 < -1e-12 else inf
        t_wall = inf
        for axis in range(2):
            da, oa = (d0, o0) if axis == 0 else (d1, o1)
            extent = w if axis == 0 else h
            if da > 1e-12:
                t_wall = _minimum(t_wall, (extent - oa) / da)
            if da < -1e-12:
                t_wall = _minimum(t_wall, -oa / da)
        t_wall = _maximum(t_wall, 0.0)
        t_board = inf
        for k in range(boards.shape[0]):
            nx, ny, cx, cy, cz = boards[k, 0], boards[k, 1], boards[k, 2], boards[k, 3], \
                boards[k, 4]
            ax, ay, half_w, half_h = boards[k, 5], boards[k, 6], boards[k, 7], boards[k, 8]
            denom = d0 * nx + d1 * ny + d2 * 0.0
            t = ((cx - o0) * nx + (cy - o1) * ny + (cz - o2) * 0.0) / denom
            p0, p1, p2 = o0 + t * d0, o1 + t * d1, o2 + t * d2
            if (abs(denom) >= 1e-9 and t > 0.0
                    and abs((p0 - cx) * ax + (p1 - cy) * ay + (p2 - cz) * 0.0) <= half_w
                    and abs(p2 - cz) <= half_h and t < t_board):
                t_board = t
        board = math.isfinite(t_board) and t_board <= _minimum(t_floor, t_wall)
        floor = not board and t_floor <= t_wall
        t = t_board if board else (t_floor if floor else t_wall)
        out[i, 0], out[i, 1], out[i, 2] = o0 + t * d0, o1 + t * d1, o2 + t * d2
        if floor:
            out[i, 2] = 0.0
        elif not board and math.isinf(t_wall):  # straight up inside the hall: where it stands
            out[i, 0], out[i, 1], out[i, 2] = o0, o1, 0.0
    return out

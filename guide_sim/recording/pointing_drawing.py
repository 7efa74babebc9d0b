"""A gesture's pointing in a recording: ``world/pointing/ray`` (the executed ray, from the
fingertip to where it lands), ``.../aim`` (the point it is meant for) and ``.../perceived``
(where the visitor reads it to land), one row per control period of a gesture, all cleared
when the gesture ends.

While the trial runs a row is only its time, the ray, the aim and the visitor's reader:
where the ray lands and where the visitor reads it to land are worked out, for all rows at
once (:func:`ray_hits`), and the rows converted, when they are sent
(:meth:`PointingRows.send`): the same values at the same times, each gesture's rows sent
before its clear, as sending them at the clear would have.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import rerun as rr

from guide_sim.common import palette
from guide_sim.perception.pointing import Ray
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
        """Send the buffered rows, gesture by gesture, each followed by its clear."""
        gestures, self._gestures = self._gestures, []
        if self._rows:
            gestures.append((self._rows, self._readers, None))
            self._rows, self._readers = [], []
        for rows, readers, end in gestures:
            if rows:
                self._send_rows(rec, np.array(rows, float), readers)
            if end is not None:  # as rr.log(Clear) at ``end``, sent the same way as the rows
                rec.send_columns(POINTING, indexes=[sim_time_column([end])],
                                 columns=rr.Clear.columns(is_recursive=[True]))

    def _send_rows(self, rec: rr.RecordingStream, rows: np.ndarray,
                   readers: list[Reader | None]) -> None:
        n = len(rows)
        times, origins, directions, aims = rows[:, 0], rows[:, 1:4], rows[:, 4:7], rows[:, 7:10]
        lands = ray_hits(origins, directions, self._scene)
        rec.send_columns(f"{POINTING}/ray", indexes=[sim_time_column(times)],
                         columns=rr.Arrows3D.columns(
                             origins=origins, vectors=lands - origins,
                             radii=np.full(n, RAY_RADIUS),
                             colors=np.tile(palette.rgba8(palette.POINTING_RAY), (n, 1))))
        aimed = ~np.isnan(aims[:, 0])
        if aimed.any():
            m = int(aimed.sum())
            rec.send_columns(f"{POINTING}/aim", indexes=[sim_time_column(times[aimed])],
                             columns=rr.Points3D.columns(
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
                columns=rr.Points3D.columns(
                    positions=seen, radii=np.full(k, PERCEIVED_RADIUS),
                    colors=np.tile(palette.rgba8(palette.PERCEIVED_TARGET), (k, 1)),
                    labels=["perceived"] * k))


def ray_hits(origins: np.ndarray, directions: np.ndarray, scene: Scene) -> np.ndarray:
    """Where each ray lands, (n, 3) [m]: guide_sim.perception.pointing.ray_hit's point, for
    n rays at once (origins, unit directions (n, 3)).

    The same operations in the same order, row by row; its 3-vector dot products (numpy's
    BLAS ``ddot``) are written as products summed left to right, which is what ``ddot``
    computes on this project's machines (a BLAS that fuses them would differ in the last bit
    of a float64, not in the float32 a recording holds; tests/test_recording.py compares).
    """
    o, d = np.asarray(origins, float), np.asarray(directions, float)
    n = len(o)
    with np.errstate(all="ignore"):
        t_floor = np.where(d[:, 2] < -1e-12, -o[:, 2] / d[:, 2], math.inf)
        t_wall = np.full(n, math.inf)
        for axis, extent in enumerate(scene.hall_size):
            da, oa = d[:, axis], o[:, axis]
            t_wall = np.where(da > 1e-12, np.minimum(t_wall, (extent - oa) / da), t_wall)
            t_wall = np.where(da < -1e-12, np.minimum(t_wall, -oa / da), t_wall)
        t_wall = np.maximum(t_wall, 0.0)
        t_board = _board_distances(o, d, scene)
        board = np.isfinite(t_board) & (t_board <= np.minimum(t_floor, t_wall))
        floor = ~board & (t_floor <= t_wall)
        t = np.where(board, t_board, np.where(floor, t_floor, t_wall))
        xyz = o + t[:, None] * d
    xyz[floor, 2] = 0.0
    up = ~board & ~floor & np.isinf(t_wall)  # straight up inside the hall: where it stands
    xyz[up] = np.column_stack([o[up, :2], np.zeros(int(up.sum()))])
    return xyz


def _board_distances(o: np.ndarray, d: np.ndarray, scene: Scene) -> np.ndarray:
    """Distance along each ray to the nearest board panel it crosses (inf: none), as
    guide_sim.perception.pointing's ``_board_hit`` for each row."""
    hall = scene.hall
    best = np.full(len(o), math.inf)
    for b in scene.boards:
        yaw = b.facing_yaw
        nx, ny, nz = math.cos(yaw), math.sin(yaw), 0.0
        denom = d[:, 0] * nx + d[:, 1] * ny + d[:, 2] * nz
        centre = np.asarray(b.panel_center(hall), float)
        c = centre - o
        t = (c[:, 0] * nx + c[:, 1] * ny + c[:, 2] * nz) / denom
        p = o + t[:, None] * d
        q = p - centre
        ax, ay, az = -math.sin(yaw), math.cos(yaw), 0.0
        crossed = ((np.abs(denom) >= 1e-9) & (t > 0.0)
                   & (np.abs(q[:, 0] * ax + q[:, 1] * ay + q[:, 2] * az) <= hall.board_width / 2)
                   & (np.abs(p[:, 2] - centre[2]) <= hall.board_height / 2) & (t < best))
        best = np.where(crossed, t, best)
    return best

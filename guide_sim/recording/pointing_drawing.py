"""A gesture's pointing in a recording: ``world/pointing/ray`` (the executed ray, from the
fingertip to where it lands), ``.../aim`` (the point it is meant for) and ``.../perceived``
(where the visitor reads it to land), one row per control period of a gesture, all cleared
when the gesture ends.

While the trial runs a row is only its time, the ray and the aim, copied: where the ray
lands (guide_sim.perception.pointing.ray_hit, ~40 us) and where the visitor reads it to land
are worked out, and the rows converted, when they are sent (:meth:`PointingRows.send`): the
same values at the same times, each gesture's rows sent before its clear, as sending them
at the clear would have.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import rerun as rr

from guide_sim.common import palette
from guide_sim.perception.pointing import Hit, Ray, ray_hit
from guide_sim.recording.entities import SIM_TIME, sim_time_column
from guide_sim.scene import Scene

POINTING = "world/pointing"
RAY_RADIUS = 0.01
AIM_RADIUS = 0.06
PERCEIVED_RADIUS = 0.08

Reader = Callable[[Ray], Hit]
"""Where an observer reads a ray to land (drawing nothing: the same answer whenever asked)."""

_Row = tuple[float, np.ndarray, np.ndarray, "np.ndarray | None", "Reader | None"]


class PointingRows:
    """The pointing rows of one recording, buffered as gestures (each a list of rows and
    the time it ended, None while under way)."""

    def __init__(self, scene: Scene) -> None:
        self._scene = scene
        self._gestures: list[tuple[list[_Row], float | None]] = []
        self._rows: list[_Row] = []

    def add(self, sim_time: float, ray: Ray, aim: np.ndarray | None,
            reader: Reader | None) -> None:
        """One control period of a gesture: its ``ray``, the point ``aim`` (3,) [m] it is
        meant for, and who reads it (``reader``); each may be None but the ray."""
        self._rows.append((float(sim_time), np.array(ray.origin, float),
                           np.array(ray.direction, float),
                           None if aim is None else np.array(aim, float), reader))

    def end(self, sim_time: float) -> None:
        """The gesture ended at ``sim_time`` [s]: its rows are cleared from then on."""
        self._gestures.append((self._rows, float(sim_time)))
        self._rows = []

    def send(self, rec: rr.RecordingStream) -> None:
        """Send the buffered rows, gesture by gesture, each followed by its clear."""
        gestures, self._gestures = self._gestures, []
        if self._rows:
            gestures.append((self._rows, None))
            self._rows = []
        for rows, end in gestures:
            if rows:
                self._send_rows(rec, rows)
            if end is not None:
                rec.set_time(SIM_TIME, duration=end)
                rec.log(POINTING, rr.Clear(recursive=True))

    def _send_rows(self, rec: rr.RecordingStream, rows: list[_Row]) -> None:
        n = len(rows)
        times = [r[0] for r in rows]
        origins = np.array([r[1] for r in rows])
        lands = np.array([ray_hit(Ray(r[1], r[2]), self._scene).xyz for r in rows])
        rec.send_columns(f"{POINTING}/ray", indexes=[sim_time_column(times)],
                         columns=rr.Arrows3D.columns(
                             origins=origins, vectors=lands - origins,
                             radii=np.full(n, RAY_RADIUS),
                             colors=np.tile(palette.rgba8(palette.POINTING_RAY), (n, 1))))
        aimed = [r for r in rows if r[3] is not None]
        if aimed:
            m = len(aimed)
            rec.send_columns(f"{POINTING}/aim", indexes=[sim_time_column([r[0] for r in aimed])],
                             columns=rr.Points3D.columns(
                                 positions=np.array([r[3] for r in aimed]),
                                 radii=np.full(m, AIM_RADIUS),
                                 colors=np.tile(palette.rgba8(palette.POINTING_AIM), (m, 1))))
        read = [(r[0], r[4](Ray(r[1], r[2])).xyz) for r in rows if r[4] is not None]
        if read:
            k = len(read)
            rec.send_columns(
                f"{POINTING}/perceived", indexes=[sim_time_column([t for t, _ in read])],
                columns=rr.Points3D.columns(
                    positions=np.array([p for _, p in read]), radii=np.full(k, PERCEIVED_RADIUS),
                    colors=np.tile(palette.rgba8(palette.PERCEIVED_TARGET), (k, 1)),
                    labels=["perceived"] * k))

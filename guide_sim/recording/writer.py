"""Headless rerun recordings (.rrd) of guided trials.

A :class:`Recorder` owns its own ``rr.RecordingStream`` (never the global one) that encodes
into memory (~70 kB per simulated second) as the trial runs, on rerun's own encoder thread
(guide_sim.recording.encoder: a file sink writing into an anonymous in-memory file, so that
the close waits only for what was sent last); ``close()`` finalizes the stream and writes
the file whole (guide_sim.common.files: a hidden temporary name, then a rename), so an
interrupted or failed run never leaves a partial ``.rrd`` at the path the user asked for,
nor a temporary file: a full disk or an I/O error is one GuideSimError naming the path.
(rerun's file sink never writes to the user's disk: a write failure there stops its writer
thread.) Nothing is spawned and nothing goes over the network.

Layout of a recording (a tree of entity paths, one ``sim_time`` timeline in seconds):

- ``world``: ``ViewCoordinates.RIGHT_HAND_Z_UP``; ``world/hall/{floor,walls,obstacles/<i>}``,
  ``world/boards/<name>`` (panel at the world's board height, with the name as label,
  ``.../view_point``), ``world/avoid/<i>`` (translucent floor polygon + labelled outline): all
  static (guide_sim.recording.static_scene). The MuJoCo bodies of these (walls, obstacles,
  boards) are not drawn a second time.
- ``world/robot/<body>``, ``world/visitor/<body>``: a body of a model attached with a prefix
  ("robot/left_forearm", see guide_sim.sim.names) sits under one entity per prefix, the prefix
  turned into a path level; one ``Transform3D`` (the body's world pose) per ``log_state`` call;
  its geoms are static children ``.../<body>/<geom>`` in the body frame. Bodies without a
  prefix go to ``world/bodies/<body>`` (guide_sim.recording.entities, .bodies).
- ``world/visitor_trail``; ``planner/plan/{robot,visitor}``, ``planner/target_path`` and
  ``planner/fan`` (the modality-impact fan of the decided behavior) per decision
  (guide_sim.recording.planner_drawing).
- ``log/speech`` (``TextLog``), ``world/speech`` (the sentence at the robot's speaker),
  ``metrics/<name>`` (``Scalars``); ``log/safety`` (``TextLog``, a warning): each protective
  stop's onset (guide_sim.sim.plants.separation).
- ``world/pointing/{ray,aim,perceived}``: every control period of a gesture, the executed
  pointing ray (fingertip to where it lands), the point it is meant for and where the visitor
  reads it to land; cleared when the gesture ends (``metrics/pointing_error_deg`` beside).

Everything logged while the trial runs is buffered and sent as columns
(guide_sim.recording.columns, whose docstring says how to add a quantity; the pointing rows,
guide_sim.recording.pointing_drawing); what is worked out per decision can wait for the send
too (:meth:`Recorder.later`). The static scene and the bodies' geoms are static chunks built
once per scene and model in a process and sent whole (guide_sim.recording.static_chunks).

The default blueprint (guide_sim.recording.blueprint) shows the hall in 3D, the same entities
seen straight from above, the metrics over time and the speech log.

rerun-sdk's API moves between minor releases; this module is written against 0.41.
"""

from __future__ import annotations

import os
import weakref
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from types import TracebackType
from typing import Any

import mujoco
import numpy as np
import rerun as rr

from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import atomic_write_bytes, check_output, temp_path
from guide_sim.perception.pointing import Ray
from guide_sim.recording import planner_drawing
from guide_sim.recording.blueprint import default_blueprint
from guide_sim.recording.bodies import BodyPoses
from guide_sim.recording.columns import ColumnRows
from guide_sim.recording.encoder import MemorySink
from guide_sim.recording.entities import SIM_TIME
from guide_sim.recording.pointing_drawing import PointingRows, Reader
from guide_sim.recording.static_chunks import send_blueprint
from guide_sim.recording.static_scene import scene_body_names, static_scene_chunks
from guide_sim.scene import Scene


def _check_creatable(path: Path) -> None:
    """Raise GuideSimError unless a file can be created beside ``path`` (probed with a hidden
    temporary name, removed at once), so a recording that cannot be written fails first."""
    check_output(str(path), "--record")
    probe = temp_path(path)
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    except OSError as e:
        raise GuideSimError(f"{path}: --record: cannot write: {e.strerror}") from None
    os.close(fd)
    probe.unlink()


def _discard_stream(rec: rr.RecordingStream, holder: dict[str, Any]) -> None:
    """Close the stream and drop what it holds (the finalizer of an unclosed Recorder)."""
    rec.disconnect()
    sink = holder.pop("sink", None)
    if sink is not None:
        sink.close()


class Recorder:
    """Write one trial to ``path`` (.rrd): static hall, body poses, plans, speech, metrics.

    Usable as a context manager; on an exception inside the block the recording is discarded.
    """

    def __init__(self, path: str | os.PathLike, model: mujoco.MjModel, scene: Scene, *,
                 application_id: str = "guide-sim") -> None:
        self.path = Path(path)
        rec = rr.RecordingStream(application_id, default_enabled=True)
        if not rr.is_enabled(recording=rec):
            raise GuideSimError(f"{self.path}: --record: rerun logging is disabled "
                                "(RERUN=off in the environment)")
        _check_creatable(self.path)
        self._rec = rec
        self._closed = False
        holder: dict[str, Any] = {}
        self._finalizer = weakref.finalize(self, _discard_stream, rec, holder)
        try:
            rec.set_log_tick_enabled(False)  # sim_time is the only timeline:
            rec.set_log_time_enabled(False)  # wall-clock stamps would make files differ
            self._sink = holder["sink"] = MemorySink(rec, f"{self.path}: --record")
            # As rec.save(path, default_blueprint=...) does: the default layout, not forced.
            send_blueprint(rec, ("blueprint", scene), lambda: default_blueprint(scene))
            rec.send_recording_name(f"{scene.name}")
            rec.send_chunks(static_scene_chunks(scene))
            self._bodies = BodyPoses(rec, model, skip=scene_body_names(scene))
            self.rows = ColumnRows(rec)
            self._pointing = PointingRows(scene)
            """Rows sent as columns: what a trial logs while it runs (see its module for
            how to add a quantity)."""
            self._metric_entities: dict[str, str] = {}
            self._later: list[Callable[[], None]] = []
        except BaseException:
            self._finalizer()
            raise

    # -- per tick ----------------------------------------------------------------------------

    def _check_open(self) -> None:
        if self._closed:
            raise RuntimeError(f"{self.path}: recorder is closed")

    def log_state(self, sim_time: float, data: mujoco.MjData) -> None:
        """Buffer the pose of every moving body at ``sim_time`` [s] (one row per body).

        Cost: two gathers into preallocated arrays; a column chunk per body is sent with the
        other buffered rows every STATE_FLUSH_TICKS calls (guide_sim.recording.bodies) and at
        close.
        """
        self._check_open()
        if self._bodies.add(sim_time, data):
            self._flush_states()

    def _flush_states(self) -> None:
        # The body poses first (most of the bytes): rerun's encoder thread encodes them
        # while the rest is worked out and converted here.
        self._bodies.flush()
        self._draw_later()
        self.rows.flush()
        self._pointing.send(self._rec)

    def _draw_later(self) -> None:
        later, self._later = self._later, []
        for draw in later:
            draw()

    def _at(self, sim_time: float) -> None:
        self._check_open()
        self._rec.set_time(SIM_TIME, duration=float(sim_time))

    def log_trail(self, sim_time: float, visitor_xy: np.ndarray) -> None:
        """The visitor's trail so far, (n, 2) [m], as one line strip. The whole trail is
        logged each call, so call it at the planning rate, not the physics rate."""
        self._check_open()
        planner_drawing.log_trail(self.rows, sim_time, visitor_xy)

    def log_plan(self, sim_time: float, *, robot_xy: np.ndarray, visitor_xy: np.ndarray,
                 behaviors: Sequence[str]) -> None:
        """One decision's planned robot positions and predicted visitor positions, (k, 2)
        [m] each, with the behavior of each step: colored by behavior, fading with depth."""
        robot_xy = np.asarray(robot_xy, dtype=float).reshape(-1, 2)
        visitor_xy = np.asarray(visitor_xy, dtype=float).reshape(-1, 2)
        k = len(behaviors)
        if len(robot_xy) != k or len(visitor_xy) != k:
            raise ValueError(f"plan of {k} behaviors with {len(robot_xy)} robot and "
                             f"{len(visitor_xy)} visitor positions")
        self._check_open()
        planner_drawing.log_plan(self.rows, sim_time, robot_xy, visitor_xy, behaviors)

    def log_fan(self, sim_time: float, *, visitor_xy: np.ndarray, robot_xy: np.ndarray,
                theta_m: float, behavior: str | None) -> None:
        """The modality-impact fan S_f of the decided behavior (planner_drawing.fan_polygon)
        on the floor, filled translucent in the behavior's colour; cleared when no behavior
        acts."""
        self._check_open()
        planner_drawing.log_fan(self.rows, sim_time, visitor_xy, robot_xy, theta_m, behavior)

    def log_target_path(self, sim_time: float, path_xy: np.ndarray) -> None:
        """The target human path (n, 2) [m] that the plan cost compares against."""
        self._check_open()
        planner_drawing.log_target_path(self.rows, sim_time, path_xy)

    def log_utterance(self, sim_time: float, text: str,
                      speaker_xyz: np.ndarray | None = None) -> None:
        """What the robot says, as a text log entry and, given the speaker's position [m], as
        a label at the robot's speaker in the 3D view."""
        self._check_open()
        self.rows.add("log/speech", sim_time, rr.TextLog, text=[text],
                      level=[rr.TextLogLevel.INFO])
        if speaker_xyz is not None:
            self.rows.add("world/speech", sim_time, rr.Points3D,
                          positions=[np.asarray(speaker_xyz, float)], radii=[0.03],
                          labels=[text])

    def log_protective_stop(self, sim_time: float) -> None:
        """A protective stop's onset (guide_sim.sim.plants.separation): a warning entry of the text
        log at ``log/safety``."""
        self._check_open()
        self.rows.add("log/safety", sim_time, rr.TextLog,
                      text=["protective stop: a person inside the protective separation"],
                      level=[rr.TextLogLevel.WARN])

    def log_invalid(self, sim_time: float, reason: str) -> None:
        """Why what was recorded is not a valid result (diverged physics, an unstable servo,
        non-finite kinematics), as an error entry of the text log at ``log/validity``."""
        self._at(sim_time)
        self._rec.log("log/validity", rr.TextLog(f"INVALID: {reason}",
                                                 level=rr.TextLogLevel.ERROR))

    def log_pointing(self, sim_time: float, ray: Ray | None = None,
                     aim: np.ndarray | None = None, reader: Reader | None = None) -> None:
        """A gesture's executed ``ray``, drawn from the fingertip to where it lands in the
        scene, the point ``aim`` (3,) [m] it is meant for and, given the visitor's ``reader``
        (a ray -> where it reads it to land, drawing nothing), that point; one row per
        control period of a gesture, buffered (guide_sim.recording.pointing_drawing). No ray:
        the gesture ended, its rows are cleared."""
        self._check_open()
        if ray is None:
            self._pointing.end(sim_time)
        else:
            self._pointing.add(sim_time, ray, aim, reader)

    def log_scalars(self, sim_time: float, values: Mapping[str, float]) -> None:
        """One sample per named metric at ``metrics/<name>`` (distance, plan_cost, ...),
        buffered and sent as columns (guide_sim.recording.columns)."""
        self._check_open()
        for name, value in values.items():
            self.rows.scalar(self._metric_entity(name), sim_time, float(value))

    def _metric_entity(self, name: str) -> str:
        entity = self._metric_entities.get(name)
        if entity is None:
            entity = self._metric_entities[name] = f"metrics/{rr.escape_entity_path_part(name)}"
        return entity

    def log_scalar_rows(self, name: str, times: np.ndarray, values: np.ndarray) -> None:
        """Many samples of one metric ``metrics/<name>`` at once: ``values`` (n,) at
        ``times`` (n,) [s] (what :meth:`log_scalars` of each would log)."""
        self._check_open()
        self.rows.scalar_rows(self._metric_entity(name), times, values)

    def later(self, draw: Callable[[], None]) -> None:
        """Run ``draw`` (calls of this recorder) when the buffered rows are next sent, in the
        order given: what a trial logs per decision is worked out there, not in the loop
        (``draw`` must hold what it draws: copies of anything that changes meanwhile)."""
        self._check_open()
        self._later.append(draw)

    def log_tick_scalars(self, sim_time: float, values: Mapping[str, float]) -> None:
        """:meth:`log_scalars` for metrics sampled every tick (the same buffered rows: one
        ``rr.log`` per sample would cost as much as the trial's physics)."""
        self.log_scalars(sim_time, values)

    # -- lifetime ----------------------------------------------------------------------------

    def close(self) -> None:
        """Flush, finalize the stream and write it to ``path`` whole. Idempotent.

        Raises GuideSimError (nothing written) if the file cannot be written.
        """
        if self._closed:
            return
        try:
            self._draw_later()  # while still open: they log
        except BaseException:
            self._discard()
            raise
        self._closed = True
        try:
            self._flush_states()
            data = self._sink.finish()  # the stream, with the rrd footer
        except BaseException:
            self._finalizer()
            raise
        self._finalizer.detach()
        atomic_write_bytes(self.path, data)

    def _discard(self) -> None:
        """Stop recording; nothing is written at ``path``."""
        self._closed = True
        self._finalizer()

    def __enter__(self) -> Recorder:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        if exc_type is None:
            self.close()
        else:
            self._discard()

"""A recording encoded as the trial runs (rerun's file sink into memory) reads back as the
same recording encoded whole at its close (a binary stream): entities, rows, components and
values, and a stream cut short is refused rather than written."""

from __future__ import annotations

import resource
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from rerun.chunk import RrdReader

from guide_sim.common.errors import GuideSimError
from guide_sim.recording import encoder
from guide_sim.recording.reader import read_recording
from guide_sim.recording.trial_log import record_trial
from guide_sim.recording.writer import Recorder
from guide_sim.scene import load_scene
from guide_sim.sim.world import build_model

WALL_CLOCK = ("RecordingInfo:start_time",)
"""Components that hold the wall clock (differ between any two recordings)."""
WALL_CLOCK_ENTITIES = ("metrics/plan_latency_ms",)


def _values(path: Path) -> dict[tuple[str, str], list[tuple[Any, Any]]]:
    """Every component of every entity as (time, value) rows, sorted (chunking aside)."""
    out: dict[tuple[str, str], list[tuple[Any, Any]]] = {}
    for chunk in RrdReader(path).stream():
        entity = chunk.entity_path.lstrip("/")
        if entity in WALL_CLOCK_ENTITIES:
            continue
        rb = chunk.to_record_batch()
        names = rb.schema.names
        times = (rb.column("sim_time").cast("int64").to_pylist() if "sim_time" in names
                 else [None] * rb.num_rows)
        for name in names:
            if name in ("sim_time", "rerun.controls.RowId") or name in WALL_CLOCK:
                continue
            out.setdefault((entity, name), []).extend(
                (repr(t), repr(v)) for t, v in zip(times, rb.column(name).to_pylist(),
                                                   strict=True))
    return {k: sorted(v) for k, v in out.items()}


@pytest.mark.skipif(encoder._memory_file() is None, reason="no memfd here")
@pytest.mark.physics
def test_encoded_while_running_reads_back_as_encoded_at_close(tmp_path: Path,
                                                              monkeypatch: pytest.MonkeyPatch
                                                              ) -> None:
    scene = load_scene("scene1")
    running, at_close = tmp_path / "running.rrd", tmp_path / "close.rrd"
    sinks: list[bool] = []
    real = encoder._memory_file

    def counted() -> int | None:
        fd = real()
        sinks.append(fd is not None)
        return fd

    monkeypatch.setattr(encoder, "_memory_file", counted)
    a = record_trial(scene, "mcts", 0, running)
    monkeypatch.setattr(encoder, "_memory_file", lambda: None)
    b = record_trial(scene, "mcts", 0, at_close)
    assert sinks == [True]  # the first through the file sink, the second a binary stream
    assert a.summary.sim_time == b.summary.sim_time
    ra, rb = read_recording(running), read_recording(at_close)
    assert ra.entities == rb.entities
    assert ra.static_entities == rb.static_entities
    assert ra.rows == rb.rows
    assert ra.components == rb.components
    assert ra.views == rb.views and ra.blueprints == rb.blueprints == 1
    # a trial's recording: the hall, both bodies, the planner, the metrics, the pointing
    for entity in ("world/hall/walls", "world/robot/base", "planner/fan", "metrics/distance",
                   "world/pointing/ray", "log/speech"):
        assert any(e == entity or e.startswith(entity + "/") for e in ra.entities), entity
    va, vb = _values(running), _values(at_close)
    assert va.keys() == vb.keys()
    for key in va:
        assert va[key] == vb[key], key


def test_a_limit_on_file_sizes_encodes_at_close(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(resource, "getrlimit", lambda what: (64_000, 64_000))
    assert encoder._memory_file() is None


@pytest.mark.skipif(encoder._memory_file() is None, reason="no memfd here")
def test_a_stream_cut_short_is_refused(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    scene = load_scene("scene1")
    model = build_model(scene)
    path = tmp_path / "cut.rrd"
    real = encoder.os.pread
    monkeypatch.setattr(encoder.os, "pread", lambda fd, n, at: real(fd, n, at)[:-100])
    rec = Recorder(path, model, scene)
    with pytest.raises(GuideSimError, match="cannot write"):
        rec.close()
    assert list(tmp_path.iterdir()) == []


def _ray_chunks(path: Path) -> int:
    return sum(1 for c in RrdReader(path).stream() if c.entity_path == "/world/pointing/ray")


@pytest.mark.parametrize(("second_at", "chunks"), [(3.0, 1), (2.0, 2)],
                         ids=["apart", "clear-at-a-later-row"])
def test_gestures_share_a_chunk_unless_a_clear_meets_a_later_row(
        tmp_path: Path, second_at: float, chunks: int) -> None:
    """The pointing rows of every gesture go in one chunk, unless a gesture's clear falls at
    the very time of a later gesture's row: then gesture by gesture, so that the clear comes
    before that row in the stream, as logged."""
    from guide_sim.perception.pointing import Ray
    from guide_sim.recording.pointing_drawing import _clears_apart

    scene = load_scene("scene1")
    model = build_model(scene)
    ray = Ray(np.array([2.0, 2.0, 1.2]), np.array([0.6, 0.8, 0.0]))
    path = tmp_path / "p.rrd"
    with Recorder(path, model, scene) as rec:
        rec.log_pointing(1.0, ray)
        rec.log_pointing(1.02, ray)
        rec.log_pointing(2.0)  # the first gesture ends
        rec.log_pointing(second_at, ray)
        rec.log_pointing(second_at + 0.02, ray)
    assert _ray_chunks(path) == chunks
    rows = read_recording(path).rows
    assert rows["world/pointing/ray"]["sim_time"] == 4
    assert rows["world/pointing"]["sim_time"] == 1  # the clear
    assert _clears_apart([([(1.0,)], [None], 2.0), ([(3.0,)], [None], None)])
    assert not _clears_apart([([(1.0,)], [None], 2.0), ([(2.0,)], [None], 4.0)])
    assert _clears_apart([([(1.0,)], [None], 2.0), ([(1.5,)], [None], 4.0)])


def _blueprint(path: Path) -> list[tuple[str, str, bool, int]]:
    """The blueprint store: (entity, component, static, rows), view and container ids
    (random for each blueprint built) replaced by U."""
    import re

    uuid = re.compile(r"[0-9a-f]{8}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{4}-[0-9a-f]{12}")
    reader = RrdReader(path)
    return sorted((uuid.sub("U", chunk.entity_path), name, chunk.is_static, chunk.num_rows)
                  for store in reader.blueprints() for chunk in reader.stream(store=store)
                  for name in chunk.to_record_batch().schema.names
                  if name not in ("rerun.controls.RowId", "log_time"))


def test_the_blueprint_sent_from_its_cached_chunks_is_the_one_built(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    from guide_sim.recording import static_chunks

    scene = load_scene("scene1")
    model = build_model(scene)
    monkeypatch.setattr(static_chunks, "_blueprints", {})
    monkeypatch.setattr(static_chunks, "_seen", set())
    for name in ("first", "second", "third"):  # built, then read back, then sent as cached
        with Recorder(tmp_path / f"{name}.rrd", model, scene):
            pass
        assert bool(static_chunks._blueprints.get(("blueprint", scene))) == (name != "first")
    monkeypatch.setattr(static_chunks, "_blueprints", {})
    monkeypatch.setattr(static_chunks, "_blueprint_chunks", lambda *args: ())
    with Recorder(tmp_path / "built.rrd", model, scene):
        pass
    built = _blueprint(tmp_path / "built.rrd")
    assert len(built) > 20
    for name in ("first", "second", "third"):
        assert _blueprint(tmp_path / f"{name}.rrd") == built, name
    views = {read_recording(tmp_path / f"{n}.rrd").views
             for n in ("first", "second", "third", "built")}
    assert len(views) == 1


def test_a_file_sink_that_cannot_open_the_memory_file_falls_back(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    import rerun as rr

    def refused(path: str) -> None:
        raise RuntimeError(f"Failed to create file: {path}")

    monkeypatch.setattr(rr, "FileSink", refused)
    scene = load_scene("scene1")
    path = tmp_path / "fallback.rrd"
    with Recorder(path, build_model(scene), scene):
        pass
    assert "world/hall/walls" in read_recording(path).entities

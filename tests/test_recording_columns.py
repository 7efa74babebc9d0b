"""Rows sent as columns (guide_sim.recording.columns) read back as the same rows logged one
``rr.log`` at a time would."""

from pathlib import Path

import numpy as np
import pytest
import rerun as rr
from rerun.chunk import RrdReader

from guide_sim.recording.columns import ColumnRows
from guide_sim.recording.entities import SIM_TIME

TIMES = (0.02, 1.0, 4.999999999999, 5.0)


def _rows(t: float, k: int) -> list[tuple[str, type, dict]]:
    """What one decision logs on two entities, k points each (k = 1: no segment)."""
    p = np.column_stack([np.arange(k) + t, np.full(k, 2.0), np.full(k, 0.05)])
    colors = np.tile(np.array([[200, 30, 30, 255]], np.uint8), (k, 1))
    return [("plan", rr.Points3D, dict(positions=p, colors=colors, radii=[0.1])),
            ("plan", rr.LineStrips3D, dict(strips=[p[i - 1:i + 1] for i in range(1, k)],
                                           colors=colors[1:], radii=[0.02])),
            ("trail", rr.LineStrips3D, dict(strips=[p], colors=[(1, 2, 3)],
                                            radii=[0.03], labels=[f"at {t}"]))]


def _record(path: Path, columns: bool) -> None:
    rec = rr.RecordingStream("test", default_enabled=True)
    rec.set_log_tick_enabled(False)  # as the Recorder: sim_time is the only timeline
    rec.set_log_time_enabled(False)
    stream = rr.binary_stream(recording=rec)
    rows = ColumnRows(rec)
    for i, t in enumerate(TIMES):
        for entity, archetype, fields in _rows(t, i + 1):
            if columns:
                rows.add(entity, t, archetype, **fields)
            else:
                rec.set_time(SIM_TIME, duration=t)
                rec.log(entity, archetype(**fields))
    if columns:
        rows.clear("trail", 6.0)
        rows.flush()
    else:
        rec.set_time(SIM_TIME, duration=6.0)
        rec.log("trail", rr.Clear(recursive=False))
    rec.flush()
    data = stream.read(flush=True) or b""
    rec.disconnect()
    path.write_bytes(data + (stream.read(flush=False) or b""))


def _contents(path: Path) -> dict:
    out: dict = {}
    for chunk in RrdReader(path).stream():
        rb = chunk.to_record_batch()
        if SIM_TIME not in rb.schema.names:
            continue
        times = rb.column(SIM_TIME).cast("int64").to_pylist()
        for name in rb.schema.names:
            if name in (SIM_TIME, "rerun.controls.RowId"):
                continue
            for t, v in zip(times, rb.column(name).to_pylist(), strict=True):
                if v is not None:
                    out.setdefault((chunk.entity_path, name), []).append((t, v))
    return {k: sorted(v, key=lambda tv: tv[0]) for k, v in out.items()}


def test_columns_read_back_as_logged_rows(tmp_path):
    _record(tmp_path / "log.rrd", columns=False)
    _record(tmp_path / "columns.rrd", columns=True)
    logged, sent = _contents(tmp_path / "log.rrd"), _contents(tmp_path / "columns.rrd")
    assert set(logged) == set(sent)
    assert ("/plan", "Points3D:positions") in sent and ("/trail", "Clear:is_recursive") in sent
    for key in logged:
        assert sent[key] == logged[key], key
    # the times are rr.set_time's, rounded to the nanosecond
    assert [t for t, _ in sent[("/trail", "LineStrips3D:labels")]] == [
        round(t * 1e9) for t in TIMES]


def test_every_row_of_an_entity_gives_the_same_fields():
    rows = ColumnRows(rr.RecordingStream("test", default_enabled=False))
    rows.add("x", 1.0, rr.Points3D, positions=[[0, 0, 0]], radii=[0.1])
    rows.add("x", 2.0, rr.Points3D, positions=[[0, 0, 0]])  # no radii
    with pytest.raises(ValueError, match=r"x: Points3D.radii given in 1 of 2 earlier rows"):
        rows.add("x", 3.0, rr.Points3D, positions=[[0, 0, 0]], radii=[0.1])
    rows = ColumnRows(rr.RecordingStream("test", default_enabled=False))
    rows.add("y", 1.0, rr.Points3D, positions=[[0, 0, 0]], radii=[0.1])
    rows.add("y", 2.0, rr.Points3D, positions=[[0, 0, 0]])
    with pytest.raises(ValueError, match=r"Points3D.radii given in 1 of 2 rows"):
        rows.flush()


def _reference(archetype: type, fields: dict, lengths: dict) -> list:
    """What the rows' columns were before they skipped the archetype: its ``columns()``,
    partitioned."""
    return [c.partition(lengths[c.component_descriptor().component])
            for c in archetype.columns(**fields)]


def test_columns_are_the_archetypes_columns():
    """Every archetype a recording logs as rows: the same descriptors, in the same order,
    and the same arrow arrays as ``archetype.columns(...).partition(...)``."""
    from guide_sim.recording.columns import _Rows

    rng = np.random.default_rng(0)
    rows = _Rows()
    ks = (4, 1, 7)
    for i, k in enumerate(ks):
        p = rng.normal(size=(k, 3))
        colors = rng.integers(0, 255, size=(k, 4)).astype(np.uint8)
        rows.add("e", float(i), rr.Points3D, dict(positions=p, colors=colors, radii=[0.1],
                                                   labels=["x"] * k))
        rows.add("e", float(i), rr.LineStrips3D, dict(
            strips=[p, p[:1]] + ([np.stack([p[:-1], p[1:]], axis=1)[0]] if k > 1 else []),
            colors=[(1, 2, 3)], radii=[0.03], labels=[f"at {i}"]))
        tris = np.column_stack([np.zeros(k, int), np.arange(k), np.arange(k)])
        rows.add("e", float(i), rr.Mesh3D, dict(vertex_positions=p, triangle_indices=tris,
                                                 vertex_colors=[(1, 2, 3, 4)] * k))
        rows.add("e", float(i), rr.Arrows3D, dict(origins=p, vectors=-p, radii=np.full(k, 0.1),
                                                   colors=colors))
        rows.add("e", float(i), rr.TextLog, dict(text=[f"t{i}"],
                                                  level=[rr.TextLogLevel.INFO]))
    segments = rows.columns()
    expected = []
    for archetype in (rr.Points3D, rr.LineStrips3D, rr.Mesh3D, rr.Arrows3D, rr.TextLog):
        fields, lengths = {}, {}
        for (a, name), batches in rows.fields.items():
            if a is archetype:
                fields[name] = (np.concatenate(batches) if all(
                    isinstance(b, np.ndarray) for b in batches) else
                    [x for b in batches for x in b])
                lengths[f"{archetype.__name__}:{name}"] = [len(b) for b in batches]
        expected += _reference(archetype, fields, lengths)
    assert [c.component_descriptor() for c in segments] == [
        c.component_descriptor() for c in expected]
    for got, want in zip(segments, expected, strict=True):
        assert got.as_arrow_array().equals(want.as_arrow_array()), \
            got.component_descriptor().component


def test_unit_columns_are_the_archetypes_columns():
    """One instance per row (the pointing rows): ``unit_columns`` is ``columns()``."""
    from guide_sim.recording.columns import unit_columns

    rng = np.random.default_rng(1)
    n = 5
    p = rng.normal(size=(n, 3))
    colors = np.tile((10, 20, 30, 255), (n, 1))
    for archetype, fields in (
            (rr.Arrows3D, dict(origins=p, vectors=-p, radii=np.full(n, 0.01), colors=colors)),
            (rr.Points3D, dict(positions=p, radii=np.full(n, 0.08), colors=colors,
                               labels=["perceived"] * n))):
        got, want = unit_columns(archetype, **fields), list(archetype.columns(**fields))
        assert [c.component_descriptor() for c in got] == [
            c.component_descriptor() for c in want]
        for a, b in zip(got, want, strict=True):
            assert a.as_arrow_array().equals(b.as_arrow_array())

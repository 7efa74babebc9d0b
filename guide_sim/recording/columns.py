"""What a trial logs while it runs, buffered per entity and sent as rerun columns.

One ``rr.log`` costs 30-160 us (the archetype's conversion to Arrow and one message into the
stream), one ``send_columns`` ~60 us however many rows it carries. A trial logs rows every
control period (body poses, per-tick metrics) and a few per decision (plan, fan, trail,
target path, metrics); they are therefore buffered and sent, one column chunk per entity,
when the body-pose buffer fills (guide_sim.recording.bodies.STATE_FLUSH_TICKS) and at close.
A ``Clear`` of an entity or one above it sets the rows so far aside (nothing is converted
while the trial runs); they and the clear are sent in that order, so that the stream holds
what sending them at the clear would have. A row sent as a column holds exactly what
``rr.log`` of the same archetype would have logged at its time.

Adding a quantity to a recording (guide_sim.recording.writer.Recorder):

- a number, per tick or per decision: ``recorder.log_tick_scalars(t, {"name": value})`` or
  ``recorder.log_scalars(t, {...})``: a line ``metrics/<name>`` in the metrics plot (rows of
  one value, :meth:`ColumnRows.scalar`);
- anything else: ``recorder.rows.add(entity, t, rr.Arrows3D, origins=[o], vectors=[v],
  colors=[c])``: an archetype class and its fields, each the batch of instances of this row
  (what ``rr.Arrows3D(origins=..., vectors=..., colors=...)`` takes), and two archetypes
  on one entity are two calls at the same time. Every row of an entity gives the same fields
  (a row that has nothing to show is a ``recorder.rows.clear(entity, t)``).
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import numpy as np
import pyarrow as pa
import rerun as rr
from rerun.encodings import Vec3DBatch

from guide_sim.recording.entities import sim_time_column


class _Rows:
    """The buffered rows of one entity: a time per row and, per (archetype, field), the
    batch of each row."""

    def __init__(self) -> None:
        self.times: list[float] = []
        self.fields: dict[tuple[type, str], list[Any]] = {}

    def add(self, entity: str, sim_time: float, archetype: type,
            fields: dict[str, Any]) -> None:
        times, columns = self.times, self.fields
        n = len(times)
        if not n or times[-1] != sim_time or not all(  # a new row, or more of this one
                len(columns.get((archetype, name), ())) < n for name in fields):
            times.append(float(sim_time))
            n += 1
        for name, batch in fields.items():
            batches = columns.get((archetype, name))
            if batches is None:
                batches = columns[(archetype, name)] = []
            if len(batches) != n - 1:
                raise ValueError(f"{entity}: {archetype.__name__}.{name} given in "
                                 f"{len(batches)} of {n - 1} earlier rows (every row of an "
                                 "entity gives the same fields)")
            batches.append(batch)

    def columns(self) -> list[Any]:
        """The rows' columns: what ``archetype.columns(**fields).partition(lengths)`` gives
        for each archetype with all its fields, in its fields' order (the same descriptors
        and batches: each field's batch is converted on its own whatever else is given),
        each column partitioned into the rows' batches; built from the fields' own batch
        converters, without the archetype (:func:`_column`)."""
        n = len(self.times)
        by_archetype: dict[type, dict[str, tuple[Any, list[int]]]] = {}
        for (archetype, name), batches in self.fields.items():
            if len(batches) != n:
                raise ValueError(f"{archetype.__name__}.{name} given in {len(batches)} of {n} "
                                 "rows (every row of an entity gives the same fields)")
            if all(isinstance(b, np.ndarray) for b in batches):
                data: Any = np.concatenate(batches)
            else:
                data = [x for b in batches for x in b]
            by_archetype.setdefault(archetype, {})[name] = (data, [len(b) for b in batches])
        out: list[Any] = []
        for archetype, fields in by_archetype.items():
            for name in _field_order(archetype):
                if name in fields:
                    out.append(_column(archetype, name, *fields[name]))
        return out


class ColumnRows:
    """Rows of a recording's entities, sent with ``send_columns`` on :meth:`flush`."""

    def __init__(self, rec: rr.RecordingStream) -> None:
        self._rec = rec
        self._pending: dict[str, _Rows] = {}
        self._scalars: dict[str, tuple[list[float], list[float]]] = {}
        self._sealed: list[tuple[str, Any]] = []
        """What :meth:`clear` set aside, in order: ("rows", entity, rows), ("scalars", entity,
        (times, values)) and ("clear", entity, (time, recursive)), sent at :meth:`flush`."""

    def scalar(self, entity: str, sim_time: float, value: float) -> None:
        """One ``rr.Scalars`` row (a single value): :meth:`add` for the metrics sampled every
        tick, at a fraction of its cost."""
        rows = self._scalars.get(entity)
        if rows is None:
            if entity in self._pending:
                raise ValueError(f"{entity}: logged with add() and scalar()")
            rows = self._scalars[entity] = ([], [])
        rows[0].append(sim_time)
        rows[1].append(value)

    def scalar_rows(self, entity: str, times: Any, values: Any) -> None:
        """Many :meth:`scalar` rows at once: ``values`` (n,) at ``times`` (n,) [s]."""
        t, v = np.asarray(times, float).ravel(), np.asarray(values, float).ravel()
        if t.size != v.size:
            raise ValueError(f"{entity}: {t.size} times and {v.size} values")
        if not t.size:
            return
        self.scalar(entity, float(t[0]), float(v[0]))  # the checks of one row
        rows = self._scalars[entity]
        rows[0].extend(t[1:].tolist())
        rows[1].extend(v[1:].tolist())

    def add(self, entity: str, sim_time: float, archetype: type, **fields: Any) -> None:
        """One row of ``entity`` at ``sim_time`` [s]: ``archetype``'s ``fields``, each the
        batch of instances (as the archetype's constructor takes them). A second call at the
        same time adds another archetype's fields to the same row."""
        rows = self._pending.get(entity)
        if rows is None:
            if entity in self._scalars:
                raise ValueError(f"{entity}: logged with add() and scalar()")
            rows = self._pending[entity] = _Rows()
        rows.add(entity, sim_time, archetype, fields)

    def clear(self, entity: str, sim_time: float, *, recursive: bool = False) -> None:
        """Clear ``entity`` (and, ``recursive``, what is below it) from ``sim_time`` on, after
        its rows so far: those rows and the clear are set aside in order (no conversion while
        the trial runs) and sent at :meth:`flush` in that order, as if sent now."""
        for entity_, rows in self._take(entity):
            self._sealed.append(("rows", entity_, rows))
        for entity_, scalars in self._take_scalars(entity):
            self._sealed.append(("scalars", entity_, scalars))
        self._sealed.append(("clear", entity, (float(sim_time), recursive)))

    def _take(self, under: str | None) -> list[tuple[str, _Rows]]:
        return [(e, self._pending.pop(e)) for e in [e for e in self._pending if _below(e, under)]]

    def _take_scalars(self, under: str | None
                      ) -> list[tuple[str, tuple[list[float], list[float]]]]:
        return [(e, self._scalars.pop(e)) for e in [e for e in self._scalars if _below(e, under)]]

    def flush(self) -> None:
        """Send the buffered rows: what :meth:`clear` set aside first, in order, then the rest."""
        sealed, self._sealed = self._sealed, []
        for kind, entity, what in sealed:
            if kind == "rows":
                self._send_rows(entity, what)
            elif kind == "scalars":
                self._send_scalars(entity, what)
            else:  # as rr.log(Clear) at its time, sent as the rows are (an rr.log between
                # two sends makes the second wait for the stream's batcher: ~0.4 ms)
                self._rec.send_columns(entity, indexes=[sim_time_column([what[0]])],
                                       columns=rr.Clear.columns(is_recursive=[what[1]]))
        for entity, rows in self._take(None):
            self._send_rows(entity, rows)
        for entity, scalars in self._take_scalars(None):
            self._send_scalars(entity, scalars)

    def _send_rows(self, entity: str, rows: _Rows) -> None:
        self._rec.send_columns(entity, indexes=[sim_time_column(rows.times)],
                               columns=rows.columns())

    def _send_scalars(self, entity: str, scalars: tuple[list[float], list[float]]) -> None:
        times, values = scalars
        # rr.Scalars.columns(scalars=values): one scalar per row, at a quarter of its cost
        self._rec.send_columns(entity, indexes=[sim_time_column(times)], columns=[
            rr.ComponentColumn(_SCALARS, rr.components.ScalarBatch(np.array(values, float)))])


@functools.cache
def _field_order(archetype: type) -> tuple[str, ...]:
    """The component fields of ``archetype`` in its own order (its ``columns()``'s)."""
    return tuple(f.name for f in archetype.__attrs_attrs__ if "component" in f.metadata)


@functools.cache
def _converter(archetype: type, name: str) -> tuple[Callable[[Any], Any], Any]:
    """The batch converter of ``archetype``'s field ``name`` (what ``archetype.columns``
    applies to it) and the field's descriptor."""
    converter = next(f.converter for f in archetype.__attrs_attrs__ if f.name == name)
    return converter, getattr(archetype, f"descriptor_{name}")()


def unit_columns(archetype: type, **fields: Any) -> list[Any]:
    """``archetype.columns(**fields)`` where every field gives one instance per row (each an
    (n, ...) array or a list of n), as rows of one instance each: the same columns, built
    as :meth:`_Rows.columns` builds them."""
    n = len(next(iter(fields.values())))
    return [_column(archetype, name, fields[name], [1] * n)
            for name in _field_order(archetype) if name in fields]


def _column(archetype: type, name: str, data: Any, lengths: list[int]) -> Any:
    """``archetype.columns(name=data).partition(lengths)``'s one column, at half its cost:
    the field's converter applied to ``data`` and the result partitioned. Line strips given
    as 2-D arrays (n_i, 3) are converted as one array with their offsets, as rerun's
    converter joins the strips it converts one by one (the same values, in float32)."""
    converter, descriptor = _converter(archetype, name)
    if (converter is _STRIPS and isinstance(data, list) and data and all(
            isinstance(s, np.ndarray) and s.ndim == 2 and s.shape[1] == 3 for s in data)):
        offsets = np.zeros(len(data) + 1, dtype=np.int32)
        np.cumsum([len(s) for s in data], out=offsets[1:])
        inner = Vec3DBatch(np.concatenate(data)).as_arrow_array()
        data = pa.ListArray.from_arrays(pa.array(offsets, pa.int32()), inner,
                                        type=rr.components.LineStrip3DBatch._ARROW_DATATYPE)
    return rr.ComponentColumn(descriptor, converter(data), lengths=lengths)


_STRIPS = _converter(rr.LineStrips3D, "strips")[0]


_SCALARS = rr.Scalars.descriptor_scalars()


def _below(entity: str, under: str | None) -> bool:
    """Whether ``entity`` is ``under`` or below it (every entity for None)."""
    return under is None or entity == under or entity.startswith(under + "/")

"""Static entities as rerun chunks, built once and sent whole.

A recording's static part (the hall, and the geoms of the robot's and the visitor's bodies:
~90 entities) logged ``rr.log(..., static=True)`` call by call costs ~50 ms, most of it the
archetypes' conversion to Arrow, every recording again. :class:`StaticChunks` stands in for
the stream's ``log`` and keeps each call as the static chunk ``rr.log`` would have sent (the
same entity, components and values); :func:`cached_chunks` builds them once per key (a scene,
a model's geometry) in a process, and a recording sends them with one ``send_chunks``.
Chunks sent to a recording take its identity; a chunk read back is the same as logged. The
default blueprint is sent the same way (:func:`send_blueprint`).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Callable, Hashable
from typing import Any, Protocol

import rerun as rr
import rerun.blueprint as rrb
import rerun_bindings as bindings
from rerun.chunk import Chunk, RrdReader

CACHE_SIZE = 8
"""How many keys' chunks a process keeps (a study records a few scenes)."""

_cache: dict[Hashable, tuple[Chunk, ...]] = {}


class StaticLog(Protocol):
    """What the static drawing code logs to: ``RecordingStream.log`` with ``static=True``."""

    def log(self, entity_path: str, *entity: Any, static: bool = ...) -> None: ...


class StaticChunks:
    """A ``log(entity, *archetypes, static=True)`` that keeps each call as a static chunk."""

    def __init__(self) -> None:
        self.chunks: list[Chunk] = []

    def log(self, entity_path: str, *entity: Any, static: bool = True) -> None:
        if not static:
            raise ValueError(f"{entity_path}: StaticChunks holds static entities only")
        columns = [batch.partition([len(batch.as_arrow_array())])
                   for archetype in entity for batch in archetype.as_component_batches()]
        self.chunks.append(Chunk.from_columns(entity_path, indexes=[], columns=columns))


def cached_chunks(key: Hashable, draw: Callable[[StaticLog], None]) -> tuple[Chunk, ...]:
    """The static chunks ``draw`` logs, built once per ``key`` (the last CACHE_SIZE kept):
    ``key`` must determine everything ``draw`` logs."""
    chunks = _cache.get(key)
    if chunks is None:
        log = StaticChunks()
        draw(log)
        chunks = tuple(log.chunks)
        if len(_cache) >= CACHE_SIZE:
            del _cache[next(iter(_cache))]
        _cache[key] = chunks
    return chunks


def send_blueprint(rec: rr.RecordingStream, key: Hashable,
                   make: Callable[[], rrb.Blueprint]) -> None:
    """``rec.send_blueprint(make(), make_active=False, make_default=True)`` (the default
    layout, not forced, as ``rec.save(path, default_blueprint=...)`` sends it), with the
    blueprint's chunks built once per ``key`` in a process, at its second recording
    (``key`` must determine what ``make`` returns).

    Building a blueprint logs ~25 rows into a blueprint stream of its own, 1.5-2 ms a
    recording; here that stream's content is read back once (rerun's ``RrdReader``, through
    a temporary file) and every later recording sends the same chunks into a new blueprint
    stream, as rerun-sdk 0.41's ``create_in_memory_blueprint`` builds one (0.25 ms). Where
    that cannot be done, the blueprint is built each time.
    """
    application_id = rr.get_application_id(recording=rec) or ""
    chunks = _blueprints.get(key)
    if chunks is None and key in _seen:  # the second recording of ``key``: read back once
        if len(_blueprints) >= CACHE_SIZE:
            del _blueprints[next(iter(_blueprints))]
        chunks = _blueprints[key] = _blueprint_chunks(application_id, make())
    if len(_seen) >= 8 * CACHE_SIZE:
        _seen.clear()
    _seen.add(key)  # (the first builds its own: a process that records once pays nothing)
    if not chunks:
        rec.send_blueprint(make(), make_active=False, make_default=True)
        return
    stream = rr.RecordingStream._from_native(bindings.new_blueprint(
        application_id=application_id, make_default=False, make_thread_default=False,
        default_enabled=True))
    memory = stream.memory_recording()
    stream.send_chunks(chunks)
    bindings.send_blueprint(memory.storage, make_active=False, make_default=True,
                            recording=rec.to_native())


_blueprints: dict[Hashable, tuple[Chunk, ...]] = {}
"""Per key, the blueprint's chunks (none: they cannot be read back here)."""
_seen: set[Hashable] = set()
"""Keys already recorded once in this process."""


def _blueprint_chunks(application_id: str, blueprint: rrb.Blueprint) -> tuple[Chunk, ...]:
    """The chunks of ``blueprint``'s store as rerun builds it (none where it cannot be read
    back here)."""
    from rerun.blueprint.api import create_in_memory_blueprint

    memory = create_in_memory_blueprint(application_id=application_id, blueprint=blueprint)
    data = memory.storage.concat_as_bytes()
    try:
        fd, name = tempfile.mkstemp(prefix=".guide-sim-blueprint.", suffix=".rrd")
    except OSError:
        return ()
    try:
        with os.fdopen(fd, "wb") as f:
            f.write(data)
        reader = RrdReader(name)
        return tuple(chunk for store in reader.blueprints() for chunk in reader.stream(store=store))
    except (OSError, RuntimeError):
        return ()
    finally:
        with contextlib.suppress(OSError):
            os.unlink(name)

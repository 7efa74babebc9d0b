"""Static entities as rerun chunks, built once and sent whole.

A recording's static part (the hall, and the geoms of the robot's and the visitor's bodies:
~90 entities) logged ``rr.log(..., static=True)`` call by call costs ~50 ms, most of it the
archetypes' conversion to Arrow, every recording again. :class:`StaticChunks` stands in for
the stream's ``log`` and keeps each call as the static chunk ``rr.log`` would have sent (the
same entity, components and values); :func:`cached_chunks` builds them once per key (a scene,
a model's geometry) in a process, and a recording sends them with one ``send_chunks``.
Chunks sent to a recording take its identity; a chunk read back is the same as logged.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable
from typing import Any, Protocol

from rerun.chunk import Chunk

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

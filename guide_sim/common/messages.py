"""Messages between guide-sim's processes over pipes: length-prefixed pickles.

Used between a study and its local worker processes (guide_sim.study.executors) and between a
trial and a plug-in's process (guide_sim.plugins.plugin_guide). A reader can wait with a deadline
and can refuse anything but builtin data (``plain``): a plug-in's process is someone else's
code, and unpickling its objects would run it here.
"""

from __future__ import annotations

import io
import os
import pickle
import select
import struct
import time
from typing import Any

MAX_MESSAGE_BYTES = 1 << 30
"""A message larger than this is refused (a 3600 s trajectory pickles to ~10 MB)."""
_HEADER = struct.Struct("!Q")


class ChannelClosedError(Exception):
    """The other end closed the pipe (or the process holding it ended)."""


class ChannelTimeoutError(Exception):
    """No whole message arrived before the deadline."""


class _PlainUnpickler(pickle.Unpickler):
    """Unpickles builtin containers and scalars only."""

    def find_class(self, module: str, name: str) -> Any:
        raise pickle.UnpicklingError(f"{module}.{name} is not plain data")


def send(fd: int, obj: Any) -> None:
    """Write ``obj`` as one message (blocks until the pipe took all of it)."""
    data = pickle.dumps(obj, protocol=pickle.HIGHEST_PROTOCOL)
    view = memoryview(_HEADER.pack(len(data)) + data)
    while view:
        n = os.write(fd, view)
        view = view[n:]


def _read_exactly(fd: int, n: int, deadline: float | None) -> bytes:
    chunks, have = [], 0
    while have < n:
        if deadline is not None:
            left = deadline - time.monotonic()
            if left <= 0 or not select.select([fd], [], [], left)[0]:
                raise ChannelTimeoutError
        chunk = os.read(fd, min(n - have, 1 << 20))
        if not chunk:
            raise ChannelClosedError
        chunks.append(chunk)
        have += len(chunk)
    return b"".join(chunks)


def recv(fd: int, deadline: float | None = None, *, plain: bool = False,
         max_bytes: int = MAX_MESSAGE_BYTES) -> Any:
    """The next message; ChannelTimeoutError after ``deadline`` (time.monotonic()),
    ChannelClosedError at the end of the pipe, pickle.UnpicklingError for a message that is
    too large or (``plain``) holds anything but builtin data."""
    (size,) = _HEADER.unpack(_read_exactly(fd, _HEADER.size, deadline))
    if size > max_bytes:
        raise pickle.UnpicklingError(f"a message of {size:,} bytes")
    data = _read_exactly(fd, size, deadline)
    if plain:
        return _PlainUnpickler(io.BytesIO(data)).load()
    return pickle.loads(data)

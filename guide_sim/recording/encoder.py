"""Where a recording's stream is encoded: on rerun's own encoder thread, as the trial runs,
into memory (an anonymous in-memory file), so that closing a recording waits only for what
was sent last, not for the encoding of the whole stream.

rerun encodes what a ``binary_stream`` holds when it is read (``BinaryStreamStorage::read``
encodes every message there and then, ~20 us a chunk: 15 ms at a trial's close, half of it
the static hall and geoms sent at the start). A ``FileSink`` (rerun-sdk 0.41,
``RecordingStream.set_sinks``) encodes each message on its own thread as it arrives and
writes the rrd footer when the stream is disconnected; the file it writes here is a
``memfd`` (Linux: memory, not a disk, which no full disk or I/O error can make fail). The
bytes are read back whole, and the recording writes them to the user's path as before
(guide_sim.common.files.atomic_write_bytes), where a full disk or an I/O error is one
GuideSimError and no file.

What can still make a write into memory fail is a limit on file sizes (``ulimit -f``,
RLIMIT_FSIZE): under one, the stream is a ``binary_stream`` (encoded at the close, as where
there is no memfd, or no /proc to open it by). Should the file sink's thread fail anyway
(it logs the error, stops and lets ``disconnect`` return), the stream lacks the footer it
ends with, and the recording is refused (GuideSimError) rather than written cut short.
"""

from __future__ import annotations

import os

import rerun as rr

from guide_sim.common.errors import GuideSimError

RRD_END = b"RRF2FOOT"
"""What a whole rrd stream of rerun-sdk 0.41 ends with (then a 4-byte version)."""


def _memory_file() -> int | None:
    """A memfd for the file sink, or None where there is none or file sizes are limited."""
    memfd = getattr(os, "memfd_create", None)
    if memfd is None:
        return None
    try:
        import resource
    except ImportError:  # not a POSIX system
        return None
    if resource.getrlimit(resource.RLIMIT_FSIZE)[0] != resource.RLIM_INFINITY:
        return None
    return int(memfd("guide-sim-rrd", os.MFD_CLOEXEC))


class MemorySink:
    """The encoded stream of ``rec``, in memory; :meth:`finish` disconnects and returns it
    (``where``: what a GuideSimError names)."""

    def __init__(self, rec: rr.RecordingStream, where: str) -> None:
        self._rec = rec
        self._where = where
        self._fd: int | None = None
        self._stream: rr.BinaryStream | None = None
        fd = _memory_file()
        if fd is not None:
            try:
                rec.set_sinks(rr.FileSink(f"/proc/self/fd/{fd}"))  # opened here
            except Exception:  # no /proc to reach the memfd by: the binary stream
                os.close(fd)
            else:
                self._fd = fd
        if self._fd is None:  # encoded when read, at the close
            self._stream = rr.binary_stream(recording=rec)

    def finish(self) -> bytes:
        """Disconnect the stream (its footer written) and return the whole encoded stream."""
        if self._stream is not None:
            self._stream.flush()
            data = self._stream.read(flush=False) or b""  # one stream, with the rrd footer
            self._rec.disconnect()
            return data + (self._stream.read(flush=False) or b"")  # nothing left, as of 0.41
        self._rec.disconnect()  # the file sink dropped: its thread writes the footer
        fd = self._fd
        assert fd is not None
        try:
            size = os.fstat(fd).st_size
            data = os.pread(fd, size, 0)
        finally:
            self.close()
        if len(data) != size or data[-12:-4] != RRD_END:
            raise GuideSimError(f"{self._where}: cannot write: the recording's stream was cut "
                                "short in memory")
        return data

    def close(self) -> None:
        """Drop what is held (after :meth:`finish`, or instead of it)."""
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
        if self._stream is not None:
            self._stream.read(flush=False)  # read out: rerun warns about dropping unread data
            self._stream = None

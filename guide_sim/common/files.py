"""Writing files whole or not at all, checking output paths before any work, and opening
input files by kind and size before reading them.

Every output of guide-sim goes through here: a temporary hidden name beside the target, then
``os.replace``, so a reader never sees half a file and an interrupted run leaves none. An
output is only ever a regular file or a new path: a device, a FIFO, a socket or a directory
is refused (as root, replacing ``/dev/null`` with a regular file would break the machine),
and so is any input of the command.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import stat
import uuid
from collections.abc import Iterable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import BinaryIO

from guide_sim.common.errors import GuideSimError
from guide_sim.common.processes import pid_alive

PathLike = str | os.PathLike


def temp_path(path: PathLike, suffix: str = ".tmp") -> Path:
    """A hidden, unique temporary name in the directory of ``path`` (same file system)."""
    p = Path(path)
    return p.with_name(f".{p.name}.{os.getpid()}.{uuid.uuid4().hex[:8]}{suffix}")


def kind_of(mode: int) -> str:
    """What a file of ``mode`` (st_mode) is, in words."""
    for test, name in ((stat.S_ISREG, "a regular file"), (stat.S_ISDIR, "a directory"),
                       (stat.S_ISCHR, "a character device"), (stat.S_ISBLK, "a block device"),
                       (stat.S_ISFIFO, "a FIFO"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISLNK, "a symbolic link")):
        if test(mode):
            return name
    return "not a regular file"


def existing_kind(path: PathLike) -> str | None:
    """What ``path`` names (symlinks followed): None if nothing, else :func:`kind_of`."""
    try:
        return kind_of(os.stat(path).st_mode)
    except (FileNotFoundError, NotADirectoryError):
        return None
    except OSError as e:  # a loop of symlinks, a name too long: not something to write
        return f"unusable ({e.strerror})"


def _refuse_special(path: PathLike, what: str) -> None:
    """Refuse to replace anything but a regular file (or nothing) at ``path``."""
    kind = existing_kind(path)
    if kind not in (None, "a regular file"):
        raise GuideSimError(f"{path}: {what}: is {kind}; an output is only ever a regular file "
                            "or a new path")


def _unlink_quietly(p: Path) -> None:
    """Remove a temporary file if it is there; a read-only file system or a vanished
    directory must not hide the error that brought us here."""
    with contextlib.suppress(OSError):
        p.unlink(missing_ok=True)


@contextlib.contextmanager
def atomic_output(path: PathLike, suffix: str = ".tmp") -> Iterator[Path]:
    """Yield a temporary path to write; on success it replaces ``path``, on error it is removed.

    A failing write (disk full, I/O error, a read-only file system) becomes a GuideSimError
    naming the path: one line, exit status 2, and nothing left behind. A ``path`` that has
    become anything but a regular file meanwhile is refused, not replaced.
    """
    tmp = temp_path(path, suffix)
    try:
        yield tmp
        _refuse_special(path, "cannot write")
        os.replace(tmp, path)
    except OSError as e:
        _unlink_quietly(tmp)
        raise GuideSimError(f"{path}: cannot write: {e.strerror or e}") from e
    except BaseException:
        _unlink_quietly(tmp)
        raise


def atomic_write_bytes(path: PathLike, data: bytes) -> None:
    """Write a whole file or nothing."""
    with atomic_output(path) as tmp:
        tmp.write_bytes(data)


def atomic_write_text(path: PathLike, text: str) -> None:
    """Write a whole UTF-8 text file or nothing."""
    atomic_write_bytes(path, text.encode("utf-8"))


@contextlib.contextmanager
def staged_outputs(directory: PathLike, names: Sequence[str]) -> Iterator[Path]:
    """A hidden temporary directory inside ``directory`` to write the files ``names`` into.

    When the block ends without an exception, each replaces its namesake in ``directory``
    (renames within one file system: no space needed, so a full disk cannot leave half of
    the set); otherwise none does. The temporary directory is removed either way (a kill
    with SIGKILL can leave it: :func:`remove_stale_stages` at the next run).
    """
    d = Path(directory)
    stage = d / f".stage.{os.getpid()}.{uuid.uuid4().hex[:8]}.tmp"
    try:
        stage.mkdir()
    except OSError as e:
        raise GuideSimError(f"{d}: cannot write: {e.strerror or e}") from e
    try:
        yield stage
        for n in names:
            _refuse_special(d / n, "cannot write")
            if not (stage / n).is_file():
                raise GuideSimError(f"{d / n}: was not written")
        for n in names:
            os.replace(stage / n, d / n)
    except OSError as e:
        raise GuideSimError(f"{d}: cannot write: {e.strerror or e}") from e
    finally:
        shutil.rmtree(stage, ignore_errors=True)


def remove_stale_stages(directory: PathLike) -> None:
    """Remove the temporary directories of :func:`staged_outputs` left in ``directory`` by
    processes that no longer run (killed with SIGKILL)."""
    with contextlib.suppress(OSError):
        for p in Path(directory).glob(".stage.*.tmp"):
            parts = p.name.split(".")
            if len(parts) == 5 and parts[2].isdigit() and not pid_alive(int(parts[2])):
                shutil.rmtree(p, ignore_errors=True)


def _same(a: Path, b: Path) -> bool:
    if a.resolve() == b.resolve():
        return True
    try:
        return a.exists() and b.exists() and os.path.samefile(a, b)
    except OSError:
        return False


def check_output(path: PathLike, flag: str) -> Path:
    """Refuse an output path that cannot be written whole: empty; an existing directory,
    device, FIFO or socket (symlinks followed); in a missing or read-only directory; or an
    existing file that is not writable."""
    if not str(path).strip():
        raise GuideSimError(f"{flag}: empty path")
    p = Path(path)
    kind = existing_kind(p)
    if kind == "a directory":
        raise GuideSimError(f"{path}: {flag}: is a directory")
    _refuse_special(p, flag)
    parent = p.resolve().parent
    if not parent.is_dir():
        raise GuideSimError(f"{path}: {flag}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise GuideSimError(f"{path}: {flag}: directory {parent} is not writable")
    if kind is not None and not os.access(p, os.W_OK):
        raise GuideSimError(f"{path}: {flag}: exists and is not writable")
    return p


Inputs = Mapping[str, PathLike | Iterable[PathLike] | None]
"""A command's inputs: flag -> a path, several paths (a model and the files it includes), or
None (not given)."""


def _input_paths(inputs: Inputs | None) -> Iterator[tuple[str, Path]]:
    """(label, path) of every input: the flag, and the file too where a flag has several."""
    for flag, src in (inputs or {}).items():
        if src is None:
            continue
        if isinstance(src, str | os.PathLike):
            if str(src).strip():
                yield flag, Path(src)
            continue
        for s in src:
            if str(s).strip():
                yield f"{flag}: {s}", Path(s)


def check_outputs(outputs: Mapping[str, PathLike | None],
                  inputs: Inputs | None = None) -> dict[str, Path]:
    """Check every output of one command (flag -> path, None = not asked for): each writable
    (:func:`check_output`), none an input of the command, no two the same file."""
    checked = {flag: check_output(path, flag) for flag, path in outputs.items() if path}
    sources = list(_input_paths(inputs))
    for flag, p in checked.items():
        for in_flag, src in sources:
            if _same(p, src):
                raise GuideSimError(f"{p}: {flag}: is an input of the command ({in_flag}); "
                                    "it would be overwritten")
    flags = list(checked)
    for i, a in enumerate(flags):
        for b in flags[i + 1:]:
            if _same(checked[a], checked[b]):
                raise GuideSimError(f"{checked[a]}: {a} and {b} name the same file")
    return checked


# --- reading inputs by kind and size ---------------------------------------------------------


def open_regular(path: PathLike, what: str, max_bytes: int | None = None) -> BinaryIO:
    """``path`` opened for reading, binary, once it is known to be a regular file (of at most
    ``max_bytes``): a FIFO, a device or a directory is refused with one line before it is
    opened for good, so that nothing is read forever (a FIFO, ``/dev/zero``)."""
    where = f"{path}: {what}"
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise GuideSimError(f"{where}: no such file") from None
    except OSError as e:
        raise GuideSimError(f"{where}: cannot read: {e.strerror}") from None
    if not stat.S_ISREG(info.st_mode):
        raise GuideSimError(f"{where}: is {kind_of(info.st_mode)}, not a regular file")
    try:  # O_NONBLOCK: a file swapped for a FIFO since the stat does not block the open
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_NOCTTY | os.O_CLOEXEC)
    except OSError as e:
        raise GuideSimError(f"{where}: cannot read: {e.strerror}") from None
    info = os.fstat(fd)
    if not stat.S_ISREG(info.st_mode):
        os.close(fd)
        raise GuideSimError(f"{where}: is {kind_of(info.st_mode)}, not a regular file")
    if max_bytes is not None and info.st_size > max_bytes:
        os.close(fd)
        raise GuideSimError(f"{where}: {info.st_size:,} bytes, more than the {max_bytes:,} "
                            "such a file can have")
    return os.fdopen(fd, "rb")


def read_regular(path: PathLike, what: str, max_bytes: int) -> bytes:
    """The bytes of a regular file of at most ``max_bytes`` (:func:`open_regular`)."""
    with open_regular(path, what, max_bytes) as f:
        try:
            data = f.read(max_bytes + 1)
        except OSError as e:
            raise GuideSimError(f"{path}: {what}: cannot read: {e.strerror}") from None
    if len(data) > max_bytes:  # it grew since the check
        raise GuideSimError(f"{path}: {what}: more than the {max_bytes:,} bytes such a file "
                            "can have")
    return data


def check_kind(path: PathLike, what: str, want: str) -> None:
    """Refuse ``path`` if it exists and is not ``want`` ("a regular file", "a directory")."""
    kind = existing_kind(path)
    if kind is not None and kind != want:
        raise GuideSimError(f"{path}: {what}: is {kind}, not {want}")

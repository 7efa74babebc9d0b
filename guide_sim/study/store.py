"""The study's store: DIR/trials.jsonl (one summary per line) and DIR/trajectories/*.npz.

Lines are appended by one process with one write + fsync each, so a kill never leaves half a
line; trajectories are written by the same process under a temporary name and moved into
place once their line is appended (guide_sim.study.dispatch). :func:`scan_trials` checks every
line against the summary schema (guide_sim.study.schema).

Every file of a study directory is opened by kind and size before it is read: a FIFO or a
device is refused (never read forever), a directory where a file belongs (or the reverse) is
one line before anything is created (:func:`check_study_layout`), a trajectory or a scene copy
that is corrupt or another program's is one line naming it (:func:`load_trajectory`,
:func:`load_scene_copy`).
"""

from __future__ import annotations

import contextlib
import json
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import check_kind, open_regular
from guide_sim.scene import BUILTIN_SCENES, Scene, load_scene
from guide_sim.study.schema import Problem, check_summary
from guide_sim.summary.results import Trajectory
from guide_sim.trial.guides import file_safe

TRIALS_FILE = "trials.jsonl"
TRAJECTORY_DIR = "trajectories"
SCENE_DIR = "scenes"
"""DIR/scenes/<name>.toml: a copy of each scene file, so DIR describes itself and a resumed run
cannot silently mix trials of an edited scene with the old ones."""


def setting_tag(visitor: str, kinematic: bool) -> str:
    """A file-name tag for a (visitor, kinematic) setting; empty for the default setting."""
    parts = [] if visitor == "model" else [visitor]
    if kinematic:
        parts.append("kinematic")
    return "-".join(parts)


def trajectory_name(scene: str, planner: str, seed: int, visitor: str, kinematic: bool,
                    config_digest: str | None = None) -> str:
    """File name of a trial's trajectory inside DIR/trajectories; trials of a configuration
    (a sweep's cell) carry its digest, those written before configurations were recorded not;
    a plug-in's ':' becomes '+'."""
    tag = setting_tag(visitor, kinematic)
    cell = f"__{config_digest}" if config_digest else ""
    return f"{scene}__{file_safe(planner)}__{seed}" + (f"__{tag}" if tag else "") + cell + ".npz"


TrialKey = tuple[str, str, int, str, bool, str | None]


def summary_key(d: dict[str, Any]) -> TrialKey:
    """The identity of a trials.jsonl line: (scene, planner, seed, visitor, kinematic,
    config digest); the digest is None on lines written before it was recorded."""
    return (d["scene"], d["planner"], int(d["seed"]), d["visitor"], bool(d["kinematic"]),
            d.get("config_digest"))


def row_trajectory_name(d: dict[str, Any]) -> str:
    """The trajectory file name of a trials.jsonl line."""
    return trajectory_name(d["scene"], d["planner"], int(d["seed"]), d["visitor"],
                           bool(d["kinematic"]), d.get("config_digest"))


MAX_LINE_BYTES = 1 << 20
"""A trials.jsonl line longer than this is not a summary (ours are ~4 kB) and is not parsed."""


def _lines(path: Path) -> Iterator[tuple[bytes, bool]]:
    """The lines of trials.jsonl, each without its newline and whether it had one (only the
    last can lack it), read by kind (a regular file: never a FIFO or a device, which would be read
    forever) and line by line (a line longer than MAX_LINE_BYTES comes back as its first
    MAX_LINE_BYTES + 1 bytes, so that memory stays bounded)."""
    try:
        f = open_regular(path, "the study's trials file")
    except GuideSimError as e:
        if not path.exists() and not path.is_symlink():
            raise GuideSimError(f"{path}: no such file (run `guide-sim experiment` first)"
                                ) from None
        raise e from None
    with f:
        while True:
            try:
                raw = f.readline(MAX_LINE_BYTES + 1)
            except OSError as e:
                raise GuideSimError(f"{path}: cannot read: {e.strerror}") from None
            if not raw:
                return
            if len(raw) > MAX_LINE_BYTES and not raw.endswith(b"\n"):
                while (more := f.readline(MAX_LINE_BYTES)) and not more.endswith(b"\n"):
                    pass  # skip the rest of an overlong line
            if raw.endswith(b"\n"):
                yield raw[:-1], True
            else:
                yield raw, len(raw) > MAX_LINE_BYTES  # an overlong line was skipped to its end


def _parse_line(raw: bytes) -> Any:
    """A line's JSON value; ValueError (JSONDecodeError, UnicodeDecodeError) if it has none."""
    if len(raw) > MAX_LINE_BYTES:
        raise ValueError(f"longer than {MAX_LINE_BYTES:,} bytes")
    return json.loads(raw.decode("utf-8"))  # UTF-8 only: no guessing UTF-16 from a BOM


def _looks_truncated(raw: bytes) -> bool:
    """Whether a last line without its newline can be what a writer killed mid-line left: the
    start of one of our lines (ASCII JSON, an object)."""
    return raw.lstrip().startswith(b"{") and raw.isascii()


def read_trials(path: str | Path) -> list[dict[str, Any]]:
    """Parse a trials.jsonl file; a trailing partial line (a killed writer) is ignored.

    A damaged line anywhere else is refused (GuideSimError naming the line), since silently
    dropping it would bias the tables.
    """
    p = Path(path)
    out = []
    for i, (raw, whole) in enumerate(_lines(p), start=1):
        if not raw.strip():
            continue
        try:
            out.append(_parse_line(raw))
        except (ValueError, RecursionError) as e:
            if not whole and _looks_truncated(raw):
                continue
            raise GuideSimError(f"{p}: line {i}: not a JSON trial summary "
                                f"({getattr(e, 'msg', e)})") from None
    return out


@dataclass(frozen=True)
class TrialFile:
    """The usable lines of a trials.jsonl and the ones skipped, with why; ``lines`` counts
    them all."""

    rows: list[dict[str, Any]]
    skipped: list[Problem]
    lines: int = 0
    row_lines: list[int] = field(default_factory=list)
    """The line number of each of ``rows``."""


def scan_trials(path: str | Path) -> TrialFile:
    """Parse and check every line of a trials.jsonl against the summary schema.

    A line that is not JSON, not a summary or has a value out of range is skipped and named;
    so is a truncated last line (a writer killed mid-line; "truncated" only if it can be one:
    the start of a JSON object in ASCII). The file is refused (GuideSimError) if it is not a
    regular file.
    """
    p = Path(path)
    if p.is_dir():
        raise GuideSimError(f"{p}: is a directory, not a trials file")
    rows: list[dict[str, Any]] = []
    row_lines: list[int] = []
    skipped: list[Problem] = []
    n = 0
    for n, (raw, whole) in enumerate(_lines(p), start=1):
        if not raw.strip():
            continue
        try:
            d = _parse_line(raw)
        except ValueError as e:
            reason = ("truncated (a writer stopped mid-line)"
                      if not whole and _looks_truncated(raw)
                      else f"not JSON ({getattr(e, 'msg', None) or _reason(e)})")
            skipped.append(Problem(n, reason))
            continue
        except RecursionError:
            skipped.append(Problem(n, "not JSON (nested too deeply)"))
            continue
        problem = check_summary(d)
        if problem:
            skipped.append(Problem(n, problem))
        else:
            rows.append(d)
            row_lines.append(n)
    return TrialFile(rows, skipped, n, row_lines)


def _reason(e: Exception) -> str:
    if isinstance(e, UnicodeDecodeError):
        return f"byte 0x{e.object[e.start]:02x} at offset {e.start} is not UTF-8 text"
    return " ".join(str(e).split())[:200]


class TrialLog:
    """Appends whole lines to trials.jsonl: one write, flush and fsync each."""

    def __init__(self, path: Path) -> None:
        self._fd = os.open(path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)

    def append(self, line: str) -> None:
        data = (line.rstrip("\n") + "\n").encode()
        n = os.write(self._fd, data)
        if n != len(data):
            raise OSError(f"short write to trials.jsonl ({n} of {len(data)} bytes)")
        os.fsync(self._fd)

    def close(self) -> None:
        os.close(self._fd)


def repair_tail(path: Path) -> None:
    """Make the file end with a newline so that the next append starts a fresh line.

    A trailing partial line (which our single-write appends should never leave) is cut off;
    a whole record that only lacks its newline gets one. Only the file's end is read.
    """
    if not path.exists():
        return
    with open_regular(path, "the study's trials file") as f:
        size = os.fstat(f.fileno()).st_size
        f.seek(max(0, size - MAX_LINE_BYTES - 1))
        end = f.read()
    if not end or end.endswith(b"\n"):
        return
    cut = end.rfind(b"\n")
    tail = end[cut + 1:]
    if cut < 0 and size > len(end):
        whole = False  # a last line longer than any of ours
    else:
        try:
            json.loads(tail)
            whole = True
        except (ValueError, RecursionError):
            whole = False
    with open(path, "r+b") as f:
        if whole:
            f.seek(0, os.SEEK_END)
            f.write(b"\n")
        else:
            f.truncate(size - len(tail))
        f.flush()
        os.fsync(f.fileno())


# --- a study directory's files, by kind and size ---------------------------------------------

LOCK_FILE = ".experiment.lock"
TABLES_FILE = "tables.md"
MAX_TRAJECTORY_BYTES = 256 * 2**20
"""A trajectory file larger than this is not one of ours (3600 s at 50 Hz: ~8 MB)."""


def check_study_layout(out: Path, scene_names: Iterable[str] = ()) -> None:
    """Refuse (one line, before anything is created or read) a study directory whose parts
    are of the wrong kind: ``trials.jsonl``, the lock, ``tables.md``, a figure or a scene copy
    that is not a regular file; ``scenes/`` or ``trajectories/`` that is not a directory; an
    entry of ``trajectories/`` named like a trajectory that is not a regular file."""
    for name in (TRIALS_FILE, LOCK_FILE, TABLES_FILE):
        check_kind(out / name, "a file of the study", "a regular file")
    for name in (SCENE_DIR, TRAJECTORY_DIR):
        check_kind(out / name, "a directory of the study", "a directory")
    for name in scene_names:
        check_kind(out / SCENE_DIR / f"{name}.toml", "the study's copy of a scene",
                   "a regular file")
    with contextlib.suppress(OSError):
        for png in out.glob("*.png"):
            check_kind(png, "a figure of the study", "a regular file")
    traj = out / TRAJECTORY_DIR
    if traj.is_dir():
        with contextlib.suppress(OSError):
            for f in traj.iterdir():
                if f.name.endswith(".npz") and not f.name.startswith("."):
                    check_kind(f, "a trajectory of the study", "a regular file")


def load_trajectory(path: Path) -> Trajectory:
    """A trajectory file of the study, checked: a regular file of at most
    MAX_TRAJECTORY_BYTES, a numpy .npz holding exactly t (n,), visitor_xy and robot_xy (n, 2)
    and behavior (n,) strings, finite, t increasing; GuideSimError naming the file and the
    problem otherwise (a corrupt file, another program's .npz)."""
    what = "a trajectory of the study"
    with open_regular(path, what, MAX_TRAJECTORY_BYTES) as f:
        if f.read(4) != b"PK\x03\x04":
            raise GuideSimError(f"{path}: {what}: not a trajectory file (not a .npz archive)")
        f.seek(0)
        try:
            with np.load(f, allow_pickle=False) as z:
                keys = set(z.files)
                if keys != TRAJECTORY_KEYS:
                    raise ValueError(f"holds {', '.join(sorted(keys)) or 'nothing'}, not "
                                     f"{', '.join(sorted(TRAJECTORY_KEYS))}")
                arrays = {k: z[k] for k in TRAJECTORY_KEYS}
        except GuideSimError:
            raise
        except Exception as e:  # BadZipFile, a pickled object array, a truncated member
            why = " ".join(str(e).split())[:200] or type(e).__name__
            raise GuideSimError(f"{path}: {what}: not a trajectory file ({why})") from None
    t, v, r, b = (arrays[k] for k in ("t", "visitor_xy", "robot_xy", "behavior"))
    n = t.shape[0] if t.ndim == 1 else -1
    problem = None
    if n < 1 or t.dtype.kind != "f" or v.shape != (n, 2) or r.shape != (n, 2) or \
            b.shape != (n,) or v.dtype.kind != "f" or r.dtype.kind != "f" or b.dtype.kind != "U":
        problem = (f"arrays of shapes t {t.shape}, visitor_xy {v.shape}, robot_xy {r.shape}, "
                   f"behavior {b.shape} (expected (n,), (n, 2), (n, 2), (n,) strings)")
    elif not (np.all(np.isfinite(t)) and np.all(np.isfinite(v)) and np.all(np.isfinite(r))):
        problem = "positions or times that are not finite"
    elif n > 1 and not np.all(np.diff(t) > 0):
        problem = "times that do not increase"
    if problem:
        raise GuideSimError(f"{path}: {what}: not a trajectory file ({problem})")
    return Trajectory(t, v, r, tuple(str(x) for x in b))


TRAJECTORY_KEYS = frozenset({"t", "visitor_xy", "robot_xy", "behavior"})
"""The arrays of a trajectory file (trial.results.Trajectory.save)."""


def load_scene_copy(out: Path, name: str) -> Scene | None:
    """The scene a study ran on: its copy in DIR/scenes (checked like any scene file:
    GuideSimError naming it if it cannot be used), else the built-in of that name, else
    None."""
    copy = out / SCENE_DIR / f"{name}.toml"
    if copy.exists() or copy.is_symlink():
        return load_scene(copy)
    if name in BUILTIN_SCENES:
        return load_scene(name)
    return None


def check_report_dir(out: Path) -> None:
    """Refuse, before anything is written, a study directory the report cannot write whole:
    parts of the wrong kind (:func:`check_study_layout`: ``tables.md`` or a figure that is a
    directory or a device) or a directory that is not writable (a read-only file system)."""
    check_study_layout(out)
    if out.is_dir() and not os.access(out, os.W_OK | os.X_OK):
        raise GuideSimError(f"{out}: not writable (the report writes tables.md and its "
                            "figures there)")


def not_drawn_warning(out: Path, not_drawn: tuple[str, ...] | list[str]) -> str | None:
    """One line on the figures a report could not draw (a damaged scene copy or trajectory)."""
    if not not_drawn:
        return None
    more = f"; and {len(not_drawn) - 1} more" if len(not_drawn) > 1 else ""
    return (f"guide-sim: warning: {out}: {len(not_drawn)} figures not drawn ({not_drawn[0]}"
            f"{more}); fix or remove the damaged file")

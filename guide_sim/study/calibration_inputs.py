"""What ``guide-sim calibrate`` reads of a study, checked before anything is scored.

A calibration is a claim about the paper's halls, so its inputs are checked hard (each
refusal one line naming the file and the problem, exit status 2):

- **damaged lines** (not UTF-8, longer than a line can be, not JSON, not a trial summary, a
  null or out-of-range metric, a truncated last line) are refused, each kind with its lines;
  ``--skip-damaged`` scores what is left and says on stderr which lines it skipped and why;
- **conflicting duplicates** (two lines of the same trial, scene / planner / seed / visitor /
  plant / cell, with different results beyond the wall-clock fields) are refused: which one
  to believe is not for calibrate to guess (identical duplicates count once);
- **halls by content**: a trial counts for the paper's scene N only if its ``scene_hash`` is
  that of the shipped ``sceneN.toml`` (guide_sim/data/scenes), whatever its ``name``; a hall
  that calls itself ``scene1`` with other content is refused, trials of other halls are set
  aside with a note;
- **what it fits**: only valid physics ``apf`` trials of the independent visitor (``sfm`` /
  ``follower``); a study without them says what it holds instead;
- **one code**: every trial scored from one guide-sim (``code_version``, ``source_hash``),
  this one unless ``--allow-other-code``;
- **enough trials**: every cell has at least ``--min-trials`` valid trials (default
  :data:`MIN_TRIALS`) in every paper hall the study ran (a cell missing a hall, an
  interrupted study, would be scored on fewer halls than the others).
"""

from __future__ import annotations

import dataclasses
import re
from collections import Counter
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

from guide_sim.common.errors import GuideSimError
from guide_sim.common.package_data import SCENES_DIR
from guide_sim.common.provenance import file_sha256, package_version, source_hash
from guide_sim.study.grouping import sweep_cells
from guide_sim.study.paper_results import PAPER_SCENES
from guide_sim.study.records import TrialRecord
from guide_sim.study.schema import Problem
from guide_sim.study.store import TRIALS_FILE, scan_trials
from guide_sim.summary.results import WALL_CLOCK_FIELDS

PLANNER = "apf"
"""The only rows fitted: the paper's real-world APF row."""
VISITORS = ("sfm", "follower")
"""The independent visitor's names (guide_sim.trial.visitors)."""
MIN_TRIALS = 10
"""Fewest valid trials per cell and hall: below 10, the standard error of a success rate near
the paper's 0.92 (sqrt(p (1 - p) / n)) exceeds 0.08, most of the success tolerance (0.1),
and the paper's own rows have 13-14 subjects."""
SHOWN = 6
"""Line numbers shown per kind of damage (the count is always given)."""


@cache
def paper_halls() -> dict[str, str]:
    """scene_hash -> the paper's scene name, from the shipped scene files' bytes."""
    out = {}
    for name in PAPER_SCENES:
        h = file_sha256(SCENES_DIR / f"{name}.toml")
        if h is not None:
            out[h] = name
    return out


def _ranges(lines: list[int]) -> str:
    """``1-3, 7, 9`` (at most SHOWN runs, then ``...``)."""
    runs: list[list[int]] = []
    for n in sorted(lines):
        if runs and n == runs[-1][1] + 1:
            runs[-1][1] = n
        else:
            runs.append([n, n])
    text = ", ".join(f"{a}" if a == b else f"{a}-{b}" for a, b in runs[:SHOWN])
    return text + (", ..." if len(runs) > SHOWN else "")


def _kind(reason: str) -> str:
    """A reason with its numbers taken out: the kind of damage it is."""
    return re.sub(r"\d[\d,.]*", "#", reason)


def damage_report(problems: Iterable[Problem]) -> list[str]:
    """One phrase per kind of damage: ``lines 1-3, 7: not UTF-8 (...)``, most lines first."""
    kinds: dict[str, list[Problem]] = {}
    for p in problems:
        kinds.setdefault(_kind(p.reason), []).append(p)
    out = []
    for ps in sorted(kinds.values(), key=len, reverse=True):
        lines = [p.line for p in ps]
        word = "line" if len(lines) == 1 else f"{len(lines):,} lines"
        out.append(f"{word} {_ranges(lines)}: {ps[0].reason}")
    return out


@dataclass(frozen=True)
class CalibrationInput:
    """The trials calibrate scores, and what it set aside (notes for stderr)."""

    rows: tuple[TrialRecord, ...]
    notes: tuple[str, ...]


def _comparable(d: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in d.items() if k not in WALL_CLOCK_FIELDS}


def _code(r: TrialRecord) -> str:
    if r.code_version is None and r.source_hash is None:
        return "code unrecorded"
    return f"guide-sim {r.code_version}, source {r.source_hash}"


def _holdings(records: list[TrialRecord]) -> str:
    """What a study holds, for a refusal: ``mcts with the model visitor, physics: 20``."""
    c = Counter((r.planner, r.visitor, "kinematic" if r.kinematic else "physics")
                for r in records)
    return "; ".join(f"{p} with the {v} visitor, {k}: {n}" for (p, v, k), n in c.most_common(4))


def read_calibration(out_dir: str | Path, *, min_trials: int = MIN_TRIALS,
                     skip_damaged: bool = False, allow_other_code: bool = False
                     ) -> CalibrationInput:
    """The checked trials of the calibration study in ``out_dir`` (see the module's
    docstring); GuideSimError (one line) for every refusal."""
    path = Path(out_dir) / TRIALS_FILE
    if not path.exists():
        raise GuideSimError(f"{out_dir}: no {TRIALS_FILE} (run the calibration study first: "
                            "docs/visitors.md)")
    scan = scan_trials(path)
    notes: list[str] = []
    if scan.skipped:
        report = "; ".join(damage_report(scan.skipped))
        if not skip_damaged:
            raise GuideSimError(
                f"{path}: {len(scan.skipped):,} of its {scan.lines:,} lines are damaged "
                f"({report}); calibrate fits a whole study only: repair or remove them, "
                "or --skip-damaged")
        notes.append(f"{path}: skipped {len(scan.skipped):,} damaged lines ({report})")
    seen: dict[Any, tuple[int, dict[str, Any], TrialRecord]] = {}
    conflicts: list[str] = []
    repeats = 0
    for line, d in zip(scan.row_lines or range(1, len(scan.rows) + 1), scan.rows,
                       strict=False):
        record = TrialRecord.from_summary(d)
        if record.key in seen:
            first, other, _ = seen[record.key]
            if _comparable(other) != _comparable(d):
                conflicts.append(f"lines {first} and {line}")
            repeats += 1
            continue
        seen[record.key] = (line, d, record)
    if conflicts:
        raise GuideSimError(
            f"{path}: the same trial with different results on {'; '.join(conflicts[:SHOWN])}"
            f"{' and more' if len(conflicts) > SHOWN else ''} ({len(conflicts)} conflicting "
            "duplicates): calibrate cannot tell which to believe; remove the wrong lines")
    if repeats:
        notes.append(f"{path}: {repeats} identical duplicate lines counted once")
    records = [r for _, _, r in seen.values()]
    fitted = [r for r in records
              if r.planner == PLANNER and r.visitor in VISITORS and not r.kinematic]
    if not fitted:
        held = _holdings(records) or "no trial at all"
        raise GuideSimError(
            f"{path}: no physics {PLANNER} trials of the independent visitor (sfm / "
            f"follower) to calibrate on; it holds: {held} (run: guide-sim experiment "
            f"--planners {PLANNER} --visitor sfm --set KEY=V1,V2 ... --out {out_dir})")
    valid = [r for r in fitted if r.valid]
    if len(valid) < len(fitted):
        notes.append(f"{path}: {len(fitted) - len(valid)} invalid trials (valid: false) not "
                     "scored")
    if not valid:
        raise GuideSimError(f"{path}: all {len(fitted)} physics {PLANNER} trials of the "
                            "independent visitor are invalid (valid: false)")
    codes = Counter(_code(r) for r in valid)
    here = f"guide-sim {package_version()}, source {source_hash()}"
    if len(codes) > 1:
        shown = "; ".join(f"{c}: {n}" for c, n in codes.most_common(3))
        raise GuideSimError(f"{path}: its trials came from {len(codes)} versions of the code "
                            f"({shown}): the cells of one calibration must come from one")
    (code, _), = codes.items()
    if code != here and not allow_other_code:
        raise GuideSimError(f"{path}: its trials came from other code ({code}) than this "
                            f"guide-sim ({here}): the fit would be of that code; re-run the "
                            "study, or --allow-other-code")
    halls = paper_halls()
    by_name = {v: k for k, v in halls.items()}
    scored, other_halls = [], Counter()
    for r in valid:
        paper = halls.get(r.scene_hash or "")
        if paper is None:
            if r.scene in by_name:
                raise GuideSimError(
                    f"{path}: trials named {r.scene!r} ran a hall that is not the paper's "
                    f"{r.scene} (scene_hash {r.scene_hash or 'unrecorded'}; the shipped "
                    f"{r.scene}.toml's is {by_name[r.scene]}): calibrate scores the paper's "
                    "halls only, known by their content")
            other_halls[r.scene] += 1
            continue
        scored.append(dataclasses.replace(r, scene=paper) if r.scene != paper else r)
    if other_halls:
        names = ", ".join(f"{s} ({n})" for s, n in other_halls.most_common(4))
        if not scored:
            raise GuideSimError(f"{path}: none of its halls is one of the paper's "
                                f"({names}; known by content, the shipped scene files' "
                                "sha256): calibrate scores the paper's halls only")
        notes.append(f"{path}: trials of halls that are not the paper's not scored: {names}")
    halls_run = sorted({r.scene for r in scored})
    for cell in sweep_cells(scored):
        counts = Counter(r.scene for r in cell.rows)
        for scene in halls_run:
            n = counts.get(scene, 0)
            if n < min_trials:
                label = ", ".join(f"{k}={v}" for k, v in cell.values.items()) or "its one cell"
                raise GuideSimError(
                    f"{path}: {label} has {n} valid trial{'s' if n != 1 else ''} in {scene}, "
                    f"fewer than the minimum of {min_trials} per cell and hall (--min-trials; "
                    "run more seeds)")
    return CalibrationInput(tuple(scored), tuple(notes))

"""Calibration of the independent visitor against the paper's real-world APF rows only.

The paper's 14 subjects, led by an APF robot (leading only), give success 1.0 / 0.92 / 1.0,
context-ambiguity ratio 0.027 / 0.006 / 0.16 and t_dp 0.25 / 0.26 / 0.22 in scenes 1-3
(Tables IV-VI; guide_sim.study.paper_results.PAPER_REAL_WORLD). A calibration study is a
sweep of the visitor's free parameters over APF physics trials (docs/visitors.md gives the
command); :func:`calibrate` scores each of its cells against those rows and ranks them. Only
APF trials are read: the MCTS rows are what the calibrated visitor then predicts, never a
target.

Its inputs are checked first (guide_sim.study.calibration_inputs): the paper's halls known by
their content, damaged lines and conflicting duplicates refused, a minimum of trials per
cell.

**Score.** Per scene and metric, the cell's mean minus the paper's value over that metric's
tolerance (:data:`TOLERANCE`); the score is the root mean square of these over the paper's
scenes the cell ran and the three metrics: below 1, the cell is within tolerance on average.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from guide_sim.common.errors import GuideSimError
from guide_sim.study.calibration_inputs import MIN_TRIALS, PLANNER, read_calibration
from guide_sim.study.grouping import sweep_cells
from guide_sim.study.paper_results import PAPER_REAL_WORLD
from guide_sim.study.records import TrialRecord
from guide_sim.study.sweep import format_value

TOLERANCE = {"success": 0.1, "ambiguity_ratio": 0.03, "discomfort_personal_ratio": 0.08}
"""What counts as a fit per metric: the targets of the independent visitor's issue (ambiguity
+-0.03, t_dp +-0.08); success +-0.1, ours (one time-out in the paper's 13-14 trials per scene
is 0.07-0.08)."""

METRICS = tuple(TOLERANCE)


@dataclass(frozen=True)
class SceneFit:
    """One cell's trials in one scene against the paper's APF row.

    Attributes:
        scene: Our scene name.
        n: Valid trials.
        means: Metric -> the cell's mean (success: the rate).
        paper: Metric -> the paper's real-world APF value.
    """

    scene: str
    n: int
    means: dict[str, float]
    paper: dict[str, float]

    def error(self, metric: str) -> float:
        """(ours - paper) / tolerance."""
        return (self.means[metric] - self.paper[metric]) / TOLERANCE[metric]


@dataclass(frozen=True)
class CellFit:
    """One configuration of the calibration study.

    Attributes:
        values: Factor key -> value (the keys the cells differ in).
        digest: Its configuration digest.
        scenes: Its fit per scene of the paper.
        score: RMS of the normalised errors (lower is better).
    """

    values: dict[str, Any]
    digest: str | None
    scenes: tuple[SceneFit, ...]
    score: float

    @property
    def within(self) -> bool:
        """Every metric of every scene within its tolerance."""
        return all(abs(s.error(m)) <= 1.0 for s in self.scenes for m in METRICS)

    def set_flags(self) -> str:
        """The ``--set`` flags that reproduce this cell."""
        return " ".join(f"--set {k}={format_value(v)}" for k, v in self.values.items())


def _mean(rows: Sequence[TrialRecord], metric: str) -> float:
    if metric == "success":
        return sum(r.success for r in rows) / len(rows)
    vals = [r.value(metric) for r in rows]
    nums = [float(v) for v in vals if v is not None]
    return sum(nums) / len(nums) if nums else math.nan


def score_rows(rows: Sequence[TrialRecord]) -> list[CellFit]:
    """Every configuration of ``rows`` (APF physics trials of the independent visitor) scored
    against the paper's real-world APF rows, best first."""
    fits = []
    for cell in sweep_cells(rows):
        scenes = []
        for scene in sorted({r.scene for r in cell.rows}):
            if scene not in PAPER_REAL_WORLD["success"][PLANNER]:
                continue
            sr = [r for r in cell.rows if r.scene == scene]
            scenes.append(SceneFit(scene, len(sr), {m: _mean(sr, m) for m in METRICS},
                                   {m: PAPER_REAL_WORLD[m][PLANNER][scene] for m in METRICS}))
        if not scenes:
            continue
        errors = [s.error(m) for s in scenes for m in METRICS]
        score = math.sqrt(sum(e * e for e in errors) / len(errors)) if all(
            math.isfinite(e) for e in errors) else math.inf
        fits.append(CellFit(cell.values, cell.digest, tuple(scenes), score))
    return sorted(fits, key=lambda f: f.score)


def calibrate(out_dir: str | Path, *, min_trials: int = MIN_TRIALS, skip_damaged: bool = False,
              allow_other_code: bool = False) -> list[CellFit]:
    """Score the calibration study in ``out_dir`` (its trials.jsonl): only its valid APF
    physics trials of the independent visitor in the paper's halls, checked first
    (guide_sim.study.calibration_inputs: GuideSimError for damage, conflicting duplicates,
    other halls under the paper's names, other code, too few trials per cell)."""
    return calibrate_study(out_dir, min_trials=min_trials, skip_damaged=skip_damaged,
                           allow_other_code=allow_other_code)[0]


def calibrate_study(out_dir: str | Path, *, min_trials: int = MIN_TRIALS,
                    skip_damaged: bool = False, allow_other_code: bool = False
                    ) -> tuple[list[CellFit], tuple[str, ...]]:
    """:func:`calibrate`, and the notes on what was set aside (for stderr)."""
    checked = read_calibration(out_dir, min_trials=min_trials, skip_damaged=skip_damaged,
                               allow_other_code=allow_other_code)
    fits = score_rows(list(checked.rows))
    if not fits:
        raise GuideSimError(
            f"{out_dir}: no valid physics {PLANNER} trials of the independent visitor in the "
            f"paper's scenes (run: guide-sim experiment --planners {PLANNER} --visitor sfm "
            f"--set KEY=V1,V2 ... --out {out_dir})")
    return fits, checked.notes


def fits_markdown(fits: Sequence[CellFit], limit: int | None = None) -> str:
    """The ranking as a markdown table: the cell, per scene success / ambiguity / t_dp, the
    score; the paper's row first."""
    scenes = sorted({s.scene for f in fits for s in f.scenes})
    head = " | ".join(f"{s} success | {s} ambiguity | {s} t_dp" for s in scenes)
    lines = [f"| rank | configuration | {head} | n | score |",
             "|" + "---|" * (4 + 3 * len(scenes))]
    paper = " | ".join(f"{PAPER_REAL_WORLD[m][PLANNER][s]:g}" for s in scenes for m in METRICS)
    lines.append(f"| | paper, real world, APF | {paper} | 13-14 | |")
    for i, f in enumerate(fits[:limit] if limit else fits, 1):
        by = {s.scene: s for s in f.scenes}
        cells = " | ".join(
            f"{by[s].means[m]:.3f}" if s in by else "-" for s in scenes for m in METRICS)
        n = min(s.n for s in f.scenes)
        label = ", ".join(f"{k}={format_value(v)}" for k, v in f.values.items()) or "(one)"
        lines.append(f"| {i} | {label} | {cells} | {n} | {f.score:.2f} |")
    return "\n".join(lines)


def fits_json(fits: Sequence[CellFit]) -> list[dict[str, Any]]:
    """The ranking as plain values (``--json``)."""
    return [{"values": f.values, "config_digest": f.digest,
             "score": f.score if math.isfinite(f.score) else None,
             "within_tolerance": f.within, "set": f.set_flags(),
             "scenes": {s.scene: {"n": s.n, "means": s.means, "paper": s.paper}
                        for s in f.scenes}} for f in fits]

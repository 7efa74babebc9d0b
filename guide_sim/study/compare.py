"""Two studies of the same trials, compared seed by seed: what a change of code moved.

A change that moves results says which trials moved and by how much (the design's rule).
``compare BEFORE AFTER`` pairs the valid trials of two studies by who they are (visitor,
plant, scene, guide, seed and the values of each study's sweep factors; the configuration
digest is left out, so a key added between the two versions does not unpair them), and gives,
per guide pooled over scenes and per scene, how many paired trials moved and the paired
difference (after - before) of the paper's metrics with a bootstrap interval
(guide_sim.study.statistics.bootstrap_mean_ci), and the contact onsets before and after.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from guide_sim.common.errors import GuideSimError
from guide_sim.study.grouping import planner_order, sweep_cells
from guide_sim.study.records import CONTACT_METRICS, PAPER_METRICS, TrialRecord, read_study
from guide_sim.study.statistics import bootstrap_mean_ci
from guide_sim.study.store import TRIALS_FILE

DIFF_METRICS = ("success", "ambiguity_ratio", "discomfort_personal_ratio")
"""The paired differences shown: the paper's success, ambiguity and t_dp."""
ONSET_METRICS = tuple(m for m in CONTACT_METRICS if m.startswith("collisions."))
"""Contact onsets summed per group, before and after."""
MOVE_FIELDS = ("success", "arrival_time", "duration", "decisions")
"""Besides every metric both record, the fields whose change makes a paired trial 'moved'."""

PairKey = tuple[str, bool, str, str, int, tuple[tuple[str, str], ...]]


@dataclass(frozen=True)
class PairedGroup:
    """The paired trials of one guide (pooled over scenes, ``scene`` None) or one scene.

    Attributes:
        diffs: metric -> (mean, low, high) of after - before over the pairs; None where no
            pair has the metric on both sides.
        onsets: contact metric -> (sum before, sum after).
    """

    visitor: str
    kinematic: bool
    planner: str
    scene: str | None
    n: int
    moved: int
    diffs: Mapping[str, tuple[float, float, float] | None]
    onsets: Mapping[str, tuple[int, int]]


def _pair_keys(records: Sequence[TrialRecord]) -> dict[PairKey, TrialRecord]:
    """Each valid trial by its identity within its study: the factors are the configuration
    keys whose values differ among the study's own trials of a setting."""
    out: dict[PairKey, TrialRecord] = {}
    by_setting: dict[tuple[str, bool], list[TrialRecord]] = {}
    for r in records:
        by_setting.setdefault((r.visitor, r.kinematic), []).append(r)
    for (visitor, kinematic), rows in by_setting.items():
        for cell in sweep_cells(rows):
            factors = tuple(sorted((k, repr(v)) for k, v in cell.values.items()))
            for r in cell.rows:
                out[(visitor, kinematic, r.scene, r.planner, r.seed, factors)] = r
    return out


def _moved(a: TrialRecord, b: TrialRecord) -> bool:
    """Whether a paired trial moved: a field or a metric that both sides record differs (a
    metric one version does not record yet is no move)."""
    return (any(getattr(a, f) != getattr(b, f) for f in MOVE_FIELDS)
            or any(x is not None and b.metrics[m] is not None and x != b.metrics[m]
                   for m, x in a.metrics.items()))


def _diff(pairs: Sequence[tuple[TrialRecord, TrialRecord]], metric: str
          ) -> tuple[float, float, float] | None:
    d = [(y.value(metric) - x.value(metric)) for x, y in pairs
         if x.value(metric) is not None and y.value(metric) is not None]
    if not d:
        return None
    lo, hi = bootstrap_mean_ci(d)
    return float(np.mean(d)), lo, hi


def _onsets(pairs: Sequence[tuple[TrialRecord, TrialRecord]], metric: str) -> tuple[int, int]:
    return (int(sum(x.value(metric) or 0 for x, _ in pairs)),
            int(sum(y.value(metric) or 0 for _, y in pairs)))


def _group(key: tuple[str, bool, str, str | None],
           pairs: Sequence[tuple[TrialRecord, TrialRecord]]) -> PairedGroup:
    visitor, kinematic, planner, scene = key
    return PairedGroup(visitor, kinematic, planner, scene, len(pairs),
                       sum(_moved(x, y) for x, y in pairs),
                       {m: _diff(pairs, m) for m in DIFF_METRICS},
                       {m: _onsets(pairs, m) for m in ONSET_METRICS})


def _valid(out: Path) -> list[TrialRecord]:
    if not (out / TRIALS_FILE).is_file():
        raise GuideSimError(f"{out}: no {TRIALS_FILE} (not a study directory)")
    return read_study(out).valid


def compare_studies(before: str | Path, after: str | Path) -> list[PairedGroup]:
    """The paired groups of two study directories, per guide pooled over scenes then per
    scene (GuideSimError if either is not a study or no trial pairs up)."""
    a, b = _pair_keys(_valid(Path(before))), _pair_keys(_valid(Path(after)))
    common = sorted(set(a) & set(b), key=repr)
    if not common:
        raise GuideSimError(f"{before}, {after}: no trial of one study pairs up with a trial "
                            "of the other (same visitor, plant, scene, guide, seed and "
                            "sweep factors)")
    grouped: dict[tuple[str, bool, str, str | None], list[tuple[TrialRecord, TrialRecord]]] = {}
    for k in common:
        visitor, kinematic, scene, planner = k[0], k[1], k[2], k[3]
        for g in ((visitor, kinematic, planner, None), (visitor, kinematic, planner, scene)):
            grouped.setdefault(g, []).append((a[k], b[k]))
    order = planner_order({g[2] for g in grouped})
    keys = sorted(grouped, key=lambda g: (g[0], g[1], order.index(g[2]), g[3] is not None,
                                          g[3] or ""))
    return [_group(g, grouped[g]) for g in keys]


def _cell(v: tuple[float, float, float] | None) -> str:
    return "-" if v is None else f"{v[0]:+.3f} [{v[1]:+.3f}, {v[2]:+.3f}]"


def format_markdown(groups: Iterable[PairedGroup]) -> str:
    """A markdown table of the paired groups (one row each)."""
    head = (["visitor", "plant", "guide", "scene", "pairs", "moved"]
            + [f"{PAPER_METRICS[m]} (after - before)" for m in DIFF_METRICS]
            + ["contact onsets (before -> after)"])
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for g in groups:
        onsets = ", ".join(f"{CONTACT_METRICS[m]} {x} -> {y}" for m, (x, y) in g.onsets.items()
                           if x or y) or "none"
        row = [g.visitor, "kinematic" if g.kinematic else "physics", g.planner,
               g.scene or "all", str(g.n), str(g.moved),
               *(_cell(g.diffs[m]) for m in DIFF_METRICS), onsets]
        lines.append("| " + " | ".join(row) + " |")
    return "\n".join(lines) + "\n"


def as_json(groups: Iterable[PairedGroup]) -> list[dict[str, Any]]:
    """The paired groups as JSON-ready dicts."""
    return [{"visitor": g.visitor, "kinematic": g.kinematic, "planner": g.planner,
             "scene": g.scene, "pairs": g.n, "moved": g.moved,
             "diffs": {m: (None if v is None else dict(zip(("mean", "low", "high"), v,
                                                           strict=True)))
                       for m, v in g.diffs.items()},
             "onsets": {m: {"before": x, "after": y} for m, (x, y) in g.onsets.items()}}
            for g in groups]

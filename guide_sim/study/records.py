"""The report's reading of a study: one typed, frozen record per line of DIR/trials.jsonl.

Every line is checked against the summary schema first (guide_sim.study.store.scan_trials);
lines that fail are skipped and named. A duplicate line (never written by ``experiment``)
counts once. Trials recorded as invalid (``valid: false``) are kept apart from the valid ones.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from guide_sim.study.schema import Problem, is_valid_trial
from guide_sim.study.store import (
    TRIALS_FILE,
    TrialKey,
    row_trajectory_name,
    scan_trials,
    setting_tag,
    summary_key,
)
from guide_sim.summary.fields import Table
from guide_sim.summary.text import report_columns, sweep_columns

PAPER_METRICS = report_columns(Table.PAPER)
"""The paper's metrics (success, ambiguity, discomfort t_di / t_dp): summary key -> label."""
SOCIAL_METRICS = report_columns(Table.SOCIAL)
"""The community's social-navigation metrics (docs/metrics.md): summary key (dotted for an
object's value) -> label. Means over the trials that have a value: path efficiency is defined
for trials where the visitor arrived, the time to collision where the bodies were ever on a
collision course."""
CONTACT_METRICS = report_columns(Table.CONTACTS)
"""Contact onsets per trial (``collisions``)."""
COST_METRICS = report_columns(Table.COST)
"""The paper's cost (eq. 1-10) of the visitor's real walk (``guide_cost``)."""
SWEEP_METRICS = sweep_columns()
"""The metrics of a sweep's per-factor tables and figures."""
REPORTED = (*PAPER_METRICS, *SOCIAL_METRICS, *CONTACT_METRICS, *COST_METRICS)
"""Every metric a record holds a value of."""

UNRECORDED = "unrecorded"
"""How the report shows a provenance field that a line predates."""


@dataclass(frozen=True, order=True)
class Setting:
    """Who the visitor is and whether physics ran: the report writes one part per setting."""

    visitor: str
    kinematic: bool

    @property
    def tag(self) -> str:
        """The file-name tag of its figures (empty for the default setting)."""
        return setting_tag(self.visitor, self.kinematic)

    @property
    def title(self) -> str:
        plant = "kinematic (planner-level, no physics)" if self.kinematic else "physics (MuJoCo)"
        return f"visitor = {self.visitor}, {plant}"


def _value(d: Mapping[str, Any], metric: str) -> float | None:
    """A line's value of a (dotted) metric; None where it has none (an older summary, a path
    efficiency without arrival, no collision course, no contacts recorded); success as 0 / 1."""
    v: Any = d
    for part in metric.split("."):
        if not isinstance(v, dict) or v.get(part) is None:
            return None
        v = v[part]
    return float(bool(v)) if metric == "success" else float(v)


def _flatten(d: Mapping[str, Any], prefix: str = "") -> dict[str, Any]:
    out: dict[str, Any] = {}
    for k, v in d.items():
        if isinstance(v, dict):
            out |= _flatten(v, f"{prefix}{k}.")
        else:
            out[f"{prefix}{k}"] = tuple(v) if isinstance(v, list) else v
    return out


@dataclass(frozen=True)
class TrialRecord:
    """One trial as the report reads it from a schema-checked line of trials.jsonl.

    Attributes:
        config_digest: None on lines written before configurations were recorded.
        metrics: Every reported metric (REPORTED, dotted keys) -> value, None where the line
            has none; success as 0 / 1.
        time_capped_decisions: 0 on lines written before it was counted.
        code_version, source_hash, scene_hash: the provenance, None where not recorded.
        config: The recorded configuration flattened to dotted keys (lists as tuples), None
            on lines without one.
        trajectory_file: The trial's file name inside DIR/trajectories.
    """

    scene: str
    planner: str
    seed: int
    visitor: str
    kinematic: bool
    config_digest: str | None
    success: bool
    arrival_time: float | None
    duration: float
    decisions: int
    time_capped_decisions: int
    behavior_time: Mapping[str, float]
    metrics: Mapping[str, float | None]
    valid: bool
    invalid_reason: str | None
    code_version: str | None
    source_hash: str | None
    scene_hash: str | None
    config: Mapping[str, Any] | None
    trajectory_file: str

    @classmethod
    def from_summary(cls, d: Mapping[str, Any]) -> TrialRecord:
        """The record of a summary that passed the schema (guide_sim.study.schema)."""
        config = d.get("config")
        return cls(
            scene=d["scene"], planner=d["planner"], seed=int(d["seed"]), visitor=d["visitor"],
            kinematic=bool(d["kinematic"]), config_digest=d.get("config_digest"),
            success=bool(d["success"]), arrival_time=d["arrival_time"],
            duration=float(d["duration"]), decisions=int(d["decisions"]),
            time_capped_decisions=int(d.get("time_capped_decisions", 0)),
            behavior_time=dict(d["behavior_time"]),
            metrics={m: _value(d, m) for m in REPORTED},
            valid=is_valid_trial(dict(d)), invalid_reason=d.get("invalid_reason"),
            code_version=d.get("code_version"), source_hash=d.get("source_hash"),
            scene_hash=d.get("scene_hash"),
            config=_flatten(config) if isinstance(config, dict) else None,
            trajectory_file=row_trajectory_name(dict(d)))

    @property
    def key(self) -> TrialKey:
        """The trial's identity (scene, planner, seed, visitor, kinematic, config digest)."""
        return summary_key({"scene": self.scene, "planner": self.planner, "seed": self.seed,
                            "visitor": self.visitor, "kinematic": self.kinematic,
                            "config_digest": self.config_digest})

    @property
    def setting(self) -> Setting:
        return Setting(self.visitor, self.kinematic)

    def value(self, metric: str) -> float | None:
        """Its value of a reported metric (REPORTED), None where it has none."""
        return self.metrics[metric]

    def recorded(self, name: str) -> str:
        """A provenance field as the report shows it."""
        v = getattr(self, name)
        return UNRECORDED if v is None else str(v)


@dataclass(frozen=True)
class StudyTrials:
    """A study's trials.jsonl as the report reads it.

    Attributes:
        trials: Every distinct trial, valid or not, in file order.
        skipped: The lines that are not a valid summary, with why.
        duplicates: Lines that repeat a trial already read (the first counts).
    """

    trials: tuple[TrialRecord, ...]
    skipped: tuple[Problem, ...]
    duplicates: int

    @property
    def valid(self) -> list[TrialRecord]:
        return [r for r in self.trials if r.valid]

    @property
    def invalid(self) -> list[TrialRecord]:
        return [r for r in self.trials if not r.valid]


def read_study(out: Path) -> StudyTrials:
    """Read and check DIR/trials.jsonl (GuideSimError if it cannot be read)."""
    scan = scan_trials(out / TRIALS_FILE)
    unique: dict[TrialKey, TrialRecord] = {}
    for d in scan.rows:
        record = TrialRecord.from_summary(d)
        unique.setdefault(record.key, record)
    return StudyTrials(tuple(unique.values()), tuple(scan.skipped),
                       len(scan.rows) - len(unique))

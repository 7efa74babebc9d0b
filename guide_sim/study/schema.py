"""The schema of a trial summary (one line of trials.jsonl): every key's type and range.

``report`` checks every line against it and skips (and names) the lines that fail, so that a
damaged or hand-edited trials.jsonl cannot put impossible values into the tables; ``experiment``
refuses to resume into a file with such lines. The checks are the summary fields' own
declarations (guide_sim.summary.results.SUMMARY_FIELDS): the keys written since the first study
are required, the keys added since are checked when present (lines of older versions lack
them), null only where the field declares when it is null. Unknown keys are allowed (a newer
writer may add some).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from guide_sim.summary.fields import NAME, FieldSpec, show
from guide_sim.summary.results import SUMMARY_FIELDS

__all__ = ["NAME", "OPTIONAL", "REQUIRED", "Problem", "check_summary", "is_valid_trial"]

REQUIRED: dict[str, FieldSpec] = {f.name: f for f in SUMMARY_FIELDS if f.required}
"""Keys every summary has had since the first study (the contract's list)."""

OPTIONAL: dict[str, FieldSpec] = {f.name: f for f in SUMMARY_FIELDS if not f.required}
"""Keys added since; checked when present."""

ORDERED_RATIOS = (
    ("discomfort_intimate_ratio", "discomfort_personal_ratio", "d_i < d_p"),
    ("discomfort_personal_ratio", "social_space_ratio", "d_p < d_social"),
)
"""Cumulative ratios (d_i < d_p < d_social): the first of each pair cannot exceed the second."""


@dataclass(frozen=True)
class Problem:
    """Why a line of trials.jsonl is not a usable trial summary."""

    line: int
    reason: str

    def __str__(self) -> str:
        return f"line {self.line}: {self.reason}"


def check_summary(d: Any) -> str | None:
    """None for a valid summary, else the first problem ("key: what is wrong")."""
    if not isinstance(d, dict):
        return f"expected a JSON object, got {show(d)}"
    for key, spec in REQUIRED.items():
        if key not in d:
            return f"{key}: missing"
        problem = spec.check(d[key])
        if problem:
            return f"{key}: {problem}"
    for key, spec in OPTIONAL.items():
        if key in d:
            problem = spec.check(d[key])
            if problem:
                return f"{key}: {problem}"
    for low, high, why in ORDERED_RATIOS:
        if low in d and high in d and d[low] > d[high]:
            return f"{low} exceeds {high} ({why})"
    return None


def is_valid_trial(d: dict[str, Any]) -> bool:
    """A trial that ran as intended (a physics trial that went unstable is recorded with
    ``valid: false``); summaries without the key are valid."""
    return d.get("valid", True) is not False

"""The summary fields' declarations as text: the report's column labels and docs/summary.md.

Both are generated from :data:`guide_sim.summary.results.SUMMARY_FIELDS`, with the defaults the
declarations name (``{c.metrics.d_social:g}``) filled in from the default configuration. After
adding or changing a field, run ``python -m guide_sim.summary.text > docs/summary.md``
(the test suite fails while the page is stale).
"""

from __future__ import annotations

import json
import sys
import textwrap
from typing import Any

from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.summary.fields import FieldSpec, Mapping, Section, Table
from guide_sim.summary.results import SUMMARY_FIELDS, WALL_CLOCK_FIELDS

EXAMPLE: dict[str, Any] = {
    "ambiguity_ratio": 0.0, "arrival_time": 14.679999999999776, "behavior_time": {'leading':
    10.68, 'pointing': 4.0}, "bystander_intrusions": None, "bystander_personal_ratio": None,
    "bystanders": 0, "code_version": '0.1.0', "collisions": {'robot_human': 0,
    'robot_into_visitor': 0, 'robot_obstacle': 0, 'visitor_into_robot': 0}, "config_digest":
    '775d174300f2606d', "decisions": 15, "discomfort_intimate_ratio": 0.0,
    "discomfort_personal_ratio": 0.3337874659400545, "duration": 14.68, "gesture_onset_s":
    None, "group_size": 1, "group_spread_m": None, "guide_cost": {'affordance': 0.0,
    'distance': 24.98827700221646, 'final': 3.2498827700221646, 'time': 3.0},
    "invalid_reason": None, "kinematic": True, "last_arrival_time": None,
    "longest_standstill_s": 0.0, "mcts_iterations": 300.0, "mean_distance":
    1.4122892476735105, "member_ambiguity_ratio": None, "member_discomfort_personal_ratio":
    None, "member_samples": None, "members_arrived": None, "members_left_behind": None,
    "min_bystander_distance": None, "min_distance": 0.9487481165555278,
    "min_member_distance": None, "min_separation_m": 0.34874811655552784,
    "min_time_to_collision": 0.9258677244112861, "path_efficiency": 0.8687924283630105,
    "path_length": {'robot': 13.097785368111378, 'visitor': 14.247945606098892},
    "plan_latency_ms": {'mean': 8.349714867411725, 'p95': 15.02612710210087}, "planner":
    'mcts', "pointing_error_deg": None, "pointing_within_5deg": None, "protective_stops": 0,
    "robot_jerk": {'max': 93.97683215838771, 'mean': 4.096241771112122}, "scene": 'scene1',
    "scene_hash": 'cd61f0850b4e7c61', "seed": 0, "sim_time": 14.679999999999776,
    "social_space_ratio": 1.0, "source_hash": '672d9dcb75bd8a23', "stalled_time": 2.04,
    "success": True, "time_capped_decisions": 0, "time_limit": 90.0, "time_not_moving": 0.0,
    "utterances": 3, "valid": True, "visitor": 'model', "visitor_lost_ratio": 0.0,
    "visitor_sample": None, "visitor_tracking_m": None, "visitor_type_belief": None,
    "wall_time": 0.2682639629965706, "worst_ambiguity_ratio": None,
    "worst_discomfort_personal_ratio": None,
}
"""What `guide-sim run scene1 --kinematic --summary s.json` wrote, without ``config``."""


def fill(text: str) -> str:
    """A declaration's text with the configuration defaults it names filled in."""
    return text.format(c=DEFAULT_CONFIG)


def column_label(spec: FieldSpec, label: str) -> str:
    """A report column's label: its text, then the field's unit in brackets."""
    return fill(label) + (f" [{spec.unit}]" if spec.unit else "")


def report_columns(table: Table, *, sweep: bool = False) -> dict[str, str]:
    """The columns of one of the report's tables: summary key (dotted for an object's
    value) -> label, in declaration order; with ``sweep``, those a sweep also shows."""
    return {key: column_label(f, col.label) for f in SUMMARY_FIELDS for key, col in f.columns()
            if col.table is table and (col.sweep or not sweep)}


def sweep_columns() -> dict[str, str]:
    """The columns of a sweep's per-factor tables and figures, table by table."""
    return {k: v for table in Table for k, v in report_columns(table, sweep=True).items()}


def _type(f: FieldSpec) -> str:
    v = f.value
    if isinstance(v, Mapping):
        keys = ", ".join(f"`{p.key}`" for p in v.parts)
        text = (f"object {{{keys}}}, values: {v.values.doc}" if v.parts
                else f"object {{{v.key_doc}: {v.values.doc}}}")
    else:
        text = v.doc
    return text + (", or null" if f.nullable else "")


def _meaning(f: FieldSpec) -> str:
    text = ("*wall-clock* " if f.wall_clock else "") + fill(f.meaning)
    parts = [f"`{p.key}` {fill(p.meaning)}" for p in f.parts if p.meaning]
    return text + ("; " + ", ".join(parts) if parts else "")


def _cell(text: str) -> str:
    return text.replace("|", "\\|")


def field_rows(section: Section) -> list[str]:
    """The markdown table of one section's fields."""
    rows = ["| field | type | unit | meaning | `null` when |", "|---|---|---|---|---|"]
    for f in SUMMARY_FIELDS:
        if f.section is section:
            rows.append(f"| `{f.name}` | {_cell(_type(f))} | {f.unit} | {_cell(_meaning(f))} | "
                        f"{_cell(fill(f.null_when or ''))} |")
    return rows


def column_rows() -> list[str]:
    """The markdown table of the report's columns and the fields they come from."""
    rows = ["| table of tables.md | column | field | in a sweep's tables |", "|---|---|---|---|"]
    for table in Table:
        sweep = report_columns(table, sweep=True)
        for key, label in report_columns(table).items():
            rows.append(f"| {table.value} | {label} | `{key}` | {'yes' if key in sweep else ''} |")
    return rows


def _para(text: str) -> str:
    """A paragraph wrapped at 100 columns (never inside a word or a `code` span's hyphen)."""
    return textwrap.fill(text, 100, break_long_words=False, break_on_hyphens=False)


def _names(fields: list[FieldSpec]) -> str:
    return ", ".join(f"`{f.name}`" for f in fields)


def summary_markdown() -> str:
    """The whole of docs/summary.md."""
    c = DEFAULT_CONFIG
    required = [f for f in SUMMARY_FIELDS if f.required]
    nullable = [f for f in SUMMARY_FIELDS if f.nullable]
    wall = [f for f in SUMMARY_FIELDS if f.name in WALL_CLOCK_FIELDS]
    md = ["# Trial summary (JSON)", "", _para(
        "Every trial produces one summary: the file of `guide-sim run ... --summary F.json`, "
        "and one line of a study's `trials.jsonl` (`guide-sim experiment`). It is one JSON "
        "object on one line, keys sorted, never `NaN` or `Infinity` (a value that cannot be "
        "measured is `null`, and the tables below say when). The field names are a contract: "
        "fields may be added, existing ones keep their name, type and meaning."), "",
        "Metric definitions: [docs/metrics.md](metrics.md).", "", _para(
        "This file is generated from the fields' declarations (`TrialSummary` in "
        "`guide_sim/summary/results.py`): after adding or changing a field, run "
        "`python -m guide_sim.summary.text > docs/summary.md` (the test suite fails "
        "while a field is missing or stale)."), "",
        "## Reproducibility", "", _para(
        "The same scene file, planner, visitor, setting (`kinematic`), configuration and seed "
        "give the same summary, bit for bit (same code and dependencies), apart from the "
        f"fields that measure wall-clock time: {_names(wall)} (`WALL_CLOCK_FIELDS` in "
        "`guide_sim/summary/results.py`). One more caveat: a decision whose search hits its "
        f"time cap ({c.planner.time_budget:g} s) before its iteration budget "
        f"({c.planner.iterations}) depends on the machine's load; `time_capped_decisions` "
        "counts them, and with 0 the seed alone fixes the trial."), "",
        "## Fields", "", _para(
        "Times are simulated time unless marked *wall-clock*. A trial ends when the visitor "
        "arrives, at the scene's time limit, or where its physics diverged (an invalid "
        "trial); the robot and visitor positions are sampled every control period "
        f"({c.execution.control_dt:g} s), and each sample stands for one period. Distances "
        "are planar, between the base centres of visitor and robot."), ""]
    for section in Section:
        md += [f"### {section.value}", "", *field_rows(section), ""]
    md += [_para(
        "A trial whose physics diverged in its first control period has no sample: it is "
        "`valid: false`, its `min_distance` and `mean_distance` are null, its ratios, times "
        "and path lengths 0."), "",
        "## Checks", "", _para(
        "`guide-sim report` and `guide-sim experiment` check every line against these "
        "declarations (`guide_sim/study/schema.py`): the type and range of the type column, "
        "null only where the last column says when, and the cumulative ratios "
        "`discomfort_intimate_ratio` <= `discomfort_personal_ratio` <= `social_space_ratio`. "
        f"The keys written since the first study are required: {_names(required)}. The "
        "others are checked when present (summaries of older versions lack them). Unknown "
        f"keys are allowed. The fields that may be null: {_names(nullable)}."), "",
        "## The report's columns", "", _para(
        "A study's `tables.md` and figures (`guide-sim report`, docs/study.md) label the "
        "metrics they take from the summary so (an object's values named with a dot):"), "",
        *column_rows(), "",
        "## Example", "", _para(
        "`guide-sim run scene1 --kinematic --summary s.json` wrote (indented here; `config`, "
        "the whole configuration, left out; `wall_time` and `plan_latency_ms` differ from run "
        "to run, `source_hash` with the code, the others only when the code changes the "
        "result):"), "",
        "```json", json.dumps(EXAMPLE, sort_keys=True, indent=1), "```", ""]
    return "\n".join(md)


if __name__ == "__main__":
    from guide_sim.common.streams import module_main

    sys.exit(module_main("python -m guide_sim.summary.text",
                         "it prints docs/summary.md",
                         lambda: sys.stdout.write(summary_markdown())))

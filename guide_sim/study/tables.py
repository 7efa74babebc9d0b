"""The markdown of a study's tables.md: Tables I-III beside the paper's numbers, paired
differences, arrival and behaviors, the social-navigation, contact and cost tables, a sweep's
per-factor tables, the invalid trials, the skipped lines, the provenance and the cited results.

Each function returns lines; guide_sim.study.report puts them together. Rows come sorted from
the statistics (guide_sim.study.statistics), so the same trials give the same text.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Mapping, Sequence

from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.study.grouping import SweepCell, by_scene_planner
from guide_sim.study.paper_results import (
    PAPER_LABELS,
    PAPER_REAL_WORLD,
    PAPER_SCENES,
    PAPER_SIMULATION,
    PAPER_TABLES,
)
from guide_sim.study.records import (
    CONTACT_METRICS,
    COST_METRICS,
    PAPER_METRICS,
    SOCIAL_METRICS,
    SWEEP_METRICS,
    Setting,
    StudyTrials,
    TrialRecord,
)
from guide_sim.study.schema import Problem
from guide_sim.study.statistics import (
    BASELINE,
    BOOTSTRAP_RESAMPLES,
    BOOTSTRAP_SEED,
    CONFIDENCE,
    NAMED_PAIRS,
    VARIANT_BASELINE,
    CellStats,
    Estimate,
    FactorPoint,
    PairedDiff,
    capped_share,
    estimate_of,
)
from guide_sim.study.store import TRIALS_FILE
from guide_sim.study.sweep import format_value

RATIO_DIGITS = 4
"""Decimals for ratios in tables.md (the paper prints values down to 0.0060)."""


def _f(x: float | None, digits: int = 3) -> str:
    return "-" if x is None else f"{x:.{digits}f}"


def _ci(e: Estimate, digits: int = 3) -> str:
    return f"[{e.low:.{digits}f}, {e.high:.{digits}f}]"


def _g(x: float | None) -> str:
    return "-" if x is None else f"{x:.4g}"


def _est(e: Estimate | None, n: int | None = None, of: int | None = None) -> str:
    """``mean [low, high]``, with ``(n=k)`` when only k of the cell's trials have a value."""
    if e is None:
        return "-"
    text = f"{_g(e.value)} [{_g(e.low)}, {_g(e.high)}]"
    return text + (f" (n={n})" if n is not None and of is not None and n != of else "")


def _paper(metric: str, planner: str, scene: str) -> str:
    """The paper's simulation and real-world values of a cell, as two table cells."""
    return " | ".join("-" if v is None else f"{v:g}"
                      for v in (t[metric].get(planner, {}).get(scene)
                                for t in (PAPER_SIMULATION, PAPER_REAL_WORLD)))


def header(name: str, study: StudyTrials, warnings: Sequence[str]) -> list[str]:
    """The title, the provenance warnings and what the numbers are computed from."""
    valid, invalid, skipped = len(study.valid), len(study.invalid), len(study.skipped)
    return [f"# guide-sim study: {name}", "", *warnings,
            f"Computed from `{TRIALS_FILE}` ({valid} valid trials"
            + (f"; {invalid} invalid trials excluded" if invalid else "")
            + (f"; {skipped} lines skipped" if skipped else "")
            + (f"; {study.duplicates} duplicate lines ignored" if study.duplicates else "")
            + "). "
            f"Success rates with {CONFIDENCE:.0%} Wilson score intervals; ratios and paired "
            f"differences as means with {CONFIDENCE:.0%} percentile bootstrap intervals "
            f"({BOOTSTRAP_RESAMPLES} resamples, seed {BOOTSTRAP_SEED}). Trial i uses seed i "
            "for every planner, so differences are paired by seed. Ratios are fractions of "
            "the trial's time (a trial ends at arrival or the time limit).", ""]


def group_tables(heading: str, cells: Sequence[CellStats],
                 diffs: Sequence[PairedDiff]) -> list[str]:
    """The markdown of one setting (or sweep configuration) under ``## Setting: heading``:
    Tables I-III, paired differences, arrival and behaviors."""
    r = RATIO_DIGITS
    m = DEFAULT_CONFIG.metrics
    md = [f"## Setting: {heading}", ""]
    md += ["### Table I: overall guide success rate (95% Wilson interval)", "",
           "| scene | planner | n | successes | rate | 95% CI | paper sim | paper real |",
           "|---|---|---|---|---|---|---|---|"]
    for c in cells:
        e = c.estimates["success"]
        md.append(f"| {c.scene} | {c.planner} | {c.n} | {c.successes}/{c.n} | {_f(e.value)} | "
                  f"{_ci(e)} | {_paper('success', c.planner, c.scene)} |")
    md += ["", "### Table II: context-ambiguity disturbed time ratio "
           "(mean, 95% bootstrap interval)", "",
           "| scene | planner | n | mean | 95% CI | paper sim | paper real |",
           "|---|---|---|---|---|---|---|"]
    for c in cells:
        e = c.estimates["ambiguity_ratio"]
        md.append(f"| {c.scene} | {c.planner} | {c.n} | {_f(e.value, r)} | {_ci(e, r)} | "
                  f"{_paper('ambiguity_ratio', c.planner, c.scene)} |")
    md += ["", f"### Table III: socially discomfort time ratio, t_di (d < {m.d_intimate:g} m) "
           f"and t_dp (d < {m.d_personal:g} m) (mean, 95% bootstrap interval)", "",
           "| scene | planner | n | t_di | t_di 95% CI | paper sim t_di | paper real t_di | t_dp | "
           "t_dp 95% CI | paper sim t_dp | paper real t_dp |",
           "|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in cells:
        di, dp = c.estimates["discomfort_intimate_ratio"], c.estimates["discomfort_personal_ratio"]
        md.append(
            f"| {c.scene} | {c.planner} | {c.n} | {_f(di.value, r)} | {_ci(di, r)} | "
            f"{_paper('discomfort_intimate_ratio', c.planner, c.scene)} | {_f(dp.value, r)} | "
            f"{_ci(dp, r)} | {_paper('discomfort_personal_ratio', c.planner, c.scene)} |")
    named = "".join(f", {p} - {b}" for p, b in NAMED_PAIRS)
    md += ["", f"### Paired differences (planner - {BASELINE}, each MCTS variant - "
           f"{VARIANT_BASELINE}{named}; same seed; mean, 95% bootstrap interval over pairs)",
           ""]
    if diffs:
        md += ["| scene | comparison | metric | pairs | mean difference | 95% CI |",
               "|---|---|---|---|---|---|"]
        for d in diffs:
            md.append(f"| {d.scene} | {d.planner} - {d.baseline} | {d.metric} | {d.pairs} | "
                      f"{_f(d.diff.value, r)} | {_ci(d.diff, r)} |")
    else:
        md.append(f"(none: needs {BASELINE} and another planner on the same scene and seeds)")
    behaviors = sorted({b for c in cells for b in c.behavior_time})
    md += ["", "### Arrival time and behavior split (means per trial)", "",
           "| scene | planner | n | mean arrival [s] (successes) | mean duration [s] | "
           + " | ".join(f"{b} [s]" for b in behaviors) + " | "
           + " | ".join(f"{b} share" for b in behaviors) + " | time-capped decisions |",
           "|---|---|---|---|---|" + "---|" * (2 * len(behaviors)) + "---|"]
    for c in cells:
        total = sum(c.behavior_time.values())
        secs = " | ".join(_f(c.behavior_time.get(b, 0.0), 1) for b in behaviors)
        shares = " | ".join(_f(c.behavior_time.get(b, 0.0) / total if total else None)
                            for b in behaviors)
        md.append(f"| {c.scene} | {c.planner} | {c.n} | {_f(c.arrival_mean, 1)} | "
                  f"{_f(c.duration_mean, 1)} | {secs} | {shares} | {_f(c.capped_share)} |")
    md += ["", "A time-capped decision stopped its search at the planner's time budget before "
           "the iteration budget; a trial with such decisions depends on the machine's load, "
           "not only on its seed.", ""]
    return md


def extra_tables(cells: Sequence[CellStats]) -> list[str]:
    """The social-navigation, contact and cost tables of one setting (or sweep cell)."""
    md = ["### Social-navigation metrics (mean, 95% bootstrap interval; docs/metrics.md)", "",
          "| scene | planner | n | " + " | ".join(SOCIAL_METRICS.values()) + " |",
          "|---|---|---|" + "---|" * len(SOCIAL_METRICS)]
    for c in cells:
        vals = " | ".join(_est(c.extra[m], c.extra_n[m], c.n) for m in SOCIAL_METRICS)
        md.append(f"| {c.scene} | {c.planner} | {c.n} | {vals} |")
    md += ["", "Path efficiency counts the trials where the visitor arrived, the time to "
           "collision those where robot and visitor were ever on a collision course; "
           "`(n=k)` says how many had a value.", "",
           "### Contacts (onsets per trial, mean and 95% bootstrap interval; total) and the "
           "paper's cost of the real walk", "",
           "| scene | planner | n | " + " | ".join(CONTACT_METRICS.values()) + " | "
           + " | ".join(COST_METRICS.values()) + " |",
           "|---|---|---|" + "---|" * (len(CONTACT_METRICS) + len(COST_METRICS))]
    for c in cells:
        contacts = []
        for m in CONTACT_METRICS:
            e = c.extra[m]
            total = "" if e is None else f"; {round(e.value * c.extra_n[m])} in all"
            contacts.append(_est(e, c.extra_n[m], c.n) + total)
        costs = [_est(c.extra[m], c.extra_n[m], c.n) for m in COST_METRICS]
        md.append(f"| {c.scene} | {c.planner} | {c.n} | " + " | ".join(contacts + costs) + " |")
    md += ["", "Physics trials count MuJoCo contact onsets; kinematic trials count body "
           "overlaps (discs of the planner's body radii) from the trajectory.", ""]
    return md


def sweep_tables(cells: Sequence[SweepCell],
                 points: Mapping[str, Sequence[FactorPoint]]) -> list[str]:
    """A setting's sweep: per factor (``points``: factor -> its points, see
    statistics.factor_points), each metric at each of its values; then every cell."""
    factors = list(points)
    md = [f"### Sweep: {len(cells)} configurations over {', '.join(f'`{f}`' for f in factors)}",
          "", "Trial i uses seed i in every configuration, so the values are compared on "
          "paired trials. Per factor: each metric at each of its values, pooled over the other "
          "factors' values (mean, 95% interval: Wilson for success, bootstrap otherwise).", ""]
    for f in factors:
        md += [f"#### Factor `{f}`", "",
               f"| scene | planner | {f} | n | " + " | ".join(SWEEP_METRICS.values())
               + " | time-capped decisions |",
               "|---|---|---|---|" + "---|" * (len(SWEEP_METRICS) + 1)]
        for pt in points[f]:
            vals = " | ".join(_est(e, k, pt.n) for e, k in pt.estimates.values())
            md.append(f"| {pt.scene} | {pt.planner} | {format_value(pt.value)} | {pt.n} | "
                      f"{vals} | {_f(pt.capped_share)} |")
        md.append("")
    md += ["#### Every configuration", "",
           "| configuration | scene | planner | n | " + " | ".join(SWEEP_METRICS.values())
           + " | time-capped decisions |",
           "|---|---|---|---|" + "---|" * (len(SWEEP_METRICS) + 1)]
    for c in cells:
        for (scene, planner), rows in by_scene_planner(c.rows).items():
            vals = " | ".join(_est(*estimate_of(rows, m), len(rows)) for m in SWEEP_METRICS)
            md.append(f"| {c.label()} | {scene} | {planner} | {len(rows)} | {vals} | "
                      f"{_f(capped_share(rows))} |")
    md += ["", "A time-capped decision stopped its search at `planner.time_budget` before "
           "`planner.iterations`: such a configuration measures the time budget on this "
           "machine rather than the iteration budget.", ""]
    return md


def provenance(trials: Sequence[TrialRecord], labels: dict[str, str]
               ) -> tuple[list[str], list[str]]:
    """(warning lines for the top, the Provenance section); ``labels``: digest -> cell."""
    code = Counter((r.recorded("code_version"), r.recorded("source_hash")) for r in trials)
    configs = Counter(r.recorded("config_digest") for r in trials)
    scenes = Counter((r.scene, r.recorded("scene_hash")) for r in trials)
    warn = []
    if len(code) > 1:
        versions = "; ".join(f"guide-sim {v}, source {h}: {n} trials"
                             for (v, h), n in sorted(code.items()))
        warn = [f"**These trials mix {len(code)} code versions** ({versions}); see "
                "Provenance.", ""]
    per_scene = Counter(s for s, _ in scenes)
    if any(n > 1 for n in per_scene.values()):
        names = ", ".join(sorted(s for s, n in per_scene.items() if n > 1))
        warn += [f"**Scene files changed during these trials** ({names}); see Provenance.", ""]
    md = ["## Provenance", "",
          "| code version | source hash | trials |", "|---|---|---|"]
    md += [f"| {v} | {h} | {n} |" for (v, h), n in sorted(code.items())]
    md += ["", "| config digest | configuration | trials |", "|---|---|---|"]
    md += [f"| {d} | {labels.get(d, '-')} | {n} |" for d, n in sorted(configs.items())]
    md += ["", "| scene | scene hash (sha256 of the file, 16 hex) | trials |", "|---|---|---|"]
    md += [f"| {s} | {h} | {n} |" for (s, h), n in sorted(scenes.items())]
    return warn, md + [""]


def invalid_section(invalid: Sequence[TrialRecord]) -> list[str]:
    """The trials recorded as invalid, with their reasons."""
    if not invalid:
        return []
    md = [f"## Invalid trials ({len(invalid)}, excluded from the tables)", "",
          "| scene | planner | seed | visitor | kinematic | config | reason |",
          "|---|---|---|---|---|---|---|"]
    for r in sorted(invalid, key=lambda r: (r.scene, r.planner, r.seed, r.visitor, r.kinematic,
                                            str(r.config_digest))):
        md.append(f"| {r.scene} | {r.planner} | {r.seed} | {r.visitor} | {r.kinematic} | "
                  f"{'-' if r.config_digest is None else r.config_digest} | "
                  f"{r.invalid_reason or '-'} |")
    return md + [""]


def skipped_section(skipped: Sequence[Problem]) -> list[str]:
    """The lines of trials.jsonl that are not a valid summary."""
    if not skipped:
        return []
    return ([f"## Skipped lines of {TRIALS_FILE} ({len(skipped)})", "",
             "Not a valid trial summary; left out of everything above.", ""]
            + [f"- {p}" for p in skipped] + [""])


def paper_section() -> list[str]:
    """The paper's published simulation and real-world results, quoted."""
    md = ["## Cited: the paper's results (simulation: Tables I-III, 50 trials per cell; "
          "real world: Tables IV-VI, 14 subjects)", "",
          "These are the published numbers, quoted for comparison; they are not ours. "
          "\"Our approach\" is our `mcts` planner. The independent visitor is calibrated on "
          "the real-world APF rows only; the real-world MCTS rows are what it then predicts.",
          "", "| study | table | metric | method | " + " | ".join(PAPER_SCENES) + " |",
          "|---|---|---|---|---|---|---|"]
    real_tables = {"I": "IV", "II": "V", "III": "VI"}
    for study, results in (("simulation", PAPER_SIMULATION), ("real world", PAPER_REAL_WORLD)):
        for m, by_planner in results.items():
            table = PAPER_TABLES[m] if study == "simulation" else real_tables[PAPER_TABLES[m]]
            for planner, by_scene in by_planner.items():
                vals = " | ".join(f"{by_scene[s]:g}" for s in PAPER_SCENES)
                md.append(f"| {study} | {table} | {PAPER_METRICS[m]} | {PAPER_LABELS[planner]} "
                          f"| {vals} |")
    di = PAPER_SIMULATION["discomfort_intimate_ratio"]["apf"]["scene3"]
    dp = PAPER_SIMULATION["discomfort_personal_ratio"]["apf"]["scene3"]
    md += ["", f"Note: the paper's Table III gives APF in scene 3 t_di = {di:g} > t_dp = {dp:g}, "
           "which cannot hold (d < d_i implies d < d_p, so t_di <= t_dp); quoted as printed.", ""]
    return md


def setting_heading(setting: Setting, cell: SweepCell | None = None) -> str:
    """A setting's heading, with its configuration when it is one of a sweep's cells."""
    return setting.title if cell is None else f"{setting.title}; {cell.label()}"

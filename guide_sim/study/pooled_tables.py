"""The markdown of a study pooled over its generated halls (guide_sim.study.pooling): each
planner's metrics and the paired differences with two-level bootstrap intervals, and the
halls where a guide fails."""

from __future__ import annotations

from guide_sim.study.pooling import FAIL_BELOW, POOLED_METRICS, Pooled
from guide_sim.study.records import CONTACT_METRICS, PAPER_METRICS
from guide_sim.study.statistics import BOOTSTRAP_RESAMPLES, Estimate

LABELS = {**PAPER_METRICS, **CONTACT_METRICS}
DIGITS = 4


def _est(e: Estimate | None) -> str:
    if e is None:
        return "-"
    return f"{e.value:.{DIGITS}f} [{e.low:.{DIGITS}f}, {e.high:.{DIGITS}f}]"


def pooled_section(heading: str, pooled: Pooled) -> list[str]:
    """``### Pooled over N generated halls`` with its three tables and the failing halls."""
    md = [f"### Pooled over {len(pooled.halls)} generated halls ({heading})", "",
          "Each value is the mean over halls of the hall's mean over its seeds; the interval "
          f"is a two-level percentile bootstrap ({BOOTSTRAP_RESAMPLES} resamples of the halls, "
          "then of the seeds within each drawn hall; 95 %). The halls: "
          + ", ".join(pooled.halls) + ".", ""]
    md += ["| planner | halls | trials | " + " | ".join(LABELS[m] for m in POOLED_METRICS)
           + " |", "|---|---|---|" + "---|" * len(POOLED_METRICS)]
    for c in pooled.cells:
        md.append(f"| {c.planner} | {c.halls} | {c.trials} | "
                  + " | ".join(_est(c.estimates[m]) for m in POOLED_METRICS) + " |")
    md += ["", "#### Paired differences pooled over the halls (same hall, same seed; mean "
           "over halls, two-level bootstrap interval)", ""]
    if pooled.diffs:
        md += ["| comparison | metric | halls | pairs | mean difference | 95% CI | halls "
               "above 0 | halls below 0 |", "|---|---|---|---|---|---|---|---|"]
        for d in pooled.diffs:
            above = sum(v > 0 for v in d.per_hall.values())
            below = sum(v < 0 for v in d.per_hall.values())
            md.append(f"| {d.planner} - {d.baseline} | {d.metric} | {d.halls} | {d.pairs} | "
                      f"{d.diff.value:.{DIGITS}f} | [{d.diff.low:.{DIGITS}f}, "
                      f"{d.diff.high:.{DIGITS}f}] | {above} | {below} |")
        md += ["", "Halls where a comparison's mean paired ambiguity difference is above 0 "
               "(the planner let the visitor into avoid areas longer than its baseline):", ""]
        for d in pooled.diffs:
            if d.metric == "ambiguity_ratio":
                worse = [f"{h} ({v:+.3f})" for h, v in d.per_hall.items() if v > 0]
                md.append(f"- {d.planner} - {d.baseline}: " + (", ".join(worse) or "none"))
    else:
        md.append("(none: needs two planners on the same halls and seeds)")
    md += ["", f"#### Halls where a guide fails (success below {FAIL_BELOW:g} there: failed / "
           "trials)", ""]
    for planner, failed in pooled.failures.items():
        listed = ", ".join(f"{h} ({k}/{n})" for h, k, n in failed) or "none"
        md.append(f"- {planner}: {listed}")
    return [*md, ""]

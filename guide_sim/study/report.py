"""`guide-sim report DIR`: tables.md and the study figures, recomputed from DIR/trials.jsonl.

Everything is recomputed from DIR/trials.jsonl (and DIR/trajectories/*.npz for the trajectory
figures), so the report can be rerun at any time, e.g. on a partial study; the same trials
give the same files. The lines are read into typed records (guide_sim.study.records), the
numbers come from guide_sim.study.statistics, the text from guide_sim.study.tables and the
figures from guide_sim.study.figures; this module puts them together per setting (visitor,
physics or not) and, in a directory with several configurations, per sweep factor. A study
whose trials are all invalid still gets its tables.md, listing them.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import atomic_write_text
from guide_sim.study import tables
from guide_sim.study.figures import (
    plot_factor,
    plot_hall_differences,
    plot_metrics,
    plot_planner_trajectories,
)
from guide_sim.study.grouping import factors_of, planner_order, sweep_cells
from guide_sim.study.paper_results import PAPER_SIMULATION
from guide_sim.study.pooled_tables import LABELS as POOLED_LABELS
from guide_sim.study.pooled_tables import pooled_section
from guide_sim.study.pooling import pool
from guide_sim.study.records import (
    PAPER_METRICS,
    SWEEP_METRICS,
    Setting,
    TrialRecord,
    read_study,
)
from guide_sim.study.schema import Problem
from guide_sim.study.statistics import factor_points, group_tables
from guide_sim.study.store import (
    TRAJECTORY_DIR,
    TRIALS_FILE,
    check_report_dir,
    load_scene_copy,
    load_trajectory,
)
from guide_sim.summary.results import Trajectory

TRAJECTORIES_PER_PLANNER = 5
"""Trials (lowest seeds) drawn per planner in DIR/<scene>_trajectories.png."""


@dataclass(frozen=True)
class Report:
    """What write_report wrote, and what it left out."""

    files: list[Path]
    trials: int
    invalid: int
    skipped: list[Problem]
    not_drawn: tuple[str, ...] = ()
    """Figures not drawn because a file they need is damaged: "FIGURE: FILE: PROBLEM"."""


def write_report(out_dir: str | Path) -> list[Path]:
    """Write DIR/tables.md and the figures; return their paths (see :func:`report_study`)."""
    return report_study(out_dir).files


def report_study(out_dir: str | Path) -> Report:
    """Write DIR/tables.md, DIR/metrics*.png, DIR/<scene>_trajectories*.png, for a sweep
    DIR/sweep_<factor>*.png and, for trials on two or more generated halls, the tables pooled
    over them (guide_sim.study.pooling) and DIR/halls_differences*.png.

    Figures of a setting other than the default (model visitor, physics) carry its tag
    (see guide_sim.study.store.setting_tag), e.g. ``metrics_kinematic.png``. A directory
    without a single trial summary (valid or invalid) is refused (GuideSimError).
    """
    if not str(out_dir).strip():
        raise GuideSimError("report: empty directory name")
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise GuideSimError(f"{out}: not a directory (report takes a study's --out)")
    check_report_dir(out)
    study = read_study(out)
    if not study.trials:
        what = (f"; skipped {len(study.skipped)} lines ({study.skipped[0]})" if study.skipped
                else "")
        raise GuideSimError(f"{out / TRIALS_FILE}: no valid trials{what}")
    all_cells = sweep_cells(study.trials)
    labels = {str(c.digest): c.label() for c in all_cells} if len(all_cells) > 1 else {}
    warn, provenance = tables.provenance(study.trials, labels)
    md = tables.header(out.name, study, warn)
    written: list[Path] = []
    not_drawn: list[str] = []
    valid = study.valid
    for setting in sorted({r.setting for r in valid}):
        setting_md, files = _setting(out, setting, [r for r in valid if r.setting == setting],
                                     not_drawn)
        md += setting_md
        written += files
    md += (tables.invalid_section(study.invalid) + tables.skipped_section(study.skipped)
           + provenance + tables.paper_section())
    path = out / "tables.md"
    atomic_write_text(path, "\n".join(md))
    return Report([path, *written], len(valid), len(study.invalid), list(study.skipped),
                  tuple(not_drawn))


def _setting(out: Path, setting: Setting, group: list[TrialRecord], not_drawn: list[str]
             ) -> tuple[list[str], list[Path]]:
    """The markdown and the figures of one setting's valid trials (figures that could not be
    drawn noted in ``not_drawn``)."""
    suffix = f"_{setting.tag}" if setting.tag else ""
    title = f"{out.name}: {setting.title}"
    cells = sweep_cells(group)
    md: list[str] = []
    written: list[Path] = []
    if len(cells) > 1:
        md += [f"## Setting: {setting.title}: sweep", ""]
        points = {f: factor_points(cells, f) for f in factors_of(cells)}
        if points:
            md += tables.sweep_tables(cells, points)
        for f, pts in points.items():
            png = out / f"sweep_{_file_safe(f)}{suffix}.png"
            plot_factor(png, f, pts, SWEEP_METRICS, title=title)
            written.append(png)
    for cell in cells:
        g = group_tables(cell.rows)
        heading = tables.setting_heading(setting, cell if len(cells) > 1 else None)
        md += tables.group_tables(heading, g.cells, g.diffs) + tables.extra_tables(g.cells)
        pooled = pool(cell.rows)
        if pooled is not None:
            md += pooled_section(heading, pooled)
        if len(cells) > 1:
            continue  # per-cell figures would multiply; the sweep figures cover the cells
        if pooled is not None and pooled.diffs:
            halls_png = out / f"halls_differences{suffix}.png"
            plot_hall_differences(halls_png, pooled.diffs, POOLED_LABELS,
                                  title=f"{title}: {len(pooled.halls)} generated halls")
            written.append(halls_png)
        metrics_png = out / f"metrics{suffix}.png"
        plot_metrics(metrics_png, g.cells, PAPER_SIMULATION, PAPER_METRICS, title=title)
        written.append(metrics_png)
        written += _trajectory_figures(out, g.trials, suffix, setting.title, not_drawn)
    return md, written


def _file_safe(key: str) -> str:
    return "".join(ch if ch.isalnum() or ch in "._-" else "_" for ch in key)


def _trajectory_figures(out: Path, trials: dict[tuple[str, str], dict[int, TrialRecord]],
                        suffix: str, title: str, not_drawn: list[str]) -> list[Path]:
    """DIR/<scene>_trajectories<suffix>.png: the lowest-seed trials of each planner. A figure
    whose scene copy or trajectories are damaged is not drawn (its old file is removed, not
    left as if current) and noted in ``not_drawn``."""
    written = []
    planners = planner_order(p for _, p in trials)
    for s in sorted({s for s, _ in trials}):
        png = out / f"{s}_trajectories{suffix}.png"
        by_planner: dict[str, list[Trajectory]] = {}
        try:
            for p in planners:
                by_seed = trials.get((s, p), {})
                files = [out / TRAJECTORY_DIR / by_seed[k].trajectory_file
                         for k in sorted(by_seed)]
                found = [f for f in files if f.exists()][:TRAJECTORIES_PER_PLANNER]
                if found:
                    by_planner[p] = [load_trajectory(f) for f in found]
            scene = load_scene_copy(out, s) if by_planner else None
        except GuideSimError as e:
            not_drawn.append(f"{png.name}: {e}")
            scene = None
        if scene is None:
            png.unlink(missing_ok=True)
            continue
        plot_planner_trajectories(png, scene, by_planner,
                                  title=f"{s}: lowest-seed trials per planner ({title})")
        written.append(png)
    return written

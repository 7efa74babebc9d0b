"""Study figures: metric bar charts with interval error bars, trajectories per planner, a
sweep factor's effects, and per-hall paired differences of a study over generated halls.

Agg backend, files only; each figure is written whole or not at all (plots.hall.save_figure).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from guide_sim.common import palette
from guide_sim.plots.hall import draw_hall, draw_trajectory, save_figure
from guide_sim.scene import Scene
from guide_sim.study.pooling import PooledDiff
from guide_sim.study.statistics import CellStats, FactorPoint
from guide_sim.summary.results import Trajectory


def plot_metrics(path: str | Path, cells: Sequence[CellStats],
                 paper: Mapping[str, Mapping[str, Mapping[str, float]]],
                 metrics: Mapping[str, str], title: str) -> None:
    """One panel per metric: a bar per (scene, planner) with its interval, paper values as x.

    Args:
        cells: table cells of one setting.
        paper: metric -> planner -> scene -> the paper's published value (drawn as markers).
        metrics: metric key -> axis label, in panel order.
    """
    scenes = sorted({c.scene for c in cells})
    planners = list(dict.fromkeys(c.planner for c in cells))
    by_key = {(c.scene, c.planner): c for c in cells}
    ncols = 2
    nrows = -(-len(metrics) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(6 * ncols, 3.8 * nrows), squeeze=False)
    width = 0.8 / max(1, len(planners))
    x = np.arange(len(scenes))
    for ax, (metric, label) in zip(axes.flat, metrics.items(), strict=False):
        for j, p in enumerate(planners):
            pos = x - 0.4 + width * (j + 0.5)
            est = [by_key[(s, p)].estimates[metric] if (s, p) in by_key else None for s in scenes]
            val = np.array([e.value if e else np.nan for e in est])
            err = np.array([[e.value - e.low, e.high - e.value] if e else [0.0, 0.0]
                            for e in est]).T
            err = np.maximum(err, 0.0)  # a mean can round a hair outside its interval
            ax.bar(pos, val, width, yerr=err, capsize=4, label=p,
                   color=palette.planner_color(p), alpha=0.85)
            ref = [paper.get(metric, {}).get(p, {}).get(s, np.nan) for s in scenes]
            if not np.all(np.isnan(ref)):
                ax.plot(pos, ref, "kx", ms=8, mew=2,
                        label="paper (cited)" if j == 0 else None)
        ax.set_xticks(x, scenes)
        ax.set_ylabel(label)
        ax.set_ylim(bottom=0.0)
        ax.grid(axis="y", alpha=0.3)
    for ax in list(axes.flat)[len(metrics):]:
        ax.set_visible(False)
    handles, labels = axes.flat[0].get_legend_handles_labels()
    seen = dict(zip(labels, handles, strict=True))
    for ax in list(axes.flat)[1:len(metrics)]:
        for h, lab in zip(*ax.get_legend_handles_labels(), strict=True):
            seen.setdefault(lab, h)
    fig.legend(list(seen.values()), list(seen.keys()), loc="upper right", fontsize=8)
    fig.suptitle(f"{title}\n95% intervals: Wilson (success), bootstrap (ratios)", fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.9, 1))
    save_figure(fig, path)


def plot_planner_trajectories(path: str | Path, scene: Scene,
                              by_planner: Mapping[str, Sequence[Trajectory]], title: str) -> None:
    """One hall per planner with a few trials' visitor and robot paths (like the paper's Fig. 5)."""
    n = len(by_planner)
    fig, axes = plt.subplots(1, n, figsize=(7 * n, 6.0), squeeze=False)
    for ax, (planner, trajs) in zip(axes[0], by_planner.items(), strict=True):
        draw_hall(ax, scene)
        alpha = max(0.35, 1.0 / max(1, len(trajs)) ** 0.5)
        for tr in trajs:
            draw_trajectory(ax, tr.visitor_xy, tr.robot_xy, tr.behavior, alpha=alpha)
        ax.set_title(f"{planner} ({len(trajs)} trials)")
    ax0 = axes[0][0]
    ax0.plot([], [], color=palette.VISITOR, label="visitor")
    shown = {b for trajs in by_planner.values() for tr in trajs for b in tr.behavior}
    for b in sorted(shown, key=lambda b: (b not in palette.BEHAVIOR, b)):
        ax0.plot([], [], color=palette.behavior_color(b), label=f"robot, {b}")
    ax0.legend(loc="upper right", fontsize=8)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)


def plot_factor(path: str | Path, factor: str, points: Sequence[FactorPoint],
                metrics: Mapping[str, str], title: str) -> None:
    """One panel per metric against a sweep factor's values: a line with interval error bars
    per (scene, planner). Numeric factors on a log axis when their values span a decade. A
    metric no point has a value for (the bystander metrics of a hall without bystanders) gets
    no panel."""
    metrics = {m: label for m, label in metrics.items()
               if any(pt.estimates[m][0] is not None for pt in points)}
    series: dict[tuple[str, str], list[FactorPoint]] = {}
    for pt in points:
        series.setdefault((pt.scene, pt.planner), []).append(pt)
    values = [pt.value for pt in points]
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in values)
    labels = sorted({repr(v) for v in values}) if not numeric else []
    ncols = 3
    nrows = -(-len(metrics) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(5 * ncols, 3.4 * nrows), squeeze=False)
    markers = "osD^v<>"
    for ax, (metric, label) in zip(axes.flat, metrics.items(), strict=False):
        for j, ((scene, planner), pts) in enumerate(series.items()):
            xs, ys, lo, hi = [], [], [], []
            for pt in pts:
                e = pt.estimates[metric][0]
                if e is None:
                    continue
                xs.append(float(pt.value) if numeric else labels.index(repr(pt.value)))
                ys.append(e.value)
                lo.append(max(0.0, e.value - e.low))
                hi.append(max(0.0, e.high - e.value))
            if xs:
                ax.errorbar(xs, ys, yerr=[lo, hi], capsize=3, marker=markers[j % len(markers)],
                            color=palette.planner_color(planner), alpha=0.85,
                            label=f"{scene} {planner}")
        if numeric and values and min(values) > 0 and max(values) / min(values) >= 10:
            ax.set_xscale("log")
        if numeric:
            ticks = sorted({float(v) for v in values})
            ax.set_xticks(ticks, [f"{t:g}" for t in ticks])
        else:
            ax.set_xticks(range(len(labels)), labels, rotation=30, fontsize=7)
        ax.set_xlabel(factor)
        ax.set_ylabel(label, fontsize=8)
        ax.grid(alpha=0.3)
    for ax in list(axes.flat)[len(metrics):]:
        ax.set_visible(False)
    handles, names = axes.flat[0].get_legend_handles_labels()
    fig.legend(handles, names, loc="upper right", fontsize=8)
    fig.suptitle(f"{title}: {factor}\n95% intervals: Wilson (success), bootstrap (others)",
                 fontsize=10)
    fig.tight_layout(rect=(0, 0, 0.88, 1))
    save_figure(fig, path)


def plot_hall_differences(path: str | Path, diffs: Sequence[PooledDiff],
                          metrics: Mapping[str, str], title: str) -> None:
    """One panel per metric: for each comparison (planner - baseline) one dot per hall (its
    mean paired difference over seeds, spread sideways by hall so that equal values stay
    visible) and the pooled mean with its two-level bootstrap interval; a line at 0."""
    metrics = {m: label for m, label in metrics.items() if any(d.metric == m for d in diffs)}
    comparisons = list(dict.fromkeys((d.planner, d.baseline) for d in diffs))
    ncols = 2
    nrows = -(-len(metrics) // ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(6 * ncols, 3.8 * nrows), squeeze=False)
    for ax, (metric, label) in zip(axes.flat, metrics.items(), strict=False):
        by_pair = {(d.planner, d.baseline): d for d in diffs if d.metric == metric}
        for j, pair in enumerate(comparisons):
            d = by_pair.get(pair)
            if d is None:
                continue
            ys = np.array(list(d.per_hall.values()))
            xs = j + 0.5 * (np.arange(len(ys)) / max(1, len(ys) - 1) - 0.5) * 0.7
            ax.plot(xs, ys, "o", ms=4, alpha=0.7, color=palette.planner_color(pair[0]))
            ax.errorbar([j + 0.45], [d.diff.value],
                        yerr=[[max(0.0, d.diff.value - d.diff.low)],
                              [max(0.0, d.diff.high - d.diff.value)]],
                        fmt="D", color="k", capsize=5, ms=6)
        ax.axhline(0.0, color="0.4", lw=0.8)
        ax.set_xticks(range(len(comparisons)), [f"{p} - {b}" for p, b in comparisons],
                      fontsize=8, rotation=30, ha="right")  # long names side by side
        ax.set_xlim(-0.6, len(comparisons) - 0.2)
        ax.set_ylabel(f"{label}, difference", fontsize=8)
        ax.grid(axis="y", alpha=0.3)
    for ax in list(axes.flat)[len(metrics):]:
        ax.set_visible(False)
    fig.suptitle(f"{title}\nper hall: mean paired difference over seeds (dots); pooled mean "
                 "with 95% two-level bootstrap interval (black)", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)

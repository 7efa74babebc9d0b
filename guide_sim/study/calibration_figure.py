"""The figure of a fit (``DIR/fit.png``): per metric, per scene, the paper's real-world APF
value with the target band, the fit's row (fresh seeds, +-1 standard error) and each
leave-one-scene-out fold's prediction of the scene it left out; and the objective of every
measured point in the order the fit measured them, with the best so far.

Agg backend, a file only, written whole or not at all (plots.hall.save_figure).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np

from guide_sim.common import palette
from guide_sim.plots.hall import save_figure
from guide_sim.study.calibration_space import METRICS, SCALE

LABELS = {"success": "success rate", "ambiguity_ratio": "ambiguity ratio",
          "discomfort_personal_ratio": "t_dp (personal-zone time)"}


def _num(x: Any) -> float:
    return float(x) if x is not None else math.nan


def fit_figure(path: str | Path, result: Mapping[str, Any],
               history: Sequence[Mapping[str, Any]]) -> None:
    """Write the fit's figure to ``path`` (``result`` as in fit.json)."""
    row = result["row"]
    scenes = list(row)
    folds = {f["held_out"]: f["row"] for f in result.get("folds", [])}
    fig, axes = plt.subplots(1, len(METRICS) + 1, figsize=(4.2 * (len(METRICS) + 1), 3.8))
    x = np.arange(len(scenes))
    fit_color = palette.planner_color("apf")
    for ax, m in zip(axes, METRICS, strict=False):
        target = np.array([row[s]["paper"][m] for s in scenes])
        ax.bar(x, 2 * SCALE[m], bottom=target - SCALE[m], width=0.7, color="0.88",
               label="target band")
        ax.scatter(x, target, marker="_", s=400, color="k", label="paper, real world, APF")
        mean = np.array([_num(row[s]["mean"][m]) for s in scenes])
        se = np.array([_num(row[s]["se"][m]) for s in scenes])
        ax.errorbar(x - 0.12, mean, yerr=se, fmt="o", color=fit_color, capsize=3,
                    label="fit (fresh seeds)")
        if folds:
            fm = np.array([_num(folds[s]["mean"][m]) if s in folds else math.nan
                           for s in scenes])
            fs = np.array([_num(folds[s]["se"][m]) if s in folds else math.nan
                           for s in scenes])
            ax.errorbar(x + 0.12, fm, yerr=fs, fmt="s", color="#1f77b4", capsize=3,
                        label="left out, predicted")
        ax.set_xticks(x, scenes)
        ax.set_title(LABELS[m])
        ax.set_ylim(bottom=min(0.0, float(np.nanmin(target - SCALE[m]))))
    axes[0].legend(fontsize=7, loc="lower left")
    ax = axes[-1]
    obj = np.array([_num(h["objective"]) for h in history])
    ax.plot(np.arange(1, len(obj) + 1), obj, "o", ms=3, color="0.5", label="measured point")
    best = np.fmin.accumulate(np.where(np.isfinite(obj), obj, np.inf))
    ax.step(np.arange(1, len(obj) + 1), best, where="post", color="k", label="best so far")
    ax.axhline(_num(result.get("objective")), color=fit_color, ls="--",
               label="fit, fresh seeds")
    ax.set_xlabel("measured point")
    ax.set_title("objective (RMS error / target)")
    ax.set_yscale("log")
    ax.legend(fontsize=7)
    fig.suptitle("follower population fitted to the paper's real-world APF row", fontsize=10)
    fig.tight_layout()
    save_figure(fig, path)

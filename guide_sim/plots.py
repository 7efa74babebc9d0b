"""Matplotlib figures of the hall (Agg backend, files only)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from matplotlib.axes import Axes
from matplotlib.patches import Circle as CirclePatch
from matplotlib.patches import Polygon as PolygonPatch

from guide_sim.scene import Scene
from planner.geometry import Box

BEHAVIOR_COLORS = {"pointing": "tab:red", "leading": "tab:green", "none": "tab:gray"}
"""Behavior colours as in the paper's Fig. 5: red pointing, green leading."""


def draw_hall(ax: Axes, scene: Scene) -> None:
    """Walls, obstacles, avoid areas (tinted), boards with names and view points."""
    w, h = scene.hall_size
    ax.plot([0, w, w, 0, 0], [0, 0, h, h, 0], color="k", lw=2)
    for area in scene.avoid:
        ax.add_patch(PolygonPatch(np.array(area.polygon), closed=True, fc="gold", alpha=0.35,
                                  ec="darkgoldenrod", hatch="//", lw=1))
        cx, cy = np.mean(np.array(area.polygon), axis=0)
        ax.text(cx, cy, area.label, ha="center", va="center", fontsize=7, color="saddlebrown")
    for ob in scene.obstacles:
        fp = ob.footprint
        if isinstance(fp, Box):
            ax.add_patch(PolygonPatch(fp.corners(), closed=True, fc="dimgray", ec="k"))
        else:
            ax.add_patch(CirclePatch(fp.center, fp.radius, fc="dimgray", ec="k"))
    for b in scene.boards:
        color = "tab:blue" if b.name == scene.task.destination else "tab:purple"
        ax.plot(*b.position, marker="s", ms=10, color=color)
        ax.plot(*b.view_point, marker="x", color=color)
        ax.annotate(b.name, b.position, textcoords="offset points", xytext=(6, -12),
                    fontsize=10, weight="bold", color=color)
    ax.set_xlim(-0.5, w + 0.5)
    ax.set_ylim(-0.5, h + 0.5)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")


def plot_prediction(
    path: str | Path,
    scene: Scene,
    *,
    human_xy: Sequence[float],
    robot_xy: Sequence[float] | None,
    behavior: str,
    steps: Sequence[tuple[np.ndarray, np.ndarray]],
    samples_xy: np.ndarray,
    goal_probabilities: dict[str, float],
) -> None:
    """The hall with the predicted next-position distribution (per step) and sampled steps."""
    fig, ax = plt.subplots(figsize=(9, 7))
    draw_hall(ax, scene)
    for k, (xy, p) in enumerate(steps):
        alpha = max(0.25, 1.0 - 0.15 * k)
        sc = ax.scatter(xy[:, 0], xy[:, 1], c=p, s=25, cmap="viridis", alpha=alpha,
                        vmin=0, vmax=float(np.max(steps[0][1])))
    if steps:
        fig.colorbar(sc, ax=ax, label="next-position probability (step 1)")
    if len(samples_xy):
        ax.plot(samples_xy[:, 0], samples_xy[:, 1], "k.-", lw=1, ms=4, label="sampled steps")
    ax.plot(*human_xy, "o", color="tab:orange", ms=10, label="visitor")
    if robot_xy is not None:
        ax.plot(*robot_xy, "s", color=BEHAVIOR_COLORS.get(behavior, "k"), ms=10,
                label=f"robot ({behavior})")
    probs = ", ".join(f"{k}: {v:.2f}" for k, v in goal_probabilities.items())
    ax.set_title(f"{scene.name}: p(goal) = {probs}")
    ax.legend(loc="upper right", fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def draw_trajectory(ax: Axes, visitor_xy: np.ndarray, robot_xy: np.ndarray,
                    behavior: Sequence[str], *, alpha: float = 1.0) -> None:
    """Visitor path (orange) and robot path coloured by behavior (red pointing, green leading)."""
    ax.plot(visitor_xy[:, 0], visitor_xy[:, 1], color="tab:orange", lw=1.5, alpha=alpha)
    b = np.asarray(behavior)
    starts = np.flatnonzero(np.r_[True, b[1:] != b[:-1]])
    ends = np.r_[starts[1:], len(b)]
    for s, e in zip(starts, ends, strict=True):
        seg = robot_xy[s:min(e + 1, len(b))]
        ax.plot(seg[:, 0], seg[:, 1], color=BEHAVIOR_COLORS.get(str(b[s]), "k"), lw=2.0,
                alpha=alpha)
    ax.plot(*visitor_xy[0], "o", color="tab:orange", ms=7, alpha=alpha)
    ax.plot(*robot_xy[0], "s", color="k", ms=6, alpha=alpha)


def plot_trajectories(path: str | Path, scene: Scene, trajectories: Sequence, title: str) -> None:
    """The hall with several trials' visitor and robot paths (like the paper's Fig. 5)."""
    fig, ax = plt.subplots(figsize=(9, 7))
    draw_hall(ax, scene)
    for tr in trajectories:
        draw_trajectory(ax, tr.visitor_xy, tr.robot_xy, tr.behavior,
                        alpha=max(0.35, 1.0 / max(1, len(trajectories)) ** 0.5))
    ax.plot([], [], color="tab:orange", label="visitor")
    ax.plot([], [], color="tab:green", label="robot, leading")
    ax.plot([], [], color="tab:red", label="robot, pointing")
    ax.legend(loc="upper right", fontsize=8)
    ax.set_title(title)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)

"""What the planner decided, drawn on the floor at each decision: the plan (``planner/plan/
{robot,visitor}``, coloured by behavior, fading with depth), the modality-impact fan of the
decided behavior (``planner/fan``), the target human path (``planner/target_path``) and the
visitor's trail (``world/visitor_trail``), as rows buffered for rerun's columns
(guide_sim.recording.columns)."""

from __future__ import annotations

import functools
from collections.abc import Sequence

import numpy as np
import rerun as rr

from guide_sim.common import palette
from guide_sim.recording.columns import ColumnRows
from guide_sim.recording.shapes import at_height

PLAN_FADE = 0.6
"""How far the deepest plan step fades: lightness blended this much towards white, and
alpha reduced by this fraction (step 0 is full color, opaque)."""
PLAN_Z = 0.05
"""Height [m] at which plans are drawn, just above the floor and the avoid areas."""
TRAIL_Z = 0.02
TARGET_PATH_Z = 0.03
FAN_Z = 0.012
"""The modality-impact fan lies on the floor, above the avoid areas, below trail and plans."""
FAN_ALPHA = 90
"""Alpha (0-255) of the fan's fill; its outline is opaque."""
FAN_MIN_RADIUS = 0.5
"""The fan reaches from the visitor to the robot, but at least this far [m] (display only)."""
FAN_ARC_POINTS = 17


def plan_colors(behaviors: Sequence[str]) -> np.ndarray:
    """RGBA (k, 4) uint8 per plan step: the behavior's color, fading with depth."""
    return _plan_colors(tuple(behaviors)).copy()


@functools.lru_cache(maxsize=256)
def _plan_colors(behaviors: tuple[str, ...]) -> np.ndarray:
    """:func:`plan_colors`, once per sequence of behaviors (a trial repeats a few)."""
    k = len(behaviors)
    rgb = np.array([palette.rgb8(palette.behavior_color(b)) for b in behaviors],
                   dtype=float).reshape(k, 3)
    fade = PLAN_FADE * (np.arange(k) / max(k - 1, 1))
    rgb = rgb + (255.0 - rgb) * fade[:, None]
    alpha = 255.0 * (1.0 - fade)
    return np.round(np.column_stack([rgb, alpha])).astype(np.uint8)


def fan_polygon(apex_xy: np.ndarray, toward_xy: np.ndarray, theta: float,
                min_radius: float = FAN_MIN_RADIUS, n_arc: int = FAN_ARC_POINTS) -> np.ndarray:
    """The modality-impact fan S_f as a polygon (n_arc + 1, 2) [m]: apex first, then the arc.

    Apex at the visitor, symmetric about visitor -> robot, total angle ``theta`` (the
    prediction model's theta_m), radius the visitor-robot distance (at least ``min_radius``).
    """
    apex = np.asarray(apex_xy, float)
    d = np.asarray(toward_xy, float) - apex
    radius = max(float(np.hypot(*d)), min_radius)
    axis = float(np.arctan2(d[1], d[0])) if np.hypot(*d) > 1e-9 else 0.0
    ang = axis + _arc(theta, n_arc)
    arc = apex + radius * np.column_stack([np.cos(ang), np.sin(ang)])
    return np.vstack([apex, arc])


@functools.lru_cache(maxsize=16)
def _arc(theta: float, n_arc: int) -> np.ndarray:
    """The fan's arc angles about its axis (np.linspace, once per angle)."""
    arc = np.linspace(-theta / 2.0, theta / 2.0, n_arc)
    arc.flags.writeable = False
    return arc


def log_trail(rows: ColumnRows, sim_time: float, visitor_xy: np.ndarray) -> None:
    """The visitor's trail so far, (n, 2) [m], as one line strip."""
    rows.add("world/visitor_trail", sim_time, rr.LineStrips3D,
             strips=[at_height(visitor_xy, TRAIL_Z)], colors=[palette.rgb8(palette.VISITOR)],
             radii=[0.03])


def log_plan(rows: ColumnRows, sim_time: float, robot_xy: np.ndarray, visitor_xy: np.ndarray,
             behaviors: Sequence[str]) -> None:
    """A plan of k steps: robot and visitor positions (k, 2) [m] as points joined by
    segments, step i's segment from step i-1 in step i's colour; k = 0 clears the plan."""
    k = len(behaviors)
    if k == 0:
        rows.clear("planner/plan", sim_time, recursive=True)
        return
    colors = plan_colors(behaviors)
    for ent, xy, radius in (("planner/plan/robot", robot_xy, 0.12),
                            ("planner/plan/visitor", visitor_xy, 0.08)):
        p = at_height(xy, PLAN_Z)
        # Segment i runs from step i-1 to step i and takes step i's behavior and depth; as one
        # (k - 1, 2, 3) array, which rerun converts at once (a list, strip by strip).
        segments = np.stack([p[:-1], p[1:]], axis=1)
        rows.add(ent, sim_time, rr.Points3D, positions=p, colors=colors, radii=[radius])
        rows.add(ent, sim_time, rr.LineStrips3D, strips=segments, colors=colors[1:],
                 radii=[0.025])


def log_fan(rows: ColumnRows, sim_time: float, visitor_xy: np.ndarray, robot_xy: np.ndarray,
            theta_m: float, behavior: str | None) -> None:
    """The fan (:func:`fan_polygon`) filled translucent in the behavior's colour, with its
    outline; cleared when no behavior acts."""
    if behavior is None:
        rows.clear("planner/fan", sim_time)
        return
    poly = fan_polygon(visitor_xy, robot_xy, theta_m)
    n = len(poly)
    tris = np.column_stack([np.zeros(n - 2, int), np.arange(1, n - 1), np.arange(2, n)])
    color = palette.behavior_color(behavior)
    rows.add("planner/fan", sim_time, rr.Mesh3D, vertex_positions=at_height(poly, FAN_Z),
             triangle_indices=tris, vertex_colors=[palette.rgba8(color, FAN_ALPHA / 255)] * n)
    rows.add("planner/fan", sim_time, rr.LineStrips3D,
             strips=[at_height(np.vstack([poly, poly[:1]]), FAN_Z)],
             colors=[palette.rgb8(color)], radii=[0.015], labels=[behavior])


def log_target_path(rows: ColumnRows, sim_time: float, path_xy: np.ndarray) -> None:
    """The target human path (n, 2) [m] that the plan cost compares against."""
    rows.add("planner/target_path", sim_time, rr.LineStrips3D,
             strips=[at_height(path_xy, TARGET_PATH_Z)],
             colors=[palette.rgb8(palette.TARGET_PATH)], radii=[0.02])

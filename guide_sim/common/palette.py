"""Every colour guide-sim draws with, RGBA in [0, 1]: the MuJoCo world, rerun and figures agree.

Behaviors follow the paper's Fig. 5: red = pointing, green = leading; beckoning, which the
paper does not have, is blue.
"""

from __future__ import annotations

import zlib

RGBA = tuple[float, float, float, float]

BEHAVIOR: dict[str, RGBA] = {
    "pointing": (0.86, 0.16, 0.16, 1.0),
    "leading": (0.12, 0.63, 0.24, 1.0),
    "beckoning": (0.16, 0.39, 0.86, 1.0),
    "none": (0.5, 0.5, 0.5, 1.0),
}
OTHER_BEHAVIORS: tuple[RGBA, ...] = (
    (0.94, 0.59, 0.08, 1.0), (0.59, 0.24, 0.78, 1.0),
    (0.08, 0.67, 0.71, 1.0), (0.78, 0.31, 0.59, 1.0), (0.47, 0.47, 0.16, 1.0),
)
"""Colours of any other behavior name, chosen by a stable hash of the name."""
AVOID: RGBA = (1.0, 0.55, 0.0, 0.4)
"""Avoid areas: translucent orange floor patches."""
OBSTACLE: RGBA = (0.55, 0.45, 0.35, 1.0)
WALL: RGBA = (0.85, 0.83, 0.78, 1.0)
WALL_SEE_THROUGH_ALPHA = 0.3
"""Alpha of the walls in recordings and videos: translucent, so the hall stays visible from
any side (the MuJoCo world itself keeps them opaque)."""
BOARD: RGBA = (0.24, 0.35, 0.63, 1.0)
DESTINATION: RGBA = (0.9, 0.71, 0.08, 1.0)
"""The destination board (gold); the other boards are BOARD (blue)."""
VISITOR: RGBA = (0.95, 0.5, 0.1, 1.0)
"""The visitor's path and trail."""
ROBOT: RGBA = (0.1, 0.1, 0.1, 1.0)
BYSTANDER: RGBA = (0.45, 0.5, 0.62, 1.0)
"""The bystanders' bodies and marks (a muted slate blue: people, not the guided visitor)."""
BYSTANDER_HEAD: RGBA = (0.87, 0.72, 0.6, 1.0)
TARGET_PATH: RGBA = (0.47, 0.47, 0.47, 1.0)
POINTING_RAY: RGBA = (0.86, 0.16, 0.16, 1.0)
"""The executed pointing ray (the pointing behavior's red)."""
PERCEIVED_TARGET: RGBA = (0.95, 0.5, 0.1, 1.0)
"""Where the visitor reads the ray to land (the visitor's orange)."""
POINTING_AIM: RGBA = (0.9, 0.71, 0.08, 1.0)
"""The point the gesture is meant for (gold)."""
UNREACHABLE: RGBA = (0.8, 0.8, 0.8, 1.0)
"""Gesture heat maps: cells without a value (unreachable or unsettled targets)."""
PLANNER: dict[str, RGBA] = {
    "mcts": (0.12, 0.47, 0.71, 1.0),
    "mcts-beckoning": (0.17, 0.63, 0.17, 1.0),
    "mcts-leading": (0.09, 0.75, 0.81, 1.0),
    "apf": (1.0, 0.5, 0.05, 1.0),
}
OTHER_PLANNERS: tuple[RGBA, ...] = (
    (0.58, 0.4, 0.74, 1.0), (0.55, 0.34, 0.29, 1.0), (0.89, 0.47, 0.76, 1.0),
    (0.5, 0.5, 0.5, 1.0), (0.74, 0.74, 0.13, 1.0),
)


def _pick(name: str, known: dict[str, RGBA], others: tuple[RGBA, ...]) -> RGBA:
    return known.get(name, others[zlib.crc32(name.encode()) % len(others)])


def behavior_color(name: str) -> RGBA:
    """A behavior's colour: red pointing, green leading, blue beckoning, a fixed palette
    entry otherwise."""
    return _pick(name, BEHAVIOR, OTHER_BEHAVIORS)


def planner_color(name: str) -> RGBA:
    """A planner's colour in the study figures (plug-ins get a stable palette entry)."""
    return _pick(name, PLANNER, OTHER_PLANNERS)


def board_color(name: str, destination: str) -> RGBA:
    return DESTINATION if name == destination else BOARD


def rgba8(c: RGBA, alpha: float | None = None) -> tuple[int, int, int, int]:
    """0-255 integers (rerun); ``alpha`` overrides the colour's own."""
    r, g, b, a = c
    a = a if alpha is None else alpha
    return tuple(round(255 * min(1.0, max(0.0, v))) for v in (r, g, b, a))  # type: ignore[return-value]


def rgb8(c: RGBA) -> tuple[int, int, int]:
    return rgba8(c)[:3]  # type: ignore[return-value]

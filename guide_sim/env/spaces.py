"""The environment's spaces: what a policy observes each decision period and what it commands.

Every position is in the hall frame (metres, origin at the hall's lower-left corner, x east,
y north; docs/environment.md). An action is a behavior and where the robot's base should be
at the end of the period, relative to the visitor; :class:`ActionDecoder` turns it into the
Command a guide would give the closed loop, deciding what a pointing gesture points at and
says the way the MCTS guide does (the target path's next turn, else the destination board).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from gymnasium import spaces
from gymnasium.error import InvalidAction

from guide_sim.config.trial_config import TrialConfig
from guide_sim.scene import Scene
from planner.behaviors import Behavior
from planner.cost import GuidingMap
from planner.guide import Command, Observation
from planner.layout import Layout
from planner.mcts_guide import pointing_cue


@dataclass(frozen=True)
class EnvParams:
    """Sizes and bounds of the spaces and the rendered image (ours).

    Attributes:
        max_offset: Bound [m] of each component of the commanded offset of the robot's target
            from the visitor. None: the hall's extents (x, y), so that every target in the
            hall can be commanded from anywhere and no guide's command is cut (a guide waiting
            for a lagging visitor can stand far from it); a learner may prefer a few metres
            (the leading behavior's sample arc is 3 m).
        grid_cells: Rows and columns of the local grid (odd: the robot is in the centre cell).
        grid_cell: Side [m] of a local grid cell (the planner's 0.2 m grid: 41 cells span
            8.2 m, the leading arc's reach either way).
        max_visitor_speed: Bound [m/s] of the observed visitor velocity per component (above
            any walking speed; the observation is clipped to it).
        render_width, render_height: Size [px] of ``render()`` images (at most the scene
            model's 1280 x 960 offscreen buffer).
    """

    max_offset: float | None = None
    grid_cells: int = 41
    grid_cell: float = 0.2
    max_visitor_speed: float = 3.0
    render_width: int = 640
    render_height: int = 480


DEFAULT_ENV_PARAMS = EnvParams()

GRID_CHANNELS = ("obstacle", "avoid")
"""Channels of the local grid: 1 where the cell centre is inside an obstacle or outside the
hall; 1 where it is inside an avoid area."""


def action_space(scene: Scene, params: EnvParams, n_behaviors: int) -> spaces.Dict:
    """``behavior``: index into the behaviors (0 leading, 1 pointing, 2 beckoning); ``target``:
    the robot's target minus the visitor's position (x, y) [m], float64 so that no guide loses
    precision."""
    r = np.array(scene.hall_size if params.max_offset is None else [params.max_offset] * 2,
                 dtype=np.float64)
    return spaces.Dict({
        "behavior": spaces.Discrete(n_behaviors),
        "target": spaces.Box(-r, r, dtype=np.float64),
    })


def observation_space(scene: Scene, params: EnvParams) -> spaces.Dict:
    """Robot pose, visitor position and velocity, destination, elapsed time, local grid."""
    w, h = scene.hall_size
    v = params.max_visitor_speed
    n = params.grid_cells
    return spaces.Dict({
        "robot": spaces.Box(np.array([0.0, 0.0, -np.pi]), np.array([w, h, np.pi]),
                            dtype=np.float64),
        "visitor": spaces.Box(np.zeros(2), np.array([w, h]), dtype=np.float64),
        "visitor_velocity": spaces.Box(-v, v, shape=(2,), dtype=np.float64),
        "destination": spaces.Box(np.zeros(2), np.array([w, h]), dtype=np.float64),
        "time": spaces.Box(0.0, scene.task.time_limit, shape=(1,), dtype=np.float64),
        "grid": spaces.Box(0, 1, shape=(len(GRID_CHANNELS), n, n), dtype=np.uint8),
    })


class LocalGrid:
    """The egocentric grid: centred on the robot, axes along the hall's (row i is y, column j
    is x: cell (i, j) is at robot + ((j - c) d, (i - c) d), c the centre index, d the cell)."""

    def __init__(self, layout: Layout, params: EnvParams) -> None:
        if params.grid_cells < 1 or params.grid_cells % 2 == 0:
            raise ValueError(f"grid_cells: must be odd and >= 1, got {params.grid_cells}")
        self.layout = layout
        steps = (np.arange(params.grid_cells) - params.grid_cells // 2) * params.grid_cell
        gx, gy = np.meshgrid(steps, steps)
        self._offsets = np.stack([gx, gy], axis=-1)  # (n, n, 2)
        self._blocked = layout.clearance <= 0.0

    def __call__(self, robot_xy: np.ndarray) -> np.ndarray:
        """(2, n, n) uint8: the obstacle and avoid channels around ``robot_xy`` [m]."""
        L = self.layout
        pts = np.asarray(robot_xy, float)[:2] + self._offsets
        inside = L.inside_hall(pts)
        obstacle = ~inside | L.lookup(self._blocked, pts)
        avoid = inside & L.lookup(L.avoid, pts)
        return np.stack([obstacle, avoid]).astype(np.uint8)


def observation(scene: Scene, grid: LocalGrid, params: EnvParams, *, robot_pose: tuple,
                visitor_xy: np.ndarray, visitor_velocity: np.ndarray,
                time: float) -> dict[str, np.ndarray]:
    """One observation (fresh arrays, clipped to the space's bounds)."""
    w, h = scene.hall_size
    hall = np.array([w, h])
    v = params.max_visitor_speed
    x, y, yaw = robot_pose
    return {
        "robot": np.array([min(max(x, 0.0), w), min(max(y, 0.0), h), yaw], dtype=np.float64),
        "visitor": np.clip(np.asarray(visitor_xy, np.float64), 0.0, hall),
        "visitor_velocity": np.clip(np.asarray(visitor_velocity, np.float64), -v, v),
        "destination": np.array(scene.destination.view_point, dtype=np.float64),
        "time": np.array([min(max(time, 0.0), scene.task.time_limit)], dtype=np.float64),
        "grid": grid(np.array([x, y])),
    }


def guide_observation_info(obs: Observation) -> dict[str, Any]:
    """The planner-level Observation as plain data for ``info`` (vector envs stack it)."""
    return {"time": float(obs.time), "visitor_history_xy": np.array(obs.visitor_history_xy),
            "robot_xy": np.array(obs.robot_xy), "seed": int(obs.seed)}


def guide_observation(info: dict[str, Any]) -> Observation:
    """The inverse of :func:`guide_observation_info`."""
    if "guide_observation" not in info:
        raise ValueError("info has no guide_observation: the episode is over (call reset())")
    d = info["guide_observation"]
    return Observation(float(d["time"]), np.array(d["visitor_history_xy"], float),
                       np.array(d["robot_xy"], float), int(d["seed"]))


class ActionDecoder:
    """Action -> Command: the behavior, the base target (visitor + offset) and what a gesture
    would point at and say (:func:`planner.mcts_guide.pointing_cue`, as MCTS does; a kind that
    does not gesture ignores it)."""

    def __init__(self, scene: Scene, config: TrialConfig, space: spaces.Dict) -> None:
        self.layout = scene.layout
        self.behaviors: tuple[Behavior, ...] = config.behaviors.all()
        self.space = space
        self.guiding = GuidingMap(scene.layout, config.cost)
        motion = config.prediction.motion
        self.spacing = motion.nominal_speed * motion.t_per_step

    def check(self, action: Any) -> tuple[int, np.ndarray]:
        """The behavior index and offset of a valid action; InvalidAction names what is wrong."""
        if not isinstance(action, dict) or set(action) != {"behavior", "target"}:
            keys = list(action) if isinstance(action, dict) else type(action).__name__
            raise InvalidAction(f"action: expected a dict with keys 'behavior' and 'target', "
                                f"got {keys}")
        b, target = action["behavior"], action["target"]
        if not self.space["behavior"].contains(b):
            raise InvalidAction(f"action['behavior']: {b!r} is not one of "
                                f"{dict(enumerate(x.name for x in self.behaviors))}")
        box = self.space["target"]
        offset = None
        numeric = (isinstance(target, np.ndarray) and target.dtype.kind in "iuf") or (
            isinstance(target, list | tuple) and all(
                isinstance(x, int | float | np.integer | np.floating)
                and not isinstance(x, bool | np.bool_) for x in target))
        if numeric:
            offset = np.asarray(target, dtype=np.float64)
        if offset is None or offset.shape != (2,) or not box.contains(offset):
            raise InvalidAction(f"action['target']: {target!r} is not an (x, y) offset [m] "
                                f"within +-({box.high[0]:g}, {box.high[1]:g})")
        return int(b), offset.copy()

    def command(self, action: Any, obs: Observation) -> Command:
        index, offset = self.check(action)
        behavior = self.behaviors[index]
        visitor = np.asarray(obs.visitor_xy, float)
        target = self.guiding.target_path(visitor, self.spacing)
        point_at, utterance = pointing_cue(self.layout, target, visitor,
                                           robot_xy=visitor + offset)
        return Command(behavior, visitor + offset, point_at, utterance)


"""``guide_sim/Guide-v0``: one guided trial as a Gymnasium episode (docs/environment.md).

One step is one decision period of the closed loop that ``guide-sim run`` uses
(:class:`guide_sim.trial.loop.ClosedLoop`: the same plants, visitors, behavior execution and
metrics); the action takes the place of the guide's Command. The reward is minus the paper's
cost (eq. 1-10) of the visitor's position at the end of the period
(:meth:`guide_sim.summary.guide_cost.GuideCost.step`), so an episode's return is minus C_final
of the visitor's walk and maximising it is the planner's objective.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Iterable, Mapping
from typing import Any, ClassVar

import gymnasium
import numpy as np
from gymnasium.error import ResetNeeded

from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.env.spaces import (
    DEFAULT_ENV_PARAMS,
    ActionDecoder,
    EnvParams,
    LocalGrid,
    action_space,
    guide_observation_info,
    observation,
    observation_space,
)
from guide_sim.scene import Scene, load_scene
from guide_sim.scene.loader import MAX_TIME_LIMIT, MIN_TIME_LIMIT
from guide_sim.summary.guide_cost import GuideCost
from guide_sim.summary.results import TrialResult
from guide_sim.trial.loop import ClosedLoop
from guide_sim.trial.visitors import check_visitor
from planner.registry import Registry

PLANTS: Registry[bool] = Registry("plant", {
    "physics": False,
    "kinematic": True,
}, error=GuideSimError)
"""The plants an environment steps (each: whether it is kinematic)."""
"""``plant``: the MuJoCo plant (as ``guide-sim run``) or the kinematic one (``--kinematic``)."""
MAX_SEED = 2**63 - 1
"""Trial seeds are integers in [0, 2^63 - 1], as ``guide-sim run --seed``."""


def check_time_limit(time_limit: Any) -> float:
    """A time limit [s] as scene files take it: a number in [MIN_TIME_LIMIT,
    MAX_TIME_LIMIT] (GuideSimError naming ``time_limit`` otherwise)."""
    ok = isinstance(time_limit, int | float | np.integer | np.floating) and not isinstance(
        time_limit, bool | np.bool_)
    if not ok or not MIN_TIME_LIMIT <= float(time_limit) <= MAX_TIME_LIMIT:
        raise GuideSimError(f"time_limit: expected a number of seconds in "
                            f"[{MIN_TIME_LIMIT:g}, {MAX_TIME_LIMIT:g}] (as a scene file's "
                            f"task.time_limit), got {time_limit!r}")
    return float(time_limit)


def make_env(**kwargs: Any) -> GuideEnv:
    """The registered entry point: ``GuideEnv(**kwargs)``. A function, not the class, so that
    ``gymnasium.make`` passes ``render_mode`` through as given (it would otherwise wrap an
    unsupported ``"human"`` in its HumanRendering instead of letting the environment refuse
    it)."""
    return GuideEnv(**kwargs)


class GuideEnv(gymnasium.Env):
    """A guided trial: observe the state, command a behavior and a base target each period.

    Args:
        scene: A built-in scene name, a path to a scene file, a generated hall
            (``generated:SEED``, drawn with ``config.halls``), or a Scene.
        plant: "physics" or "kinematic".
        visitor: A name from the visitor registry ("model", "mismatched").
        config: Every trial parameter (the decision period, behaviors, costs, ...).
        overrides: ``KEY=VALUE`` texts, or a mapping from key to value, applied to
            ``config`` and checked as ``guide-sim run --set`` checks them
            (docs/configuration.md).
        time_limit: Replaces the scene's time limit [s], within the range a scene file
            accepts (None: the scene's).
        planner: The name written into the trial summary's ``planner`` field.
        params: Sizes and bounds of the spaces and the rendered image.
        render_mode: None or "rgb_array".
    """

    metadata: ClassVar[dict[str, Any]] = {"render_modes": ["rgb_array"], "render_fps": 1.0}

    def __init__(self, scene: str | Scene = "scene1", plant: str = "physics",
                 visitor: str = "model", *, config: TrialConfig = DEFAULT_CONFIG,
                 overrides: Iterable[str] | Mapping[str, Any] = (),
                 time_limit: float | None = None, planner: str = "env",
                 params: EnvParams = DEFAULT_ENV_PARAMS, render_mode: str | None = None) -> None:
        PLANTS.check(plant, "plant")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise GuideSimError(f"render_mode: unknown {render_mode!r} (choose None or "
                                f"{', '.join(self.metadata['render_modes'])})")
        if not isinstance(config, TrialConfig):
            raise GuideSimError("config: expected a guide_sim.config.trial_config.TrialConfig, "
                                f"got "
                                f"{type(config).__name__} (KEY=VALUE settings go in "
                                "overrides)")
        if overrides is None or (isinstance(overrides, Mapping | tuple | list)
                                 and not overrides):
            pass
        else:
            config = config.with_overrides(overrides, "overrides")
        self.visitor_name = check_visitor(visitor, "visitor")
        scene = scene if isinstance(scene, Scene) else load_scene(scene, config.halls)
        if time_limit is not None:
            scene = dataclasses.replace(scene, task=dataclasses.replace(
                scene.task, time_limit=check_time_limit(time_limit)))
        self.scene, self.config, self.params = scene, config, params
        self.kinematic = plant == "kinematic"
        self.planner = planner
        self.render_mode = render_mode
        self.metadata = {**self.metadata, "render_fps": 1.0 / config.decision_period}
        self.behaviors = config.behaviors.all()
        self.action_space = action_space(scene, params, len(self.behaviors))
        self.observation_space = observation_space(scene, params)
        self._decoder = ActionDecoder(scene, config, self.action_space)
        self._grid = LocalGrid(scene.layout, params)
        self._cost = GuideCost(scene, config)
        self._renderer = None
        if render_mode is not None:  # MuJoCo's renderer: loaded only when images are wanted
            from guide_sim.env.rendering import OverviewRenderer

            self._renderer = OverviewRenderer(scene, params.render_width, params.render_height)
        self._loop: ClosedLoop | None = None
        self.result: TrialResult | None = None
        """The last finished episode's trial: summary, trajectory, utterances."""

    # --- episode ------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None
              ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        """Start a trial. ``seed`` is the trial seed (as ``guide-sim run --seed``); without
        one, the next trial seed is drawn from the environment's generator."""
        if seed is not None and (not isinstance(seed, int | np.integer)
                                 or isinstance(seed, bool | np.bool_)
                                 or not 0 <= int(seed) <= MAX_SEED):
            raise GuideSimError(f"reset: seed: expected an integer in [0, 2^63 - 1] or None, "
                                f"got {seed!r}")
        seed = None if seed is None else int(seed)
        super().reset(seed=seed)
        if options:
            raise ValueError(f"reset: options: none are supported, got {sorted(options)}")
        trial_seed = seed if seed is not None else int(self.np_random.integers(2**31))
        self._loop = ClosedLoop(self.scene, trial_seed, visitor=self.visitor_name,
                                config=self.config, kinematic=self.kinematic)
        self.result = None
        self._started = time.perf_counter()
        self._velocity = np.zeros(2)
        info = {"trial_seed": trial_seed}
        return self._observe(info)

    def step(self, action: Any) -> tuple[dict[str, np.ndarray], float, bool, bool, dict]:
        loop = self._loop
        if loop is None or loop.done:
            raise ResetNeeded("step: the episode is over (or never started): call reset()")
        cmd = self._decoder.command(action, loop.observe())
        latency_ms = (time.perf_counter() - self._observed_at) * 1000.0
        t0, v0 = loop.plant.sim_time, loop.plant.visitor_xy()
        loop.step(cmd, latency_ms)
        v1 = loop.plant.visitor_xy()
        self._velocity = (v1 - v0) / max(loop.plant.sim_time - t0, 1e-9)
        reward = -self._cost.step(loop.decisions, v1)
        terminated = loop.arrived
        truncated = loop.done and not loop.arrived
        info: dict[str, Any] = {}
        if loop.done:
            self.result = loop.result(self.planner, wall_time=time.perf_counter() - self._started)
            info["summary"] = self.result.summary.to_dict()
        obs, info = self._observe(info)
        return obs, reward, terminated, truncated, info

    def _observe(self, info: dict[str, Any]) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        loop = self._loop
        assert loop is not None
        plant = loop.plant
        obs = observation(self.scene, self._grid, self.params, robot_pose=plant.robot_pose(),
                          visitor_xy=plant.visitor_xy(), visitor_velocity=self._velocity,
                          time=plant.sim_time)
        if not loop.done:
            info["guide_observation"] = guide_observation_info(loop.observe())
        self._observed_at = time.perf_counter()
        return obs, info

    # --- rendering ----------------------------------------------------------------------------
    def render(self) -> np.ndarray | None:
        """An RGB image (height, width, 3) uint8 from the overview camera (rgb_array mode)."""
        if self.render_mode is None:
            return None
        if self._loop is None:
            raise ResetNeeded("render: call reset() first")
        assert self._renderer is not None
        return self._renderer.render(self._loop.plant, self._velocity)

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()

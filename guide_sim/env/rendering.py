"""``render_mode="rgb_array"``: the MuJoCo scene through the tracking camera of videos
(guide_sim.sim.render.HallRenderer), offscreen.

The physics plant is drawn from its own model and state; the kinematic plant (points, no
bodies) is drawn by posing the robot's and the visitor's bodies in a model of the scene built
for the purpose (arms at rest). Headless rendering needs ``MUJOCO_GL=egl`` before mujoco is
first imported (``guide_sim.env`` sets it by default on Linux).
"""

from __future__ import annotations

import math

import mujoco
import numpy as np

from guide_sim.scene import Scene
from guide_sim.sim import names
from guide_sim.sim.plants.mujoco_plant import MujocoPlant
from guide_sim.sim.plants.plant import Plant
from guide_sim.sim.render import HallRenderer
from guide_sim.sim.world import build_model, make_data


class OverviewRenderer:
    """RGB images (height, width, 3) uint8 of a plant's state, framing robot and visitor."""

    def __init__(self, scene: Scene, width: int, height: int) -> None:
        self.scene, self.width, self.height = scene, width, height
        self._renderer: HallRenderer | None = None
        self._model: mujoco.MjModel | None = None
        self._kinematic: tuple[mujoco.MjModel, mujoco.MjData] | None = None

    def render(self, plant: Plant, visitor_velocity: np.ndarray) -> np.ndarray:
        if isinstance(plant, MujocoPlant):
            model, data = plant.model, plant.data
        else:
            model, data = self._pose_kinematic(plant, visitor_velocity)
        return self._renderer_for(model).render(data).copy()

    def _renderer_for(self, model: mujoco.MjModel) -> HallRenderer:
        if self._renderer is None or self._model is not model:
            self.close()
            self._renderer = HallRenderer(model, self.width, self.height)
            self._model = model
        return self._renderer

    def _pose_kinematic(self, plant: Plant, visitor_velocity: np.ndarray
                        ) -> tuple[mujoco.MjModel, mujoco.MjData]:
        if self._kinematic is None:
            model = build_model(self.scene)
            self._kinematic = (model, make_data(model))
        model, data = self._kinematic
        x, y, yaw = plant.robot_pose()
        vx, vy = plant.visitor_xy()
        pose = {names.BASE_X: x, names.BASE_Y: y, names.BASE_YAW: yaw,
                names.VISITOR_X: vx, names.VISITOR_Y: vy}
        if float(np.hypot(*visitor_velocity)) > 0.1:  # face the direction of walking
            pose[names.VISITOR_YAW] = math.atan2(visitor_velocity[1], visitor_velocity[0])
        for joint, value in pose.items():
            data.qpos[model.joint(joint).qposadr[0]] = value
        mujoco.mj_forward(model, data)
        return model, data

    def close(self) -> None:
        if self._renderer is not None:
            self._renderer.close()
        self._renderer = self._model = None

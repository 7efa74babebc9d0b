"""Scenes: the TOML file format, its validating loader, the hall's fixed geometry, and the
halls generated from a seed (``generated:SEED``)."""

from guide_sim.scene.builtin import BUILTIN_SCENES, SCENES_DIR, resolve_scene_path
from guide_sim.scene.hall import GRID_CELL, HALL, HUMAN_RADIUS, ROBOT_RADIUS, HallGeometry
from guide_sim.scene.loader import scene_from_bytes
from guide_sim.scene.model import AvoidArea, Board, Obstacle, Scene, Task, make_layout
from guide_sim.scene.names import load_scene, scene_sources

__all__ = ["BUILTIN_SCENES", "GRID_CELL", "HALL", "HUMAN_RADIUS", "ROBOT_RADIUS", "SCENES_DIR",
           "AvoidArea", "Board", "HallGeometry", "Obstacle", "Scene", "Task", "load_scene",
           "make_layout", "resolve_scene_path", "scene_from_bytes", "scene_sources"]

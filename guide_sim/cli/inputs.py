"""The input files of a command, for the output check: no output may overwrite one of them.

The scene file; the robot model and every file it includes or names (the shipped one when
``--robot`` is not given) and the visitor's model; each plug-in's module file.
"""

from __future__ import annotations

from collections.abc import Iterable
from pathlib import Path

from guide_sim.scene import resolve_scene_path
from guide_sim.sim.model_files import model_files
from guide_sim.sim.robot_file import HUMAN_XML, ROBOT_XML
from guide_sim.trial.guides import plugin_sources


def command_inputs(scene: str | None = None, *, robot: str | None = None,
                   planners: Iterable[str] = (), planner_flag: str = "--planner"
                   ) -> dict[str, str | list[Path] | list[str]]:
    """flag -> the input file(s) it names, for guide_sim.common.files.check_outputs."""
    inputs: dict[str, str | list[Path] | list[str]] = {}
    if scene is not None:
        inputs["SCENE"] = str(resolve_scene_path(scene))
    inputs["--robot" if robot else "the robot model"] = model_files(robot or ROBOT_XML)
    inputs["the visitor model"] = model_files(HUMAN_XML)
    inputs[planner_flag] = plugin_sources(list(planners))
    return inputs

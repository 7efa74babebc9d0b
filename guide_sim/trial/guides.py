"""The guide registry: planner name -> a factory building that guide for a scene.

A new guide is one line in :data:`GUIDES` or a plug-in (docs/guides.md): a name
``package.module:Class`` names a class implementing the Guide protocol (planner/guide.py),
imported from Python's path or the current directory and built per trial with
``Class.from_scene(scene, config)`` when the class defines it, else ``Class(layout)`` with
the scene's planner.layout.Layout, in a process of its own behind a checked boundary
(guide_sim.plugins.plugin_guide). The trial loop, the study and the report take every name from this
registry; a plug-in's name is its ``package.module:Class`` text, in summaries and tables
alike.
"""

from __future__ import annotations

from collections.abc import Callable

from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import TrialConfig
from guide_sim.plugins.plugin_guide import PLUGIN_FORM, PluginGuide, load_plugin
from guide_sim.scene import Scene
from guide_sim.sim.plants.base_limits import base_limits
from guide_sim.trial.group import group_size
from planner.adaptive import AdaptivePlanner
from planner.apf import APFGuide
from planner.cost import GuidingMap
from planner.group import warm_group
from planner.guide import Guide
from planner.mcts_guide import MCTSPlanner, destination_keep_free
from planner.registry import Registry, is_entry_point
from planner.spots import WidenedMCTSPlanner

GuideFactory = Callable[[Scene, TrialConfig], Guide]


def _mcts(scene: Scene, config: TrialConfig) -> Guide:
    """The paper's multi-behavior guide: MCTS over leading and pointing (exactly the paper's
    two, whatever else is registered: the paper's tables stay reproducible)."""
    return MCTSPlanner(scene.layout, config.planner, config.prediction,
                       behaviors=(config.behaviors.leading, config.behaviors.pointing),
                       cost=config.cost, arrival_radius=scene.task.arrival_radius, name="mcts")


def _mcts_beckoning(scene: Scene, config: TrialConfig) -> Guide:
    """MCTS over leading, pointing and beckoning (planner.behaviors.BECKONING), with the arc turned
    about the visitor where it has no usable spot (planner/spots.py)."""
    behaviors = config.behaviors
    return WidenedMCTSPlanner(scene.layout, config.planner, config.prediction,
                       behaviors=(behaviors.leading, behaviors.pointing, behaviors.beckoning),
                       cost=config.cost, arrival_radius=scene.task.arrival_radius,
                       name="mcts-beckoning")


def _mcts_leading(scene: Scene, config: TrialConfig) -> Guide:
    """The ablation: the same search restricted to leading (what pointing adds), with the arc
    turned about the visitor where it has no usable spot (planner/spots.py)."""
    return WidenedMCTSPlanner(scene.layout, config.planner, config.prediction,
                       behaviors=(config.behaviors.leading,), cost=config.cost,
                       arrival_radius=scene.task.arrival_radius, name="mcts-leading")


def _mcts_adaptive(scene: Scene, config: TrialConfig) -> Guide:
    """MCTS over leading, pointing and beckoning for the visitor it guides: what the visitor
    perceives of each behavior in the model, and a belief over its kind (planner/adaptive.py;
    its assumptions are the keys ``planner.visitor_model.*``, ``planner.follower.*`` and
    ``planner.belief.*``)."""
    behaviors = config.behaviors
    guide = AdaptivePlanner(scene.layout, config.planner, config.prediction,
                            behaviors=(behaviors.leading, behaviors.pointing,
                                       behaviors.beckoning),
                            cost=config.cost, arrival_radius=scene.task.arrival_radius,
                            name="mcts-adaptive")
    if group_size(scene, config) > 1:  # its group's simulations compiled before the clock
        warm_group(guide)
    return guide


def _apf(scene: Scene, config: TrialConfig) -> Guide:
    """The baseline: an artificial potential field, leading only."""
    return APFGuide(scene.layout, config.apf, behavior=config.behaviors.leading,
                    guiding=GuidingMap.of(scene.layout, config.cost),
                    t_per_step=config.decision_period,
                    keep_free=destination_keep_free(scene.layout, scene.task.arrival_radius,
                                                    config.prediction.personal_distance))


def _plugin(name: str) -> GuideFactory:
    """A plug-in's factory, once ``load_plugin`` has checked it (one line naming what is
    wrong otherwise)."""
    load_plugin(name)
    return lambda scene, config: _plugin_guide(name, scene, config)


GUIDES: Registry[GuideFactory] = Registry("guide", {
    "mcts": _mcts,
    "mcts-beckoning": _mcts_beckoning,
    "mcts-leading": _mcts_leading,
    "mcts-adaptive": _mcts_adaptive,
    "apf": _apf,
}, error=GuideSimError, entry_points=_plugin, entry_text=f"a plug-in {PLUGIN_FORM}")
"""Built-in guides, in the order the report lists them; plug-ins by their
``package.module:Class`` name."""

__all__ = ["GUIDES", "PLUGIN_FORM", "check_guide", "file_safe", "is_plugin", "load_plugin",
           "make_guide", "plugin_sources"]


def is_plugin(name: str) -> bool:
    """Whether ``name`` names a plug-in (``package.module:Class``) rather than a built-in."""
    return is_entry_point(name)


def file_safe(name: str) -> str:
    """A planner name as a file-name part: a plug-in's ':' becomes '+' (which no module path
    or class name contains, so distinct names stay distinct)."""
    return name.replace(":", "+")


def check_guide(name: str, flag: str = "--planner") -> str:
    """Refuse an unknown guide name, or a plug-in that cannot be imported or does not
    implement the Guide protocol, with one line naming it and what is wrong."""
    if is_plugin(name):
        load_plugin(name, flag)
        return name
    return GUIDES.check(name, flag)


def _plugin_guide(name: str, scene: Scene, config: TrialConfig) -> Guide:
    return PluginGuide(name, scene, config, config.behaviors.all(),
                       base_limits(config.world.robot_xml).max_speed)


def make_guide(name: str, scene: Scene, config: TrialConfig) -> Guide:
    """The guide called ``name`` for ``scene``."""
    return GUIDES[check_guide(name)](scene, config)


def plugin_sources(names: tuple[str, ...] | list[str]) -> list[str]:
    """The module files of the plug-ins among ``names``: inputs of the command, which no
    output may overwrite."""
    return [src for n in names if is_plugin(n) and (src := load_plugin(n).source)]

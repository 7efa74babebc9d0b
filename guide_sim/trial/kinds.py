"""A trial's commands run with the executor of each behavior's execution kind.

Each kind (planner.behaviors.KINDS) names its executor as an entry point
(``package.module:Class``); :func:`executor_of` imports it the first time a trial executes the
kind, so that a new kind is its executor's file and its line in planner/behaviors.py, and no
list here grows. :class:`BehaviorExecutor` runs one trial's commands, each with the executor of
its behavior's kind.
"""

from __future__ import annotations

import functools

from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import TrialConfig
from guide_sim.scene import Scene
from guide_sim.sim.plants.plant import Plant
from guide_sim.trial.execution import Execution, ExecutionContext, ExecutorFactory, KindExecutor
from planner.behaviors import KINDS
from planner.guide import Command
from planner.registry import import_entry_point


@functools.cache
def _imported(entry_point: str) -> ExecutorFactory:
    try:
        factory = import_entry_point(entry_point)
    except (ImportError, AttributeError, ValueError) as e:
        raise GuideSimError(f"executor {entry_point!r}: cannot import it ({e})") from None
    if not callable(factory):
        raise GuideSimError(f"executor {entry_point!r}: not a class")
    return factory  # type: ignore[return-value]


def executor_of(kind: str) -> ExecutorFactory:
    """The executor class of execution kind ``kind`` (its entry point imported once); an
    unknown kind, or an executor that cannot be imported, is one GuideSimError line."""
    if kind not in KINDS:
        raise GuideSimError(KINDS.refusal(kind))
    return _imported(KINDS[kind].executor)


class BehaviorExecutor:
    """Executes one trial's commands on a plant, each with the executor of its behavior's
    kind: ``start`` at each decision, ``tick`` before every control period."""

    def __init__(self, scene: Scene, config: TrialConfig) -> None:
        self.context = ExecutionContext(scene, config)
        self._executors: dict[str, KindExecutor] = {}
        self._current: KindExecutor | None = None

    def executor(self, kind: str) -> KindExecutor:
        """The trial's executor of ``kind`` (built on first use)."""
        if kind not in self._executors:
            self._executors[kind] = executor_of(kind)(self.context)
        return self._executors[kind]

    def start(self, plant: Plant, cmd: Command) -> Execution:
        """Turn a decision into base waypoints, heading, gesture and speech."""
        self._current = self.executor(cmd.behavior.kind)
        return self._current.start(plant, cmd)

    def tick(self, plant: Plant) -> None:
        self.context.track(plant)
        if self._current is not None:
            self._current.tick(plant)

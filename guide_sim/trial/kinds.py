"""The executor of each execution kind, listed, and a trial's commands run with them.

:data:`EXECUTORS` lists the built-in executors, one line per kind of planner.behaviors.KINDS;
a new kind is its executor's line here (or ``EXECUTORS.register(kind, cls)`` at run time, with
``KINDS.register(kind, kind)``). :class:`BehaviorExecutor` runs one trial's commands, each
with the executor of its behavior's kind.
"""

from __future__ import annotations

from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import TrialConfig
from guide_sim.scene import Scene
from guide_sim.sim.plants.plant import Plant
from guide_sim.trial.beckoning import BeckoningExecutor
from guide_sim.trial.execution import (
    DriveExecutor,
    DriveThenGestureExecutor,
    Execution,
    ExecutionContext,
    ExecutorFactory,
    KindExecutor,
)
from planner.behaviors import BECKON, DRIVE, DRIVE_THEN_GESTURE
from planner.guide import Command
from planner.registry import Registry

EXECUTORS: Registry[ExecutorFactory] = Registry("execution kind", {
    DRIVE: DriveExecutor,
    DRIVE_THEN_GESTURE: DriveThenGestureExecutor,
    BECKON: BeckoningExecutor,
}, error=GuideSimError)
"""The executor of each execution kind: ``cls(context)`` executes behaviors of that kind."""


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
            self._executors[kind] = EXECUTORS[kind](self.context)
        return self._executors[kind]

    def start(self, plant: Plant, cmd: Command) -> Execution:
        """Turn a decision into base waypoints, heading, gesture and speech."""
        self._current = self.executor(cmd.behavior.kind)
        return self._current.start(plant, cmd)

    def tick(self, plant: Plant) -> None:
        self.context.track(plant)
        if self._current is not None:
            self._current.tick(plant)

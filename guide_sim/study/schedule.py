"""The order a study hands its trials to the workers: the longest first.

A study ends when its last trial does. Handed out in the order they were listed, a long trial
(MCTS in physics) drawn last keeps one worker busy while the others idle; handed out longest
first, the short trials (APF, kinematic) fill the gaps at the end: Graham's LPT rule ("Bounds
on multiprocessing timing anomalies", SIAM J. Appl. Math. 17(2), 1969), within 4/3 of the
shortest schedule on identical workers. The order changes no trial's result: each trial
depends on its task alone (seed, scene, configuration), whichever worker runs it when, and
the report reads trials.jsonl in any line order.

The estimate is relative, in units of one simulated second of MuJoCo physics, from the
trials in docs/results and one trial per guide and plant timed at this code (BENCHMARKS.md,
the study group).
"""

from __future__ import annotations

from guide_sim.scene import Scene
from guide_sim.study.worker import TrialTask

KINEMATIC_PLANT = 0.06
"""The kinematic plant's cost per simulated second, relative to physics' 1 (APF in scene1:
0.05 s for 72 s simulated kinematically against 0.21 s for 16 s in physics)."""
SEARCH = {"apf": 0.0, "mcts-leading": 0.28, "mcts": 0.63, "mcts-beckoning": 0.63,
          "mcts-adaptive": 0.63}
"""A guide's own decisions per simulated second at the default search budget, relative to
physics' 1 (MCTS in scene1: 0.13 s kinematic for 16 s simulated; the leading-only search
costs 0.45 of the full one in docs/results; mcts-adaptive's physics trials cost what mcts's
do per simulated second, 0.0229 s against 0.0231 s, medians of the model visitor's study at
91d0f9d). An MCTS guide's share scales with ``planner.iterations`` /
:data:`DEFAULT_ITERATIONS`."""
PLUGIN_SEARCH = 1.0
"""A plug-in guide's unknown cost: as much as physics, so that it starts early (a plug-in
that fails then fails before the other trials have run)."""
DEFAULT_ITERATIONS = 300
"""The search budget the :data:`SEARCH` shares were measured at (the paper's)."""
MEMBER = 0.3
"""Each member of a group beyond the guided visitor, as a share of the trial's cost per
simulated second (docs/results/groups at 91d0f9d: a group of five costs 2.0x a lone visitor
with apf, 2.3x with mcts-adaptive, medians per simulated second)."""
BYSTANDER = 0.15
"""Each bystander's walk per simulated second, relative to physics' 1 (APF with 0 and 8
bystanders in docs/results/bystanders)."""


def estimated_cost(task: TrialTask, scene: Scene) -> float:
    """How long ``task`` will take, relative to other trials (for the order only): the
    scene's time limit times the plant's, the guide's and the bystanders' cost per simulated
    second, and the group's members."""
    plant = KINEMATIC_PLANT if task.kinematic else 1.0
    search = SEARCH.get(task.planner, PLUGIN_SEARCH)
    if task.planner.startswith("mcts"):
        search *= task.config.planner.iterations / DEFAULT_ITERATIONS
    count = task.config.bystanders.count
    bystanders = BYSTANDER * (scene.bystanders if count < 0 else count)
    members = 1.0 + MEMBER * (task.config.group.size - 1)
    return scene.task.time_limit * (plant + search + bystanders) * members


def longest_first(tasks: list[TrialTask], scenes: dict[str, Scene]) -> list[TrialTask]:
    """``tasks`` by :func:`estimated_cost`, the longest first; tasks of equal estimates (the
    same scene, guide, plant and configuration) keep their order, so each kind of trial
    runs seed by seed."""
    return sorted(tasks, key=lambda t: -estimated_cost(t, scenes[t.scene]))

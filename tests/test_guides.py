"""The APF baseline's field, and kinematic trials comparing the guides."""

from __future__ import annotations

from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pytest

from guide_sim.scene import load_scene
from guide_sim.trial.loop import run_trial
from planner.apf import APFGuide

TRIALS = 30


def test_apf_heads_along_its_path_and_waits_for_a_lagging_visitor(scene1):
    apf = APFGuide(scene1.layout)
    robot = np.array([3.0, 5.0])
    v_near = apf.velocity(robot, np.array([2.0, 5.0]))
    assert np.linalg.norm(v_near) > 0.5
    wp = apf.guiding.robot_path(robot)[1]
    assert v_near @ (wp - robot) > 0  # towards its next waypoint
    v_far = apf.velocity(robot, np.array([1.0, 9.0]))  # visitor 4.5 m away: wait
    assert np.linalg.norm(v_far) == pytest.approx(0.0)
    v_mid = apf.velocity(robot, np.array([1.0, 7.5]))  # between follow and stop distance
    assert 0.0 < np.linalg.norm(v_mid) < np.linalg.norm(v_near)


def test_apf_is_pushed_away_from_an_avoid_area(scene1):
    apf = APFGuide(scene1.layout)
    # Just below the wet floor (y 5.0 .. 9.4 at x 7.2 .. 9.8), heading along its edge.
    robot = np.array([8.5, 4.6])
    v = apf.velocity(robot, robot + [-1.0, 0.0])
    rep = apf._repulsion(float(scene1.layout.lookup(scene1.layout.avoid_distance, robot)),
                         apf._avoid_grad[scene1.layout.to_cell(robot)], apf.params.k_avoid,
                         apf.params.avoid_range)
    assert rep[1] < 0 and np.linalg.norm(v) > 0  # pushed down, away from the area


def _summary(args):
    scene, planner, seed = args
    return run_trial(load_scene(scene), planner, seed, kinematic=True).summary


@pytest.fixture(scope="module")
def kinematic_study():
    jobs = [(s, p, k) for s in ("scene1", "scene3") for p in ("mcts", "mcts-leading", "apf")
            for k in range(TRIALS)]
    with ProcessPoolExecutor(2) as pool:
        out = list(pool.map(_summary, jobs))
    table = {}
    for s in ("scene1", "scene3"):
        for p in ("mcts", "mcts-leading", "apf"):
            rows = [r for r in out if r.scene == s and r.planner == p]
            table[s, p] = (np.mean([r.success for r in rows]),
                           np.mean([r.ambiguity_ratio for r in rows]))
    return table


@pytest.mark.parametrize("scene", ["scene1", "scene3"])
@pytest.mark.processes
def test_mcts_beats_leading_only_and_apf_in_kinematic_trials(kinematic_study, scene):
    """Measured (30 seeds 0-29, kinematic): success mcts 1.00, mcts-leading 1.00, apf 0.97
    in both scenes; ambiguity scene1: mcts 0.073, mcts-leading 0.130, apf 0.127;
    scene3: mcts 0.120, mcts-leading 0.221, apf 0.217 (paired mcts - apf: -0.053 +- 0.020
    and -0.098 +- 0.031 standard error)."""
    s_mcts, a_mcts = kinematic_study[scene, "mcts"]
    for other in ("mcts-leading", "apf"):
        s_o, a_o = kinematic_study[scene, other]
        assert s_mcts >= s_o
        assert a_mcts < a_o, (scene, other, a_mcts, a_o)


def test_guides_leave_the_destination_free_for_the_visitor(scene1):
    """Neither guide stands where a visitor keeping its personal distance could not arrive."""
    from guide_sim.config.trial_config import DEFAULT_CONFIG
    from guide_sim.trial.guides import make_guide
    from planner.mcts_guide import GuideSearchModel

    dest = np.asarray(scene1.destination.view_point)
    mcts = make_guide("mcts", scene1, DEFAULT_CONFIG)
    assert mcts.keep_free == pytest.approx(scene1.task.arrival_radius + 0.45 + 0.35 + 0.25)
    visitor = dest - [2.5, 0.0]
    cells = tuple(int(c) for c in scene1.layout.to_cell(np.array([visitor] * 3)))
    model = GuideSearchModel(mcts, cells, visitor, mcts.guiding.target_path(visitor, 1.2))
    acts = np.arange(model.n_actions)
    pos, ok = model.action_targets(np.full(acts.size, cells[-1]), acts)
    near = np.linalg.norm(pos - dest, axis=1) < mcts.keep_free
    assert near.any() and not ok[near].any()
    apf = make_guide("apf", scene1, DEFAULT_CONFIG)
    assert np.linalg.norm(apf.velocity(dest - [1.0, 0.0], dest - [2.0, 0.0])) < 0.2
    assert np.linalg.norm(apf.velocity(dest - [3.0, 0.0], dest - [4.0, 0.0])) > 0.5

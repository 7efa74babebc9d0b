"""mcts-adaptive guiding a group (planner/group_search.py, planner/group_rollouts.py), the
group keys' readers and the members' sampled people."""

from __future__ import annotations

import numpy as np
import pytest

from guide_sim.config.readers import unread
from guide_sim.config.trial_config import TrialConfig
from guide_sim.scene import load_scene
from guide_sim.trial.loop import run_trial
from planner import adaptive_rollouts
from planner.adaptive import AdaptivePlanner, AdaptiveSearchModel
from planner.behaviors import LEADING, POINTING
from planner.cost import CostParams
from planner.group import group_state
from planner.group_rollouts import simulate_group
from planner.guide import Observation
from planner.layout import _SEGMENT_T


@pytest.fixture(scope="module")
def planner(scene1) -> AdaptivePlanner:
    return AdaptivePlanner(scene1.layout, behaviors=(LEADING, POINTING),
                           arrival_radius=scene1.task.arrival_radius)


def _obs(planner, members_xy: np.ndarray, robot_xy: np.ndarray) -> Observation:
    l = planner.predictor.params.history
    hist = np.repeat(members_xy[:, None], l + 1, axis=1)
    return Observation(time=0.0, seed=1, visitor_history_xy=hist[0], robot_xy=robot_xy,
                       members_history_xy=hist[1:] if len(hist) > 1 else None)


@pytest.fixture(scope="module")
def calm(scene1) -> AdaptivePlanner:
    """The planner without the members' discomfort term (CostParams.w_disc = 0)."""
    return AdaptivePlanner(scene1.layout, behaviors=(LEADING, POINTING),
                           arrival_radius=scene1.task.arrival_radius,
                           cost=CostParams(w_disc=0.0))


def _group_costs(planner, g, robot, seed: int = 4, B: int = 64, D: int = 12,
                 member_steps: int = 0, plans=None) -> np.ndarray:
    """simulate_group's costs of ``B`` random plans for the group ``g`` (or of ``plans``:
    paths, lengths, behaviors, draws, follower, pairs), the members beside the anchor
    simulated for ``member_steps`` (0: to the depth)."""
    rng = np.random.default_rng(seed)
    cells = tuple(int(c) for c in g.cells[0])
    model = AdaptiveSearchModel(planner, cells, robot, planner.guiding.target_path(
        planner.layout.flat_centers()[cells[-1]], planner.spacing), p_follower=0.5)
    if plans is None:
        plans = (rng.integers(model.n_actions, size=(B, D)), rng.integers(1, 4, size=B),
                 rng.integers(len(planner.behaviors), size=(B, D)),
                 rng.random((B, g.cells.shape[0], D)), rng.random(B) < 0.5,
                 model.follower_pairs(B, rng))
    paths, lengths, behaviors, u, follower, pairs = plans
    cost = np.zeros(len(paths))
    simulate_group(paths, lengths, behaviors, u, follower, pairs, np.zeros(2), False, g.cells,
                   g.anchor, member_steps, robot, g.targets, g.n_goals,
                   *planner.rollout_model.arrays(),
                   planner.gestures, planner.shows, planner.sense, planner.sight_free,
                   planner.layout.sight_room, _SEGMENT_T, cost, False, np.full((1, 1, 2), np.nan),
                   np.full((1, 1, 2), np.nan))
    return cost


def test_a_crowded_member_other_than_the_guided_one_costs(planner, calm, scene1):
    """Member 1 standing beside the robot, the guided visitor 4 m from it (one step: neither
    the robot nor the visitor walks 1.4 m of it in that step): the discomfort term, member
    1's alone, makes the group's one-step simulations cost more than without it, by whole
    steps in its personal zone (w_disc * t_step each, over the 2 members); with member 1
    beside the visitor instead it adds nothing."""
    L = planner.layout
    start = np.asarray(scene1.task.human_start, float)
    centers = L.flat_centers()
    free = L.free_human.reshape(-1)

    def cell_at(xy):
        c = int(L.to_cell(np.asarray(xy, float)[None])[0])
        return centers[c] if free[c] else None

    robot = start + [4.0, 0.0]
    near = cell_at(robot + [0.0, 0.6])
    if near is None or cell_at(robot) is None:
        pytest.skip("no free cells beside the robot in this scene")
    obs = _obs(planner, np.stack([start, near]), robot)
    g, g_calm = group_state(planner, obs), group_state(calm, obs)
    crowded = _group_costs(planner, g, robot, D=1)
    without = _group_costs(calm, g_calm, robot, D=1)
    assert np.all(crowded >= without) and np.any(crowded > without)
    beside = cell_at(start + [0.0, 0.8])  # member 1 beside the guided visitor instead
    if beside is not None:
        obs = _obs(planner, np.stack([start, beside]), robot)
        np.testing.assert_array_equal(
            _group_costs(planner, group_state(planner, obs), robot, D=1),
            _group_costs(calm, group_state(calm, obs), robot, D=1))
    steps = (crowded - without) / (planner.cost.w_disc * planner.t_step / 2)
    np.testing.assert_allclose(steps, np.round(steps), atol=1e-9)


def test_identical_members_cost_as_one_visitor(calm, scene1):
    """Members standing where the visitor stands, drawing its draws: the group's simulations
    cost what the one visitor's do (each member's steps are the visitor's; the mean of equal
    costs) when members' discomfort is not charged (a lone visitor's cost has no such
    term)."""
    planner = calm
    start = np.asarray(scene1.task.human_start, float)
    robot = start + [1.0, 0.0]
    obs = _obs(planner, np.repeat(start[None], 3, axis=0), robot)
    g = group_state(planner, obs)
    assert g is not None and g.cells.shape[0] == 3 and g.anchor == 0
    cells = tuple(int(c) for c in g.cells[0])
    target = planner.guiding.target_path(start, planner.spacing)
    model = AdaptiveSearchModel(planner, cells, robot, target, p_follower=0.5)
    rng = np.random.default_rng(4)
    B, D = 64, 12
    n_act = model.n_actions
    paths = rng.integers(n_act, size=(B, D))
    lengths = rng.integers(0, 4, size=B)
    behaviors = rng.integers(len(planner.behaviors), size=(B, D))
    u = rng.random((B, D))
    follower = rng.random(B) < 0.5
    pairs = model.follower_pairs(B, rng)
    lead = np.array([0.3, -0.1])
    rm = planner.rollout_model
    for shown in (False, True):
        one = np.zeros(B)
        adaptive_rollouts.simulate(
            paths, lengths, behaviors, u, follower, pairs, lead, shown, model.cells, robot,
            target.points, *rm.arrays(), planner.gestures, planner.shows, planner.sense,
            planner.sight_free, planner.layout.sight_room, _SEGMENT_T, one, False,
            np.full((1, 1, 2), np.nan), np.full((1, 1, 2), np.nan))
        many = np.zeros(B)
        simulate_group(
            paths, lengths, behaviors, np.repeat(u[:, None], 3, axis=1), follower, pairs, lead,
            shown, g.cells, 0, D, robot, g.targets, g.n_goals, *rm.arrays(), planner.gestures,
            planner.shows, planner.sense, planner.sight_free, planner.layout.sight_room,
            _SEGMENT_T, many, False, np.full((1, 1, 2), np.nan), np.full((1, 1, 2), np.nan))
        np.testing.assert_allclose(many, one, rtol=1e-12, atol=1e-12)


def test_members_walking_on_with_the_anchor_cost_as_if_predicted_when_they_coincide(calm,
                                                                                    scene1):
    """Two identical members, identical draws, the other member predicted for k < D steps and
    then walking on with the anchor at its offset then (0 here): every simulation costs what
    it costs with both predicted to the depth; with k 0 or at least D nothing changes."""
    planner, start = calm, np.asarray(scene1.task.human_start, float)
    robot = start + [1.0, 0.0]
    g = group_state(planner, _obs(planner, np.repeat(start[None], 2, axis=0), robot))
    rng = np.random.default_rng(7)
    cells = tuple(int(c) for c in g.cells[0])
    model = AdaptiveSearchModel(planner, cells, robot, planner.guiding.target_path(
        start, planner.spacing), p_follower=0.5)
    B, D, k = 48, 12, 4
    plans = (rng.integers(model.n_actions, size=(B, D)), rng.integers(1, 4, size=B),
             rng.integers(len(planner.behaviors), size=(B, D)),
             np.repeat(rng.random((B, 1, D)), 2, axis=1), rng.random(B) < 0.5,
             model.follower_pairs(B, rng))
    full = _group_costs(planner, g, robot, plans=plans, member_steps=D)
    np.testing.assert_array_equal(_group_costs(planner, g, robot, plans=plans, member_steps=k),
                                  full)
    for to_the_end in (0, D + 1, 200):
        np.testing.assert_array_equal(
            _group_costs(planner, g, robot, plans=plans, member_steps=to_the_end), full)


def _walk_on_reference(planner, target, n_g, start_cell, robot_tr, anchor_tr, D, steps_to_go):
    """The numpy form of a member that stands its first step (draw 0: the move that stays)
    and then walks on with the anchor at its offset after that step: each step's C_final
    terms and discomfort at the anchor's traced position plus the offset, until the anchor
    or the member arrives; the steps still to go from there (from the anchor's place where
    that is no walkable cell) charged if neither does by depth D."""
    rm, L = planner.rollout_model, planner.layout
    s = rm.scalars
    t_step, spacing, w_d, k_d, w_t, w_aff, C_0 = (s[9], s[10], s[11], s[12], s[13], s[14],
                                                  s[15])
    w_disc, zone = s[22], s[23]

    def step(c, i, q, r):
        c += w_d * np.hypot(*(q - target[min(i + 1, n_g)])) / k_d
        if i + 1 > n_g:
            c += w_t * t_step
        if rm.avoid[int(L.to_cell(q[None])[0])]:
            c += w_aff * C_0
        if w_disc > 0 and np.hypot(*(q - r)) < zone:
            c += w_disc * t_step
        return c

    here = rm.centers[start_cell]
    cost = step(0.0, 0, here, robot_tr[0])
    offset = here - anchor_tr[0]
    for i in range(1, D):
        q = anchor_tr[i] + offset
        cost = step(cost, i, q, robot_tr[i])
        cell = int(L.to_cell(q[None])[0])
        if rm.arrived[cell] or rm.arrived[int(L.to_cell(anchor_tr[i][None])[0])]:
            return cost
    last = int(L.to_cell((anchor_tr[D - 1] + offset)[None])[0])
    if not np.isfinite(steps_to_go[last]):  # not walkable: the anchor's place
        last = int(L.to_cell(anchor_tr[D - 1][None])[0])
    extra = max(D + np.ceil(steps_to_go[last] / spacing) - n_g, 0) - max(D - n_g, 0)
    return cost + w_t * t_step * extra


def test_a_member_walks_on_with_the_anchor_at_its_offset_after_its_steps(planner, scene1):
    """The guided visitor as the anchor, a member 0.8 m beside it that stands its one
    predicted step (k = 1): from then on it is charged, step by step, at the anchor's
    position plus its offset after that step (its own target path, avoid areas and the
    robot's nearness), as the numpy reference charges it; the group's cost is the mean of
    the anchor's alone and the member's, wherever the anchor stands in the list."""
    L = planner.layout
    start = np.asarray(scene1.task.human_start, float)
    beside = L.flat_centers()[int(L.to_cell((start + [0.0, 0.8])[None])[0])]
    if not L.free_human.reshape(-1)[int(L.to_cell(beside[None])[0])]:
        pytest.skip("no free cell beside the start in this scene")
    robot = start + [1.0, 0.0]
    g = group_state(planner, _obs(planner, np.stack([start, beside]), robot))
    rm = planner.rollout_model
    c1 = int(g.cells[1, -1])
    assert rm.next_cell[c1, 0] == c1 and not np.any(rm.offsets[0])  # draw 0: it stays
    cells = tuple(int(c) for c in g.cells[0])
    model = AdaptiveSearchModel(planner, cells, robot, planner.guiding.target_path(
        start, planner.spacing), p_follower=0.5)
    rng = np.random.default_rng(11)
    B, D = 24, 10
    paths = rng.integers(model.n_actions, size=(B, D))
    lengths = rng.integers(1, 4, size=B)
    behaviors = rng.integers(len(planner.behaviors), size=(B, D))
    u = rng.random((B, 2, D))
    u[:, 1, 0] = 0.0
    follower = rng.random(B) < 0.5
    pairs = model.follower_pairs(B, rng)

    def run(m, member_steps, order=(0, 1), anchor=0):
        cost = np.zeros(B)
        robot_tr, anchor_tr = np.full((B, D, 2), np.nan), np.full((B, D, 2), np.nan)
        pick = list(order[:m])
        simulate_group(paths, lengths, behaviors, np.ascontiguousarray(u[:, pick]), follower,
                       pairs, np.zeros(2), False, np.ascontiguousarray(g.cells[pick]), anchor,
                       member_steps, robot, np.ascontiguousarray(g.targets[pick]),
                       g.n_goals[pick], *rm.arrays(), planner.gestures, planner.shows,
                       planner.sense, planner.sight_free, L.sight_room, _SEGMENT_T, cost, True,
                       robot_tr, anchor_tr)
        return cost, robot_tr, anchor_tr

    alone, robot_tr, anchor_tr = run(1, 0)
    group, robot_tr2, anchor_tr2 = run(2, 1)
    np.testing.assert_array_equal(robot_tr2, robot_tr)  # the member moves neither
    np.testing.assert_array_equal(anchor_tr2, anchor_tr)
    member = 2.0 * group - alone
    ref = [_walk_on_reference(planner, g.targets[1], int(g.n_goals[1]), c1, robot_tr[b],
                              anchor_tr[b], D, rm.steps_to_go) for b in range(B)]
    np.testing.assert_allclose(member, ref, rtol=1e-9, atol=1e-9)
    assert np.any(member != 2.0 * run(2, 0)[0] - alone)  # predicted, it walks its own way
    swapped = run(2, 1, order=(1, 0), anchor=1)  # the anchor listed second: the same
    np.testing.assert_array_equal(swapped[0], group)
    np.testing.assert_array_equal(swapped[2], anchor_tr)


def test_a_member_left_behind_costs_and_anchors_the_spots(planner, scene1):
    """A member far back on the way is the anchor, and every plan costs more with it."""
    start = np.asarray(scene1.task.human_start, float)
    dest = planner.layout.destination_xy
    ahead = start + 0.4 * (dest - start)
    L = planner.layout
    ahead = L.flat_centers()[int(L.to_cell(ahead[None])[0])]
    if not L.free_human.reshape(-1)[int(L.to_cell(ahead[None])[0])]:
        pytest.skip("no free cell on the straight way in this scene")
    robot = ahead + [0.8, 0.0]
    together = group_state(planner, _obs(planner, np.stack([ahead, ahead]), robot))
    behind = group_state(planner, _obs(planner, np.stack([ahead, start]), robot))
    assert together.anchor == 0 and behind.anchor == 1
    assert behind.n_goals[1] >= behind.n_goals[0]


def test_a_group_decision_plans_and_a_lone_visitor_never_builds_a_group(planner, scene1):
    start = np.asarray(scene1.task.human_start, float)
    robot = start + [1.0, 0.0]
    assert group_state(planner, _obs(planner, start[None], robot)) is None
    planner.reset()
    cmd = planner.command(_obs(planner, np.stack([start, start + [0.0, 0.7]]), robot))
    assert cmd.behavior in planner.behaviors and planner.group is None


def test_group_keys_are_read_only_by_group_trials():
    assert set(unread(["group.beta_gaze", "group.seed"], ["apf"], "model", False)) == {
        "group.beta_gaze", "group.seed"}
    assert unread(["group.beta_gaze", "group.seed"], ["apf"], "model", False, True) == {}
    assert unread(["group.size"], ["apf"], "model", False) == {}  # every trial reads it


def test_members_record_their_sampled_people():
    scene = load_scene("scene1")
    s = run_trial(scene, "apf", 2, config=TrialConfig().with_overrides(["group.size=3"]),
                  kinematic=True, visitor="sfm").summary
    assert set(s.member_samples) == {"1", "2"}
    assert set(s.member_samples["1"]) == set(s.visitor_sample)
    assert s.member_samples["1"] != s.member_samples["2"] != s.visitor_sample
    alone = run_trial(scene, "apf", 2, kinematic=True, visitor="sfm").summary
    assert alone.member_samples is None


def test_a_group_trials_guide_compiles_its_group_search_before_the_clock(monkeypatch, scene1):
    """make_guide builds mcts-adaptive for a group with the group's simulations compiled (once:
    the first decision's group_state does not again), and for a lone visitor without."""
    import planner.group as group
    from guide_sim.trial.guides import make_guide

    calls = []
    monkeypatch.setattr(group, "warm_up", lambda p: calls.append(p))
    lone = make_guide("mcts-adaptive", scene1, TrialConfig())
    assert calls == [] and not getattr(lone, "group_warm", False)
    guide = make_guide("mcts-adaptive", scene1, TrialConfig().with_overrides(["group.size=3"]))
    assert calls == [guide] and guide.group_warm
    start = np.asarray(scene1.task.human_start, float)
    assert group_state(guide, _obs(guide, np.stack([start, start + [0.0, 0.7]]),
                                   start + [1.0, 0.0])) is not None
    assert calls == [guide]

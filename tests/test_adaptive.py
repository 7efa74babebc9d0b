"""mcts-adaptive (planner/adaptive.py): perception in the model, the belief over the visitor's
kind, root sampling, and mcts left exactly as it was."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from guide_sim import cli
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.summary.metrics import longest_run
from guide_sim.trial.guides import make_guide
from guide_sim.trial.loop import run_trial
from planner import adaptive_rollouts, rollouts
from planner.adaptive import AdaptivePlanner, AdaptiveSearchModel
from planner.behaviors import LEADING, POINTING
from planner.guide import Observation
from planner.layout import _SEGMENT_T
from planner.mcts_guide import MCTSParams, MCTSPlanner
from planner.visitor_model import BeliefParams, update_belief


@pytest.fixture(scope="module")
def planner(scene1) -> AdaptivePlanner:
    return AdaptivePlanner(scene1.layout, behaviors=(LEADING, POINTING),
                           arrival_radius=scene1.task.arrival_radius)


def _free_points(layout, rng, n):
    free = np.flatnonzero(layout.free_human.reshape(-1))
    return layout.flat_centers()[rng.choice(free, n)]


def test_quality_is_zero_behind_a_wall_and_outside_the_field_of_view(planner):
    L = planner.layout
    rng = np.random.default_rng(0)
    a, b = _free_points(L, rng, 4000), _free_points(L, rng, 4000)
    sight = L.line_of_sight(a, b)
    assert sight.any() and (~sight).any()
    readable = 1.0 - planner.params.visitor_model.gesture_onset / planner.t_step
    for k in range(400):
        q_point = planner.quality(a[k], np.zeros(2), b[k], 1)  # standing: any direction
        q_lead = planner.quality(a[k], np.zeros(2), b[k], 0)
        if not sight[k]:
            assert q_point == q_lead == 0.0
        else:
            assert q_lead == 1.0 and q_point == pytest.approx(readable)
    # Walking straight away from the robot: not seen when leading (silent), seen within
    # earshot when pointing (speech turns the head), not beyond it.
    k = int(np.flatnonzero(sight & (np.linalg.norm(a - b, axis=1) > 1.0))[0])
    away = a[k] - b[k]
    assert planner.quality(a[k], away, b[k], 0) == 0.0
    d = float(np.linalg.norm(away))
    earshot = planner.params.visitor_model.earshot
    assert planner.quality(a[k], away, b[k], 1) == (pytest.approx(readable) if d <= earshot
                                                    else 0.0)
    assert planner.quality(a[k], -away, b[k], 0) == 1.0  # walking towards it


@pytest.mark.parametrize("scene_name", ["scene1", "scene2", "scene3"])
def test_the_sight_shortcut_answers_as_the_sampled_line_of_sight(scenes, scene_name):
    """From a cell centre, a robot within Layout.sight_room of it is seen without sampling the
    segment: the same q as the sampled test gives, for every pair (and the shortcut is
    taken for many)."""
    from planner.visitor_model import perceived_quality

    L = scenes[scene_name].layout
    ny, nx = L.shape
    centers, room = L.flat_centers(), L.sight_room
    rng = np.random.default_rng(3)
    cells = rng.choice(np.flatnonzero(L.sight_clearance.reshape(-1) > 0.0), 20000)
    robots = rng.uniform([0.0, 0.0], L.size, (20000, 2))
    free = L.sight_free
    grid = (_SEGMENT_T, nx, ny, L.cell, L.size[0], L.size[1])
    taken = 0
    for c, (rx, ry) in zip(cells, robots, strict=True):
        vx, vy = centers[c]
        # standing (sees all round), a gesture: q is 0 without a line of sight, else 0.6
        view = (vx, vy, 0.0, 0.0, rx, ry, True, -1.0, 5.0, 0.6, free)
        assert perceived_quality(*view, room[c], *grid) == \
            perceived_quality(*view, -np.inf, *grid)
        taken += bool(np.hypot(rx - vx, ry - vy) < room[c])
    assert taken > 2000


def test_root_sampling_draws_the_kinds_at_the_belief(planner, scene1):
    start = np.asarray(scene1.task.human_start, float)
    cells = tuple(int(c) for c in planner.predictor.snap(planner.layout.to_cell(
        np.repeat(start[None], 3, axis=0))))
    target = planner.guiding.target_path(start, planner.spacing)
    for p in (0.0, 0.2, 0.7, 1.0):
        model = AdaptiveSearchModel(planner, cells, start + [1.0, 0.0], target, p_follower=p)
        freq = model.kinds(200_000, np.random.default_rng(1)).mean()
        assert freq == pytest.approx(p, abs=0.005)
    weights = np.arange(1.0, len(planner.pairs) + 1.0)
    weights /= weights.sum()
    model = AdaptiveSearchModel(planner, cells, start + [1.0, 0.0], target, p_follower=0.5,
                                weights=weights)
    drawn = model.follower_pairs(200_000, np.random.default_rng(2))
    gaps = planner.pairs[:, 0]
    for g in np.unique(gaps):
        share = weights[gaps == g].sum()
        assert (drawn[:, 0] == g).mean() == pytest.approx(share, abs=0.005)
    assert ((drawn[:, 1] >= 0.0) & (drawn[:, 1] <= 1.0)).all()


def test_walkers_that_see_everything_are_the_papers_simulations(scene1):
    """With every simulation a walker, the field of view all round, the gesture readable at
    once and nothing blocking sight, q = 1 and the adaptive kernel is planner/rollouts.py's,
    bit for bit; a follower's simulations differ."""
    params = replace(MCTSParams(), visitor_model=replace(
        MCTSParams().visitor_model, field_of_view=2 * np.pi, gesture_onset=0.0))
    planner = AdaptivePlanner(scene1.layout, params, behaviors=(LEADING, POINTING),
                              arrival_radius=scene1.task.arrival_radius)
    planner.sight_free = np.ones_like(planner.sight_free)
    start = np.asarray(scene1.task.human_start, float)
    h = np.array([start - [0.6, 0.0], start - [0.3, 0.0], start])
    cells = tuple(int(c) for c in planner.predictor.snap(planner.layout.to_cell(h)))
    model = AdaptiveSearchModel(planner, cells, np.asarray(scene1.task.robot_start, float),
                                planner.guiding.target_path(start, planner.spacing),
                                p_follower=0.0)
    rng = np.random.default_rng(3)
    B, D = 64, planner.params.max_depth
    lengths = rng.integers(0, 5, B)
    paths = np.full((B, D), -1)
    for b in range(B):
        paths[b, :lengths[b]] = rng.integers(model.n_actions, size=lengths[b])
    behaviors, uniforms = model.draws(B, D, np.random.default_rng(4))
    dummy = np.full((1, 1, 2), np.nan)
    base, costs = np.zeros(B), {}
    rollouts.simulate(paths, lengths, behaviors, uniforms, model.cells, model.robot_xy,
                      model.target.points, *planner.rollout_model.arrays(), base, False, dummy,
                      dummy)
    pairs = model.follower_pairs(B, np.random.default_rng(5))
    for name, follower in (("walker", np.zeros(B, bool)), ("follower", np.ones(B, bool))):
        costs[name] = np.zeros(B)
        adaptive_rollouts.simulate(
            paths, lengths, behaviors, uniforms, follower, pairs, model.lead_xy, False,
            model.cells,
            model.robot_xy, model.target.points, *planner.rollout_model.arrays(),
            planner.gestures, planner.shows, planner.sense, planner.sight_free,
            planner.layout.sight_room, _SEGMENT_T, costs[name], False, dummy, dummy)
    np.testing.assert_array_equal(costs["walker"], base)
    assert not np.allclose(costs["follower"], base)


def _feed(planner: AdaptivePlanner, visitor: np.ndarray, robot: np.ndarray) -> list[float]:
    """Observe a track of positions (n, 2) per decision, the robot leading; the belief after
    each."""
    planner.reset()
    out = []
    l1 = planner.predictor.params.history + 1
    for k in range(len(visitor)):
        hist = visitor[max(0, k - l1 + 1):k + 1]
        hist = np.vstack([np.repeat(hist[:1], l1 - len(hist), axis=0), hist])
        obs = Observation(float(k), hist, robot[k], k)
        out.append(planner.observe(obs))
        planner.remember(obs, 0)
    return out


def _pursuit_track(layout, n=14, gap=1.5, speed=0.9):
    """A person pursuing a robot that drives along a free straight line far from the
    destination: it heads for where the robot was a step ago, keeping ``gap`` (independent of
    the planner's follower: other gap, no gain, continuous positions)."""
    rng = np.random.default_rng(5)
    for _ in range(2000):
        a = _free_points(layout, rng, 1)[0]
        ang = rng.uniform(0, 2 * np.pi)
        u = np.array([np.cos(ang), np.sin(ang)])
        end = a + u * (speed * n + 3.0)
        line = a + np.linspace(0, 1, 20)[:, None] * (end - a)
        far = np.linalg.norm(line - layout.destination_xy, axis=1).min() > 5.0
        if far and layout.inside_hall(end[None])[0] and layout.segment_clear(
                a[None], end[None], layout.free_human)[0]:
            break
    robot = np.array([a + u * (2.0 + speed * k) for k in range(n)])
    visitor = [a.copy()]
    for k in range(1, n):
        d = robot[k - 1] - visitor[-1]
        dist = np.linalg.norm(d)
        visitor.append(visitor[-1] + d / dist * min(max(dist - gap, 0.0), 1.3))
    return np.array(visitor), robot


@pytest.mark.parametrize("gap", [1.5, 2.8])
def test_belief_goes_to_follower_on_a_pursuit_track(planner, gap):
    """Whatever the person's gap in the literature's range, the belief finds the follower,
    and the weights of its (gap, delay) pairs lean to the gaps nearest the person's."""
    visitor, robot = _pursuit_track(planner.layout, gap=gap)
    beliefs = _feed(planner, visitor, robot)
    assert beliefs[-1] >= 0.8, beliefs
    gaps = planner.pairs[:, 0]
    mean_gap = float(planner.weights @ gaps)
    assert abs(mean_gap - gap) < abs(gaps.mean() - gap) or abs(mean_gap - gap) < 0.3, \
        (mean_gap, planner.weights)


def test_the_follower_matches_the_robots_step_and_never_walks_away(planner):
    """Velocity matching: at its gap behind a robot stepping (0.8, 0) it steps (0.8, 0) on
    average; with the robot standing within its gap it stands rather than back off."""
    from planner.visitor_model import follower_step_probabilities

    L, pr = planner.layout, planner.predictor
    free = np.flatnonzero(L.free_human.reshape(-1) & (L.clearance.reshape(-1) > 2.5))
    cur = int(free[len(free) // 2])
    c = planner.centers
    off = pr.kernel.offsets
    robot = c[cur] + [1.5, 0.0]
    moving = follower_step_probabilities(cur, c, off, pr.transitions.blocked, robot,
                                         np.array([0.8, 0.0]), 1.5, 0.5, 1.4, 0.3)
    np.testing.assert_allclose(moving @ off, [0.8, 0.0], atol=0.1)
    still = follower_step_probabilities(cur, c, off, pr.transitions.blocked, robot,
                                        np.zeros(2), 2.5, 0.5, 1.4, 0.3)
    assert off[np.argmax(still)] @ [1.0, 0.0] >= 0.0
    assert np.linalg.norm(still @ off) < 0.2


def test_belief_goes_to_walker_on_a_goal_walkers_track(planner, scene1):
    """A person walking the shortest way to the destination at 1.2 m a step while the robot
    stands where it started (it leads nobody)."""
    start = np.asarray(scene1.task.human_start, float)
    path = planner.guiding.target_path(start, 1.2).points
    far = np.linalg.norm(path - planner.layout.destination_xy, axis=1) > 4.5
    visitor = path[far]
    robot = np.repeat(np.asarray(scene1.task.robot_start, float)[None], len(visitor), axis=0)
    assert len(visitor) >= 6
    beliefs = _feed(planner, visitor, robot)
    assert beliefs[-1] <= 0.2, beliefs


def test_belief_goes_to_walker_with_the_goal_directed_visitor(scene1):
    """The model visitor walks the paper's prediction model to its goal (kinematic trials):
    on average over the decisions the belief leans to the walker."""
    means = [run_trial(scene1, "mcts-adaptive", seed, kinematic=True
                       ).summary.visitor_type_belief["mean"] for seed in range(3)]
    assert np.mean(means) < 0.5, means


def test_the_floor_keeps_the_belief_able_to_change_its_mind():
    params = BeliefParams(floor=0.05)
    p = 0.5
    for _ in range(50):
        p = update_belief(p, 1e-6, 0.9, params)
    assert p == pytest.approx(0.95)
    steps = 0
    while p > 0.5:
        p = update_belief(p, 0.3, 0.1, params)
        steps += 1
    assert steps <= 3, "a few steps the walker explains better turn the belief back"
    assert update_belief(0.3, 0.1, 0.9, BeliefParams(visitor_type="walker")) == 0.0
    assert update_belief(0.3, 0.9, 0.1, BeliefParams(visitor_type="follower")) == 1.0


@pytest.mark.parametrize("setting, message", [
    ("planner.belief.visitor_type=robot", "one of follower, infer, walker"),
    ("planner.belief.floor=0.6", "a number in [0, 0.5]"),
    ("planner.belief.floor=-0.1", "a number in [0, 0.5]"),
    ("planner.belief.step_noise=0", "a number in [0.01, 10] m"),
    ("planner.follower.gap_max=1.0", "at least gap (1.2 m)"),
    ("planner.follower.delay_max=0.2", "at least delay (0.5 s)")])
def test_bad_belief_settings_are_one_line_and_exit_2(tmp_path, capsys, setting, message):
    out = tmp_path / "s.json"
    rc = cli.main(["run", "scene1", "--planner", "mcts-adaptive", "--kinematic", "--set",
                   setting, "--summary", str(out)])
    err = capsys.readouterr().err.strip()
    assert rc == 2 and not out.exists()
    assert len(err.splitlines()) == 1 and setting.split("=")[0] in err and message in err, err


def test_mcts_ignores_the_adaptive_keys(scene1):
    """The paper's planner plans the same whatever the adaptive guide assumes."""
    other = DEFAULT_CONFIG.with_overrides([
        "planner.visitor_model.field_of_view=0.5", "planner.visitor_model.gesture_onset=0.9",
        "planner.belief.visitor_type=follower", "planner.follower.gap=3"])
    start = np.asarray(scene1.task.human_start, float)
    obs = Observation(0.0, np.repeat(start[None], 3, axis=0),
                      np.asarray(scene1.task.robot_start, float), 7)
    a = make_guide("mcts", scene1, DEFAULT_CONFIG).command(obs)
    b = make_guide("mcts", scene1, other).command(obs)
    assert a.behavior == b.behavior and np.array_equal(a.target_xy, b.target_xy)
    assert a.plan.visitor_type_belief is None
    np.testing.assert_array_equal(a.plan.robot_path, b.plan.robot_path)


def test_longest_run_counts_the_longest_stretch():
    assert longest_run(np.array([], bool)) == 0
    assert longest_run(np.array([0, 1, 1, 0, 1, 1, 1, 0], bool)) == 3
    assert longest_run(np.ones(5, bool)) == 5


@pytest.mark.parametrize("scene_name", ["scene1", "scene2", "scene3"])
def test_every_visitor_cell_has_a_usable_spot_after_widening(scenes, scene_name):
    """mcts holds its position where no spot about the visitor's way ahead is usable (about
    13 % of the free cells of each shipped hall); the adaptive planner (and mcts-beckoning and
    mcts-leading, planner/spots.py) turns the arc there,
    and every spot it offers is usable by the same rules (inside, clear, off the view point)."""
    scene = scenes[scene_name]
    L = scene.layout
    free = np.flatnonzero(L.free_human.reshape(-1))
    adaptive = make_guide("mcts-adaptive", scene, DEFAULT_CONFIG)
    paper = MCTSPlanner(L, behaviors=adaptive.behaviors,
                        arrival_radius=scene.task.arrival_radius).rollout_model
    rm = adaptive.rollout_model
    assert (~paper.arc_ok[free].any(axis=1)).mean() > 0.05
    assert rm.arc_ok[free].any(axis=1).all()
    for name in ("mcts-beckoning", "mcts-leading"):  # the same rule
        other = make_guide(name, scene, DEFAULT_CONFIG)
        assert other.rollout_model.arc_ok[free].any(axis=1).all(), name
    assert not make_guide("mcts", scene, DEFAULT_CONFIG).rollout_model.arc_ok[free].any(
        axis=1).all(), "mcts keeps the paper's rule"
    pos = rm.arc_xy[rm.arc_ok]
    beh = np.nonzero(rm.arc_ok)[1] // adaptive.offsets.size
    assert L.inside_hall(pos).all()
    assert (L.lookup(L.clearance, pos) > adaptive.clear[beh]).all()
    assert (np.linalg.norm(pos - L.destination_xy, axis=1) >= adaptive.keep_free).all()
    n_off = adaptive.offsets.size
    for b in range(len(adaptive.behaviors)):
        cols = slice(b * n_off, (b + 1) * n_off)
        kept = paper.arc_ok[:, cols].any(axis=1)
        assert np.array_equal(rm.arc_xy[kept, cols], paper.arc_xy[kept, cols]), \
            "a behavior's usable arc is left as it is"
        assert np.array_equal(rm.arc_ok[kept, cols], paper.arc_ok[kept, cols])


@pytest.mark.physics
def test_the_recording_plots_the_belief_the_summary_reports(tmp_path):
    """metrics/p_follower: one value per decision, whose last and mean are the summary's."""
    from guide_sim.recording.reader import read_recording

    rrd, out = tmp_path / "a.rrd", tmp_path / "a.json"
    assert cli.main(["run", "scene1", "--planner", "mcts-adaptive", "--record", str(rrd),
                     "--summary", str(out)]) == 0
    summary = json.loads(out.read_text())
    rec = read_recording(str(rrd))
    values = [v[0] for v in rec.values("metrics/p_follower", "Scalars:scalars")]
    assert len(values) == summary["decisions"]
    assert values[-1] == pytest.approx(summary["visitor_type_belief"]["final"])
    assert np.mean(values) == pytest.approx(summary["visitor_type_belief"]["mean"])
    assert all(0.0 <= v <= 1.0 for v in values) and len(set(values)) > 1


def test_kind_information_is_the_mutual_information_of_kind_and_move():
    """Zero when the belief is certain or the kinds predict alike; log 2 when they predict
    disjoint moves at p = 0.5 (one step then names the kind)."""
    from planner.visitor_model import kind_information

    w = np.array([0.7, 0.3, 0.0, 0.0])
    f = np.array([0.0, 0.0, 0.5, 0.5])
    assert kind_information(0.5, w, f) == pytest.approx(np.log(2.0))
    assert kind_information(0.0, w, f) == pytest.approx(0.0)
    assert kind_information(1.0, w, f) == pytest.approx(0.0)
    assert kind_information(0.3, w, w) == pytest.approx(0.0, abs=1e-12)
    mid = kind_information(0.5, w, np.array([0.4, 0.4, 0.1, 0.1]))
    assert 0.0 < mid < np.log(2.0)


def test_the_probe_rewards_root_actions_by_what_they_tell(planner, scene1):
    """With information_value > 0 each simulation's cost falls by the value times its root
    action's information; with 0 the costs are the plain ones."""
    start = np.asarray(scene1.task.human_start, float)
    h = np.array([start - [0.6, 0.0], start - [0.3, 0.0], start])
    cells = tuple(int(c) for c in planner.predictor.snap(planner.layout.to_cell(h)))
    target = planner.guiding.target_path(start, planner.spacing)
    model = AdaptiveSearchModel(planner, cells, start + [1.5, 0.0], target, p_follower=0.5,
                                lead_xy=np.array([0.8, 0.0]))
    info = model.information()
    assert info.shape == (model.n_actions,) and (info >= -1e-12).all() and info.max() > 0.0
    assert (info <= np.log(2.0) + 1e-9).all()
    B, D = 32, planner.params.max_depth
    paths = np.zeros((B, D), np.int64)
    paths[:, 0] = np.arange(B) % model.n_actions
    lengths = np.ones(B, np.int64)
    plain = model.simulate(paths, lengths, D, np.random.default_rng(0))
    valued = replace(planner.params, belief=replace(planner.params.belief,
                                                    information_value=2.0))
    old = planner.params
    try:
        planner.params = valued
        probed = model.simulate(paths, lengths, D, np.random.default_rng(0))
    finally:
        planner.params = old
    np.testing.assert_allclose(plain - probed, 2.0 * info[paths[:, 0]])


def test_the_followers_pursuit_is_compiled_before_the_first_decision(monkeypatch, scene1):
    """Building mcts-adaptive calls the belief's pursuit kernel once (its warm-up: the
    destination, where the follower walks as the walker, would not), so no trial's first
    pursuing step compiles it inside the trial's clock."""
    import planner.adaptive as adaptive

    calls = []
    real = adaptive.follower_pair_likelihoods

    def counted(*args):
        calls.append(args)
        return real(*args)

    monkeypatch.setattr(adaptive, "follower_pair_likelihoods", counted)
    guide = make_guide("mcts-adaptive", scene1, DEFAULT_CONFIG)
    assert len(calls) == 1
    likelihoods = calls[0][-5]  # the pairs it weighs
    assert likelihoods.shape == guide.pair_shares.shape

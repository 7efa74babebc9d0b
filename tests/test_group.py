"""Groups of visitors: the Moussaid et al. 2010 group forces, the group's metrics, the keys and
the scene table refused in one line, and a group trial."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from guide_sim.common.errors import GuideSimError, SceneError
from guide_sim.config.trial_config import TrialConfig
from guide_sim.scene import load_scene
from guide_sim.summary.group_metrics import left_behind, spread
from guide_sim.trial.group import group_starts
from guide_sim.trial.loop import run_trial
from guide_sim.visitors.group import group_forces
from guide_sim.visitors.group_params import GroupParams, speed_factor

P = GroupParams()


def test_gaze_slows_only_the_member_ahead():
    xy = np.array([[0.0, 0.0], [2.0, 0.0]])  # member 1 ahead of member 0 by 2 m
    v = np.array([[1.0, 0.0], [1.0, 0.0]])
    f = group_forces(xy, v, dataclasses.replace(P, beta_coherence=0.0))
    assert f[0, 0] == pytest.approx(0.0)  # the centre is ahead: no head turn
    # the centre is straight behind member 1: alpha = 180 - 90 deg
    assert f[1, 0] == pytest.approx(-P.beta_gaze * np.pi / 2)


def test_coherence_beyond_half_n_minus_one_and_repulsion_inside_d0():
    v = np.zeros((2, 2))
    far = group_forces(np.array([[0.0, 0.0], [0.0, 1.2]]), v, P)  # 0.6 m from the centre
    assert far[0] == pytest.approx([0.0, P.beta_coherence])
    near = group_forces(np.array([[0.0, 0.0], [0.0, 0.5]]), v, P)  # inside d0, 0.25 m off
    assert near[0] == pytest.approx([0.0, -P.beta_repulsion])
    apart = group_forces(np.array([[0.0, 0.0], [0.0, 0.9]]), v, P)
    assert apart == pytest.approx(np.zeros((2, 2)))


def test_speed_falls_with_group_size():
    assert speed_factor(1, P) == 1.0
    assert speed_factor(5, P) == pytest.approx((1.26 - 0.2) / 1.22)


def test_spread_and_left_behind():
    m = np.zeros((400, 3, 2))
    m[:, 1, 0], m[:, 2, 0] = 1.0, 2.0
    assert spread(m[:1])[0] == pytest.approx(2.0 / 3.0)
    assert left_behind(m, 0.02, 5.0, 5.0) == 0
    m[:, 2, 0] = 7.0  # 6 m from the nearest for 8 s
    assert left_behind(m, 0.02, 5.0, 5.0) == 1
    assert left_behind(m, 0.02, 5.0, 10.0) == 0


@pytest.mark.parametrize("value", ["0", "6", "2.5"])
def test_bad_group_size_names_the_key(value):
    with pytest.raises(GuideSimError, match=r"group\.size"):
        TrialConfig().with_overrides([f"group.size={value}"])


@pytest.mark.parametrize("value", ["0", "6", "2.5", "true"])
def test_bad_scene_group_size_names_the_key(tmp_path, value):
    text = load_scene("scene1").path
    path = tmp_path / "s.toml"
    path.write_text(Path(text).read_text() + f"\n[group]\nsize = {value}\n")
    with pytest.raises(SceneError, match=r"group\.size"):
        load_scene(str(path))


def test_scene_group_size_and_the_key_over_it(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(Path(load_scene("scene1").path).read_text() + "\n[group]\nsize = 4\n")
    scene = load_scene(str(path))
    assert len(group_starts(scene, TrialConfig())) == 4
    assert len(group_starts(scene, TrialConfig().with_overrides(["group.size=2"]))) == 2


def test_a_group_that_does_not_fit_names_the_scene():
    scene = load_scene("scene1")
    config = TrialConfig().with_overrides(["group.size=5", "group.d0=3.0"])
    with pytest.raises(GuideSimError, match="scene scene1: a group of 5"):
        group_starts(scene, config)


def test_group_starts_apart_on_free_ground():
    scene = load_scene("scene1")
    starts = group_starts(scene, TrialConfig().with_overrides(["group.size=5"]))
    assert starts[0] == pytest.approx(scene.task.human_start)
    gaps = np.linalg.norm(starts[:, None] - starts[None], axis=2) + np.eye(5) * 9
    assert gaps.min() >= 2 * scene.layout.human_radius
    assert scene.layout.lookup(scene.layout.free_human, starts).all()


def test_kinematic_group_trial_measures_every_member():
    scene = load_scene("scene1")
    config = TrialConfig().with_overrides(["group.size=3"])
    s = run_trial(scene, "apf", 1, config=config, kinematic=True).summary
    assert s.group_size == 3
    assert set(s.member_ambiguity_ratio) == {"0", "1", "2"}
    assert s.worst_ambiguity_ratio == max(s.member_ambiguity_ratio.values())
    assert s.success == (s.members_arrived == 3)
    assert s.collisions["robot_into_member"] == 0
    again = run_trial(scene, "apf", 1, config=config, kinematic=True).summary
    assert again.member_ambiguity_ratio == s.member_ambiguity_ratio


def test_two_members_walking_at_each_other_stop_a_body_gap_apart():
    """Members 0 and 1 sent through each other's place: their approach is removed once the
    next period would bring them closer than the body gap (then the sidestep is all that is
    left of it); members walking abreast beyond it keep their walk."""
    from guide_sim.visitors.group import SIGHT_T, force_constants, walk_members

    xy = np.array([[5.0, 5.0], [6.0, 5.02]])
    v = np.array([[1.0, 0.0], [-1.0, 0.0]])
    targets = np.array([[9.0, 5.0], [2.0, 5.02]])
    free = np.ones(40 * 40, bool)
    gap, closest = 0.6, np.inf
    for tick in range(200):
        walk_members(xy, v, targets, np.full(2, 10.0), tick * 0.02, 0.02, 1.0, 40.0, 40.0, 1.0,
                     gap, *force_constants(P), P.tau, P.max_speed, free, 40, 40, 0.25, 10.0,
                     10.0, free, SIGHT_T, np.ones((2, 2), bool), np.zeros((2, 2)))
        xy[0] += v[0] * 0.02  # member 0 is the plant's body: moved as commanded
        closest = min(closest, float(np.linalg.norm(xy[1] - xy[0])))
    assert closest >= gap - 0.03  # both move within the period
    abreast = np.array([[5.0, 5.0], [5.0, 5.7]])
    v = np.array([[1.0, 0.0], [1.0, 0.0]])
    quiet = dataclasses.replace(P, beta_gaze=0.0, beta_repulsion=0.0)
    walk_members(abreast, v, abreast + [0.02, 0.0], np.full(2, 0.02), 0.0, 0.02, 1.0, 40.0,
                 40.0, 1.0, gap, *force_constants(quiet), P.tau, P.max_speed, free, 40, 40,
                 0.25, 10.0, 10.0, free, SIGHT_T, np.ones((2, 2), bool), np.zeros((2, 2)))
    assert v == pytest.approx(np.array([[1.0, 0.0], [1.0, 0.0]]))


def test_members_keep_their_bodies_apart_in_a_trial():
    """A group of five walks without one member's body inside another's (their mocap bodies
    would shove the guided visitor's)."""
    from guide_sim.trial.guides import make_guide
    from guide_sim.trial.loop import ClosedLoop

    scene = load_scene("scene1")
    config = TrialConfig().with_overrides(["group.size=5"])
    guide = make_guide("apf", scene, config)
    loop = ClosedLoop(scene, 0, config=config, kinematic=True)
    while not loop.done:
        loop.step(guide.command(loop.observe()))
    m = loop.group.trajectory()
    gaps = np.linalg.norm(m[:, :, None] - m[:, None], axis=3) + np.eye(5) * 9
    assert gaps.min() >= 2 * scene.layout.human_radius


@pytest.mark.physics
def test_recording_draws_every_member_and_the_spread(tmp_path):
    from guide_sim.recording.reader import read_recording
    from guide_sim.recording.trial_log import record_trial

    config = TrialConfig().with_overrides(["group.size=3"])
    scene = load_scene("scene3")
    path = tmp_path / "g.rrd"
    plain = run_trial(scene, "apf", 2, config=config).summary
    recorded = record_trial(scene, "apf", 2, path, config=config).summary
    assert recorded.member_ambiguity_ratio == plain.member_ambiguity_ratio
    entities = read_recording(path).entities
    for j in (1, 2):
        assert f"world/group/member_{j}/trail" in entities
    assert "world/group/member_3/trail" not in entities
    assert "metrics/group_spread_m" in entities


def test_no_member_steps_towards_the_robot_inside_the_personal_gap():
    from guide_sim.visitors.group import member_velocity

    p = dataclasses.replace(P, tau=5.0, max_speed=3.0)
    near = member_velocity([-1.0, 0.5], (-1.0, 0.5), [0.0, 0.0], [1.0, 0.0], (0.0, 0.0), 1.05,
                           0.02, p)
    assert near == pytest.approx([0.0, 0.5])  # its approach removed, its sidestep kept
    far = member_velocity([-1.0, 0.0], (-1.0, 0.0), [0.0, 0.0], [3.0, 0.0], (0.0, 0.0), 1.05,
                          0.02, p)
    assert far == pytest.approx([-1.0, 0.0])


def test_velocity_relaxes_over_tau_and_stops_at_max_speed():
    from guide_sim.visitors.group import member_velocity

    v = member_velocity([0.0, 0.0], (1.0, 0.0), [0.0, 0.0], [9.0, 9.0], (0.0, 0.0), 1.0, 0.1, P)
    assert v == pytest.approx([0.1 / P.tau, 0.0])
    fast = member_velocity([0.0, 0.0], (0.0, 0.0), [0.0, 100.0], [9.0, 9.0], (0.0, 0.0), 1.0,
                           0.1, P)
    assert fast == pytest.approx([0.0, P.max_speed])


def test_members_behind_a_partition_pull_nobody_into_it():
    """scene2's pocket: a member inside it and two behind its back wall do not see each
    other, so no group force pulls the one inside towards the wall (it walks its own way);
    with the wall gone (open ground) the same three pull it towards them."""
    from guide_sim.visitors.group import in_view_of_each_other

    layout = load_scene("scene2").layout
    xy = np.array([[6.5, 5.0], [10.0, 4.6], [10.0, 5.4]])  # the back wall at x = 9
    seen = in_view_of_each_other(xy, layout)
    assert not seen[0, 1] and not seen[0, 2] and seen[1, 2] and seen.diagonal().all()
    v = np.array([[-1.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    inside = group_forces(xy, v, P, seen)
    assert inside[0] == pytest.approx([0.0, 0.0])
    assert group_forces(xy, v, P)[0, 0] > 0.0  # open ground: pulled east, to the others
    assert inside[1] == pytest.approx(group_forces(xy[1:], v[1:], P)[0])  # a pair of two


def _moussaid_forces(xy: np.ndarray, v: np.ndarray, params: GroupParams) -> np.ndarray:
    """The reference: Moussaid et al. 2010's gaze, coherence and repulsion about the centre of
    the whole group (equations 3-5), in numpy."""
    half = np.radians(params.vision_half_angle)
    to_centre = xy.mean(axis=0) - xy
    dist = np.linalg.norm(to_centre, axis=1)
    speed = np.linalg.norm(v, axis=1)
    cos = np.clip((v * to_centre).sum(axis=1) / (speed * dist), -1.0, 1.0)
    alpha = np.maximum(np.arccos(cos) - half, 0.0)
    out = -params.beta_gaze * alpha[:, None] * v
    out += np.where((dist > (len(xy) - 1) / 2)[:, None],
                    params.beta_coherence * to_centre / dist[:, None], 0.0)
    apart = xy[:, None] - xy[None]
    gap = np.linalg.norm(apart, axis=2)
    near = (gap > 1e-9) & (gap < params.d0)
    out += params.beta_repulsion * (np.where(near[..., None], apart / np.where(
        near, gap, 1.0)[..., None], 0.0)).sum(axis=1)
    return out


def test_forces_among_members_who_all_see_each_other_are_the_models():
    """Every member in view of every other (open ground): Moussaid et al.'s forces of the
    whole group."""
    rng = np.random.default_rng(3)
    for _ in range(20):
        xy, v = rng.uniform(0, 3, (5, 2)), rng.normal(0, 1, (5, 2))
        assert group_forces(xy, v, P, np.ones((5, 5), bool)) == pytest.approx(
            _moussaid_forces(xy, v, P), abs=1e-9)

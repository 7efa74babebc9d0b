"""The bench's own inputs: the generated hall of the growth group, the groups it knows."""

import pytest

from guide_sim.bench import GROUPS, SLOW_GROUPS, run
from guide_sim.bench.growth import generated_hall
from guide_sim.common.errors import GuideSimError
from guide_sim.scene import load_scene


def test_generated_hall_is_a_valid_scene_of_its_size(tmp_path):
    path = tmp_path / "hall.toml"
    path.write_text(generated_hall((40.0, 24.0)))
    scene = load_scene(path)
    assert scene.hall_size == (40.0, 24.0)
    assert len(scene.obstacles) >= 8
    # the destination's view point and both starts are where bodies fit
    layout = scene.layout
    for xy in (scene.destination.view_point, scene.task.human_start):
        assert layout.lookup(layout.free_human, xy)
    assert layout.lookup(layout.free_robot, scene.task.robot_start)
    assert scene.destination.view_point[0] > 0.9 * 40.0


def test_unknown_group_is_refused_and_slow_groups_are_groups():
    with pytest.raises(GuideSimError, match="--only: unknown group 'nope'"):
        run("nope")
    assert set(SLOW_GROUPS) <= set(GROUPS)


def test_the_command_line_names_every_group():
    from guide_sim.cli.bench import GROUP_NAMES

    assert tuple(GROUPS) == GROUP_NAMES


@pytest.mark.physics
def test_the_physics_timer_sees_every_step_and_puts_mj_step_back():
    import mujoco

    from guide_sim.bench.timing import physics_timer
    from guide_sim.sim.plants.mujoco_plant import MujocoPlant

    plant = MujocoPlant(load_scene("scene1"))
    step = mujoco.mj_step
    with physics_timer() as spent:
        t0 = plant.sim_time
        for _ in range(10):
            plant.advance()
    assert mujoco.mj_step is step
    assert plant.sim_time - t0 == pytest.approx(10 * plant.control_dt)
    assert spent[0] > 0.0
    with pytest.raises(RuntimeError), physics_timer():
        raise RuntimeError
    assert mujoco.mj_step is step


def test_group_latency_states_carry_every_member_of_the_largest_group():
    """The states decision_latency_by_group_size times: every decision of a kinematic APF
    trial of five, each with the four members' histories beside the visitor's."""
    from guide_sim.bench.group import GROUP_SCENE, GROUP_SIZES, _group_states
    from guide_sim.config.trial_config import DEFAULT_CONFIG

    config = DEFAULT_CONFIG.with_overrides({"group.size": max(GROUP_SIZES)})
    states = _group_states(load_scene(GROUP_SCENE), config)
    assert len(states) >= 10
    for obs in states:
        assert obs.members_history_xy.shape == (max(GROUP_SIZES) - 1,
                                                *obs.visitor_history_xy.shape)
    assert len({round(float(o.time), 6) for o in states}) == len(states)

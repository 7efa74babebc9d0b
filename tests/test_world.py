"""The physical world: scene compilation, stability, start poses, base and visitor control."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import mujoco
import numpy as np
import pytest

from guide_sim.common.rotations import wrap_angle
from guide_sim.scene import HUMAN_RADIUS, ROBOT_RADIUS, SCENES_DIR, AvoidArea, load_scene
from guide_sim.sim import names, robot_file, world
from guide_sim.sim.robot import RobotHandle, VisitorHandle

SCENE_FILES = sorted(SCENES_DIR.glob("*.toml"))


@pytest.fixture(scope="session")
def all_scenes():
    return {p.stem: load_scene(p) for p in SCENE_FILES}


@pytest.fixture(scope="session")
def models(all_scenes):
    return {name: world.build_model(s) for name, s in all_scenes.items()}


def _planar_extent(model: mujoco.MjModel, data: mujoco.MjData, root: int,
                   geom_ids: list[int]) -> float:
    """Largest horizontal distance [m] of the given geoms' surfaces from the root's z axis."""
    c = data.xpos[root][:2]
    far = 0.0
    for g in geom_ids:
        p, R, s = data.geom_xpos[g], data.geom_xmat[g].reshape(3, 3), model.geom_size[g]
        t = model.geom_type[g]
        if t == mujoco.mjtGeom.mjGEOM_BOX:
            corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                                for sz in (-1, 1)]) * s
            pts = p + corners @ R.T
            far = max(far, float(np.max(np.linalg.norm(pts[:, :2] - c, axis=1))))
        elif t in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
            ends = [p + R[:, 2] * s[1], p - R[:, 2] * s[1]]
            far = max(far, max(float(np.linalg.norm(e[:2] - c)) for e in ends) + s[0])
        else:
            far = max(far, float(np.linalg.norm(p[:2] - c)) + s[0])
    return far


def _collision_geoms(model: mujoco.MjModel, prefix: str) -> list[int]:
    return [g for g in range(model.ngeom)
            if model.body(model.geom_bodyid[g]).name.startswith(prefix)
            and (model.geom_contype[g] or model.geom_conaffinity[g])]


@pytest.mark.parametrize("path", SCENE_FILES, ids=lambda p: p.stem)
def test_every_scene_compiles_with_all_names(path: Path, models) -> None:
    m = models[path.stem]
    scene = load_scene(path)
    obj = mujoco.mjtObj
    for j in (*names.BASE_JOINTS, *names.HEAD_JOINTS, *names.VISITOR_JOINTS,
              *names.ARM_JOINTS["left"], *names.ARM_JOINTS["right"]):
        assert mujoco.mj_name2id(m, obj.mjOBJ_JOINT, j) >= 0, j
    for a in (*names.BASE_ACTUATORS, *names.HEAD_ACTUATORS, *names.VISITOR_ACTUATORS,
              *names.ARM_ACTUATORS["left"], *names.ARM_ACTUATORS["right"]):
        assert mujoco.mj_name2id(m, obj.mjOBJ_ACTUATOR, a) >= 0, a
    for s in (*names.HAND_SITE.values(), names.SPEAKER_SITE, names.GAZE_SITE):
        assert mujoco.mj_name2id(m, obj.mjOBJ_SITE, s) >= 0, s
    for c in (names.OVERVIEW_CAMERA, names.HEAD_CAMERA):
        assert mujoco.mj_name2id(m, obj.mjOBJ_CAMERA, c) >= 0, c
    for b in (names.BASE_BODY, names.TORSO_BODY, names.HEAD_BODY, names.VISITOR_BODY,
              *names.ARM_BODIES["left"], *names.ARM_BODIES["right"]):
        assert mujoco.mj_name2id(m, obj.mjOBJ_BODY, b) >= 0, b
    for g in (names.FLOOR, *names.WALLS, *(names.obstacle(i) for i in range(len(
            scene.obstacles))), *(names.board(b.name) for b in scene.boards),
            *(names.avoid_area(i) for i in range(len(scene.avoid)))):
        assert mujoco.mj_name2id(m, obj.mjOBJ_GEOM, g) >= 0, g
    assert mujoco.mj_name2id(m, obj.mjOBJ_KEY, names.HOME_KEYFRAME) >= 0
    assert 0.002 <= m.opt.timestep <= 0.005


def test_models_compile_alone_with_home_keyframe() -> None:
    robot = mujoco.MjModel.from_xml_path(str(robot_file.ROBOT_XML))
    human = mujoco.MjModel.from_xml_path(str(robot_file.HUMAN_XML))
    assert robot.nu == 17 and human.nu == 3
    d = mujoco.MjData(robot)
    mujoco.mj_resetDataKeyframe(robot, d, robot.key("home").id)
    mujoco.mj_forward(robot, d)
    assert d.ncon == 0  # no self-contact at home
    # realistic mass and height of the guide
    assert 50.0 < robot.body_subtreemass[robot.body("base").id] < 90.0
    top = max(d.geom_xpos[g][2] + robot.geom_rbound[g] for g in range(robot.ngeom)
              if robot.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE)
    assert 1.3 < top < 1.5


def test_footprints_fit_planner_radii(models) -> None:
    m = models["scene1"]
    d = world.make_data(m)
    r = _planar_extent(m, d, m.body(names.BASE_BODY).id, _collision_geoms(m, names.ROBOT_PREFIX))
    h = _planar_extent(m, d, m.body(names.VISITOR_BODY).id,
                       _collision_geoms(m, names.VISITOR_PREFIX))
    assert 0.25 < r <= ROBOT_RADIUS
    assert 0.15 < h <= HUMAN_RADIUS
    # the visitor is ~1.7 m tall
    vg = [g for g in range(m.ngeom) if m.geom_bodyid[g] == m.body(names.VISITOR_BODY).id]
    top = max(d.geom_xpos[g][2] + (m.geom_size[g][0] if m.geom_type[g] ==
              mujoco.mjtGeom.mjGEOM_SPHERE else 0.0) for g in vg)
    assert 1.6 < top < 1.8


@pytest.mark.parametrize("path", SCENE_FILES, ids=lambda p: p.stem)
def test_start_poses_are_qpos0_and_keyframe(path: Path, models, all_scenes) -> None:
    m, scene = models[path.stem], all_scenes[path.stem]
    t = scene.task
    robot, visitor = RobotHandle(m), VisitorHandle(m)
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)  # qpos0
    for data in (d, world.make_data(m)):
        x, y, yaw = robot.base_pose(data)
        assert (x, y) == pytest.approx(t.robot_start, abs=1e-9)
        assert wrap_angle(yaw - t.robot_heading) == pytest.approx(0.0, abs=1e-9)
        assert tuple(visitor.position(data)) == pytest.approx(t.human_start, abs=1e-9)
        # the bodies really are there (not just the joint values)
        assert data.xpos[robot.base_body][:2] == pytest.approx(t.robot_start, abs=1e-9)
        xaxis = data.xmat[robot.base_body].reshape(3, 3)[:, 0]
        assert math.atan2(xaxis[1], xaxis[0]) == pytest.approx(
            wrap_angle(t.robot_heading), abs=1e-9)
        assert data.xpos[visitor.body][:2] == pytest.approx(t.human_start, abs=1e-9)


def test_rotated_start_keeps_world_aligned_base_axes(all_scenes) -> None:
    scene = all_scenes["scene1"]
    scene = dataclasses.replace(scene, task=dataclasses.replace(
        scene.task, robot_heading=2.0, human_heading=-1.0))
    m = world.build_model(scene)
    d = world.make_data(m)
    robot = RobotHandle(m)
    d.qpos[robot.base_qpos_adr[0]] += 0.5  # +0.5 on base_x must move the body +0.5 in world x
    mujoco.mj_kinematics(m, d)
    assert d.xpos[robot.base_body][:2] == pytest.approx(
        (scene.task.robot_start[0] + 0.5, scene.task.robot_start[1]), abs=1e-9)
    assert robot.base_pose(d)[2] == pytest.approx(2.0, abs=1e-9)


@pytest.mark.parametrize("path", SCENE_FILES, ids=lambda p: p.stem)
@pytest.mark.physics
def test_zero_controls_stable_for_3s(path: Path, models, all_scenes) -> None:
    m, scene = models[path.stem], all_scenes[path.stem]
    d = world.make_data(m)
    d.ctrl[:] = 0.0
    robot, visitor = RobotHandle(m), VisitorHandle(m)
    for _ in range(round(3.0 / m.opt.timestep)):
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos)) and np.all(np.isfinite(d.qvel))
    assert [w.number for w in d.warning] == [0] * len(d.warning)
    w, h = scene.hall_size
    for body in (robot.base_body, visitor.body, m.body(names.HEAD_BODY).id):
        assert d.xmat[body].reshape(3, 3)[2, 2] > 0.99  # upright
        assert 0.0 < d.xpos[body][0] < w and 0.0 < d.xpos[body][1] < h
    x, y, _ = robot.base_pose(d)
    assert math.hypot(x - scene.task.robot_start[0], y - scene.task.robot_start[1]) < 0.01
    assert np.linalg.norm(visitor.position(d) - scene.task.human_start) < 0.01


@pytest.mark.parametrize("path", SCENE_FILES, ids=lambda p: p.stem)
@pytest.mark.physics
def test_noisy_controls_no_warnings(path: Path, models) -> None:
    """menagerie-style: random commands inside the control ranges for 1 s."""
    m = models[path.stem]
    d = world.make_data(m)
    rng = np.random.default_rng(0)
    lo, hi = m.actuator_ctrlrange.T
    for k in range(round(1.0 / m.opt.timestep)):
        if k % 25 == 0:
            d.ctrl[:] = rng.uniform(lo, hi) * 0.5
        mujoco.mj_step(m, d)
    assert np.all(np.isfinite(d.qpos))
    assert [w.number for w in d.warning] == [0] * len(d.warning)


@pytest.mark.physics
def test_base_reaches_commanded_pose_with_realistic_motion(models) -> None:
    m = models["scene1"]
    d = world.make_data(m)
    robot = RobotHandle(m)
    target, yaw = (7.0, 5.5), 1.2  # 4.5 m ahead, across the (non-colliding) wet floor
    dt = m.opt.timestep
    peak_speed, peak_acc, v_prev = 0.0, 0.0, np.zeros(2)
    for _ in range(round(10.0 / dt)):
        robot.drive_to(d, target, yaw)
        mujoco.mj_step(m, d)
        v = np.array(robot.base_velocity(d)[:2])
        peak_speed = max(peak_speed, float(np.linalg.norm(v)))
        peak_acc = max(peak_acc, float(np.linalg.norm(v - v_prev)) / dt)
        v_prev = v
    x, y, th = robot.base_pose(d)
    assert math.hypot(x - target[0], y - target[1]) < 0.05
    assert abs(math.degrees(wrap_angle(th - yaw))) < 3.0
    assert 1.3 < peak_speed <= 1.5 + 1e-3
    assert 0.8 < peak_acc < 2.5  # ~1-2 m/s^2 (force limits), not a teleport
    assert [w.number for w in d.warning] == [0] * len(d.warning)


@pytest.mark.physics
def test_visitor_reaches_commanded_position(models) -> None:
    m = models["scene1"]
    d = world.make_data(m)
    visitor = VisitorHandle(m)
    target = np.array([1.5, 9.5])
    peak = 0.0
    for _ in range(round(6.0 / m.opt.timestep)):
        err = target - visitor.position(d)  # a P controller with a braking profile
        dist = float(np.linalg.norm(err))
        speed = min(1.4, 2.0 * dist, math.sqrt(3.0 * dist))
        v = err / dist * speed if dist > 1e-9 else np.zeros(2)
        visitor.set_velocity(d, float(v[0]), float(v[1]))
        mujoco.mj_step(m, d)
        peak = max(peak, math.hypot(*visitor.velocity_xy(d)))
    assert np.linalg.norm(visitor.position(d) - target) < 0.05
    assert peak >= 1.3
    assert visitor.max_speed >= 1.3
    # faces where it walked (north)
    assert abs(wrap_angle(visitor.heading(d) - math.pi / 2)) < math.radians(5)


def test_boards_obstacles_and_avoid_patches(models, all_scenes) -> None:
    m, scene = models["scene1"], all_scenes["scene1"]
    d = world.make_data(m)
    for b in scene.boards:
        g = m.geom(names.board(b.name)).id
        assert d.geom_xpos[g][:2] == pytest.approx(b.position, abs=1e-9)
        front = d.geom_xmat[g].reshape(3, 3)[:, 0]  # panel normal
        to_view = np.array([*b.view_point, 0.0]) - np.array([*b.position, 0.0])
        assert front @ to_view / np.linalg.norm(to_view) > 0.999
        assert abs(front[2]) < 1e-9  # vertical panel
        assert d.geom_xpos[g] == pytest.approx(scene.panel_center(b.name))
    for i, o in enumerate(scene.obstacles):
        g = m.geom(names.obstacle(i)).id
        top = d.geom_xpos[g][2] + m.geom_size[g][2 if o.shape == "box" else 1]
        assert top == pytest.approx(o.height)
        assert m.geom_contype[g] and m.geom_conaffinity[g]
    for i, a in enumerate(scene.avoid):
        g = m.geom(names.avoid_area(i)).id
        assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0
        assert m.geom_type[g] == mujoco.mjtGeom.mjGEOM_MESH
        mesh = m.geom_dataid[g]
        adr, n = m.mesh_vertadr[mesh], m.mesh_vertnum[mesh]
        # vertices in the world: geom frame applied to the (recentred) mesh vertices
        v = m.mesh_vert[adr:adr + n] @ d.geom_xmat[g].reshape(3, 3).T + d.geom_xpos[g]
        poly = np.array(a.polygon)
        assert v[:, :2].min(axis=0) == pytest.approx(poly.min(axis=0), abs=1e-6)
        assert v[:, :2].max(axis=0) == pytest.approx(poly.max(axis=0), abs=1e-6)
        assert v[:, 2].max() < 0.01


def test_nonconvex_avoid_polygon_is_triangulated_exactly() -> None:
    ell = ((0.0, 0.0), (3.0, 0.0), (3.0, 1.0), (1.0, 1.0), (1.0, 3.0), (0.0, 3.0))
    verts, faces = world._prism_mesh(ell, 0.0, 0.01)
    v = np.array(verts).reshape(-1, 3)
    tris = np.array(faces).reshape(-1, 3)
    top = [t for t in tris if np.all(v[t, 2] > 0.005)]
    area = sum(0.5 * np.cross(v[t[1]] - v[t[0]], v[t[2]] - v[t[0]])[2] for t in top)
    assert area == pytest.approx(5.0)  # all top triangles counter-clockwise, none outside
    # closed, consistently oriented: the divergence theorem gives area * thickness
    vol = sum(np.dot(v[a], np.cross(v[b], v[c])) for a, b, c in tris) / 6.0
    assert vol == pytest.approx(0.05)


def test_scene_with_nonconvex_avoid_compiles(all_scenes) -> None:
    scene = dataclasses.replace(all_scenes["scene1"], avoid=(AvoidArea("L", (
        (5.0, 2.0), (9.0, 2.0), (9.0, 3.0), (6.0, 3.0), (6.0, 8.0), (5.0, 8.0))),))
    m = world.build_model(scene)
    assert m.geom(names.avoid_area(0)).contype[0] == 0


def test_export_mjcf_is_self_contained_and_reloads(tmp_path: Path, models, all_scenes) -> None:
    path = world.export_mjcf(all_scenes["scene2"], tmp_path / "scene2.xml")
    text = path.read_text()
    assert "file=" not in text
    m2 = mujoco.MjModel.from_xml_path(str(path))
    m = models["scene2"]
    assert (m2.nbody, m2.ngeom, m2.nq, m2.nu, m2.nmesh, m2.nkey) == (
        m.nbody, m.ngeom, m.nq, m.nu, m.nmesh, m.nkey)
    assert m2.key_qpos == pytest.approx(m.key_qpos)
    assert m2.qpos0 == pytest.approx(m.qpos0)
    assert m2.opt.timestep == m.opt.timestep


def test_build_model_hands_out_independent_copies_of_one_compile(tmp_path) -> None:
    """A process compiles a scene's model once: build_model hands out copies (a change to one
    reaches no other) equal to a fresh compile, and a robot file changed on disk is compiled
    again."""
    scene = load_scene("scene1")
    a, b = world.build_model(scene), world.build_model(scene)
    fresh = world.build_spec_with_home(scene).compile()
    assert a is not b
    for field in ("geom_size", "geom_pos", "body_mass", "actuator_gainprm", "key_qpos"):
        assert np.array_equal(getattr(a, field), getattr(fresh, field))
    a.geom_rgba[0, 3], a.opt.timestep = 0.5, 0.01
    assert b.geom_rgba[0, 3] == fresh.geom_rgba[0, 3] and b.opt.timestep == fresh.opt.timestep
    assert world.build_model(scene).opt.timestep == fresh.opt.timestep
    robot = tmp_path / "robot.xml"
    text = Path(robot_file.ROBOT_XML).read_text()
    robot.write_text(text)
    params = world.WorldParams(robot_xml=str(robot))
    base = mujoco.mj_name2id(fresh, mujoco.mjtObj.mjOBJ_GEOM, names.BASE_COLLISION)
    assert world.build_model(scene, params).geom_size[base, 0] == pytest.approx(0.30)
    wider = text.replace('name="base_collision" class="collision" type="cylinder" '
                         'size="0.30 0.16"', 'name="base_collision" class="collision" '
                         'type="cylinder" size="0.310 0.16"')
    assert wider != text
    robot.write_text(wider)
    assert world.build_model(scene, params).geom_size[base, 0] == pytest.approx(0.31)

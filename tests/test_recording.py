"""Recordings read back with rerun's own reader hold what the Recorder was asked to log."""

from __future__ import annotations

import os
from pathlib import Path

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from guide_sim.common import palette
from guide_sim.common.errors import GuideSimError
from guide_sim.common.rotations import xyzw_from_wxyz
from guide_sim.recording.blueprint import METRIC_PLOTS
from guide_sim.recording.bodies import STATE_FLUSH_TICKS
from guide_sim.recording.entities import body_entity
from guide_sim.recording.planner_drawing import fan_polygon, plan_colors
from guide_sim.recording.reader import RecordingContents, read_recording
from guide_sim.recording.writer import Recorder
from guide_sim.scene import HALL, Scene, load_scene
from guide_sim.sim import names
from guide_sim.sim.world import build_model, make_data
from planner.geometry import Polygon, triangulate_polygon

# A floor (world geom, not drawn as a body), a jointless pedestal welded to the world, and a
# free "agent" with one geom of each type plus a hinged arm, so gestures move a child body.
XML = """
<mujoco>
  <asset><mesh name="tet" vertex="0 0 0  0.2 0 0  0 0.2 0  0 0 0.2"/></asset>
  <worldbody>
    <geom name="floor" type="plane" size="10 10 0.1"/>
    <body name="pedestal" pos="3 3 0">
      <geom name="ped" type="box" size="0.2 0.2 0.5" pos="0 0 0.5"/>
    </body>
    <body name="agent" pos="1 1 0.5" euler="0 0 30">
      <freejoint/>
      <geom name="torso" type="box" size="0.2 0.15 0.3" rgba="0.2 0.4 0.8 1"/>
      <geom name="cap" type="capsule" size="0.05 0.2" pos="0.3 0 0" euler="0 60 20"/>
      <geom name="head" type="sphere" size="0.1" pos="0 0 0.45"/>
      <geom name="wheel" type="cylinder" size="0.1 0.03" pos="0 0.2 -0.3" euler="90 0 0"
            group="3"/>
      <geom name="tet" type="mesh" mesh="tet" pos="-0.3 0 0"/>
      <body name="arm" pos="0 0.25 0.2">
        <joint name="shoulder" type="hinge" axis="0 1 0" damping="0.1"/>
        <geom name="upper" type="capsule" fromto="0 0 0 0.3 0 0" size="0.04"/>
      </body>
    </body>
  </worldbody>
</mujoco>
"""
N_TICKS = STATE_FLUSH_TICKS + 37  # one full buffer flush plus a partial one at close
UTTERANCES = {1: "Please follow me.", 3: "Board C is over there, on the right."}


@pytest.fixture(scope="module")
def model() -> mujoco.MjModel:
    return mujoco.MjModel.from_xml_string(XML)


@pytest.fixture(scope="module")
def scene() -> Scene:
    return load_scene("scene1")


@pytest.fixture(scope="module")
def trial(tmp_path_factory: pytest.TempPathFactory, scene: Scene
          ) -> tuple[RecordingContents, dict[str, np.ndarray]]:
    """Record a short moving trial once; return what was read back and MuJoCo's truth."""
    path = tmp_path_factory.mktemp("rec") / "trial.rrd"
    model = mujoco.MjModel.from_xml_string(XML)
    model.opt.gravity[:] = 0.0  # keep the free body floating while it turns
    data = mujoco.MjData(model)
    data.qvel[:3] = [0.3, 0.1, 0.0]
    data.qvel[3:6] = [0.0, 0.0, 0.5]
    data.qvel[6] = 2.0
    truth = {"geom_xpos": [], "geom_xmat": [], "arm_xpos": []}
    with Recorder(path, model, scene) as rec:
        for i in range(N_TICKS):
            mujoco.mj_step(model, data)
            rec.log_state(data.time, data)
            truth["geom_xpos"].append(data.geom_xpos.copy())
            truth["geom_xmat"].append(data.geom_xmat.copy())
            truth["arm_xpos"].append(data.xpos[model.body("arm").id].copy())
            if i % 50 == 0:
                k = i // 50
                rec.log_scalars(data.time, {"distance": 1.0 + k, "p_destination": 0.25})
                rec.log_plan(data.time, robot_xy=np.array([[2.0, 5.0], [3.0, 5.5], [4.0, 6.0]]),
                             visitor_xy=np.array([[1.5, 6.0], [2.5, 6.0], [3.5, 6.2]]),
                             behaviors=["pointing", "leading", "leading"])
                rec.log_trail(data.time, np.array([[1.5, 6.0], [1.6, 6.0 + 0.1 * k]]))
                rec.log_target_path(data.time, np.array([[1.5, 6.0], [8.0, 9.5], [14.7, 6.0]]))
                if k in UTTERANCES:
                    rec.log_utterance(data.time, UTTERANCES[k])
        assert not path.exists()  # still the temporary file until close
    assert path.exists()
    assert [p.name for p in path.parent.iterdir()] == ["trial.rrd"]  # temp file renamed
    return read_recording(path), {k: np.array(v) for k, v in truth.items()}


@pytest.mark.physics
def test_static_scene_entities(trial: tuple[RecordingContents, dict], scene: Scene) -> None:
    rec, _ = trial
    for e in ["world", "world/hall/floor", "world/hall/walls", "world/avoid/0",
              *(f"world/hall/obstacles/{i}" for i in range(len(scene.obstacles))),
              *(f"world/boards/{b.name}" for b in scene.boards)]:
        assert e in rec.static_entities, e
    assert rec.values("world", "ViewCoordinates:xyz")
    for b in scene.boards:
        assert rec.values(f"world/boards/{b.name}", "Boxes3D:labels") == [[b.name]]
        # The panel stands where the MuJoCo world builds it, at the hall's board height.
        center = rec.values(f"world/boards/{b.name}", "Boxes3D:centers")[0][0]
        np.testing.assert_allclose(center, [*b.position, HALL.board_center_z], atol=1e-6)
    assert rec.values("world/avoid/0", "LineStrips3D:labels") == [["wet floor"]]
    # The avoid area's floor mesh is the scene polygon, tinted translucent.
    verts = np.array(rec.values("world/avoid/0", "Mesh3D:vertex_positions")[0])
    np.testing.assert_allclose(verts[:, :2], np.array(scene.avoid[0].polygon), atol=1e-6)
    alpha = np.array(rec.values("world/avoid/0", "Mesh3D:vertex_colors")[0]) & 0xFF
    assert np.all((alpha > 0) & (alpha < 255))
    assert rec.blueprints == 1


@pytest.mark.physics
def test_one_row_per_tick_per_moving_body(trial: tuple[RecordingContents, dict]) -> None:
    rec, _ = trial
    for body in ["world/bodies/agent", "world/bodies/arm"]:
        assert rec.rows[body] == {"sim_time": N_TICKS}
    # Geometry is static, in the body frame; a body welded to the world is logged once.
    for geom in ["agent/torso", "agent/cap", "agent/head", "agent/wheel", "agent/tet",
                 "arm/upper", "pedestal/ped"]:
        assert f"world/bodies/{geom}" in rec.static_entities, geom
    assert "world/bodies/pedestal" in rec.static_entities
    assert "world/bodies/pedestal" not in rec.rows
    assert not any("floor" in e for e in rec.entities if e.startswith("world/bodies"))
    assert rec.values("world/bodies/agent/wheel", "Cylinders3D:fill_mode") == [[1]]  # wire


@pytest.mark.physics
def test_logged_poses_reproduce_mujoco_geom_poses(trial: tuple[RecordingContents, dict],
                                                   model: mujoco.MjModel) -> None:
    """Body transform (per tick) composed with the static geom transform and the capsule's
    own offset must land on MuJoCo's capsule end point: checks the quaternion convention."""
    rec, truth = trial
    trans = np.array(rec.values("world/bodies/agent", "Transform3D:translation"))[:, 0]
    quat = np.array(rec.values("world/bodies/agent", "Transform3D:quaternion"))[:, 0]
    g_pos = np.array(rec.values("world/bodies/agent/cap", "Transform3D:translation")[0][0])
    g_quat = np.array(rec.values("world/bodies/agent/cap", "Transform3D:quaternion")[0][0])
    offset = np.array(rec.values("world/bodies/agent/cap", "Capsules3D:translations")[0][0])
    length = rec.values("world/bodies/agent/cap", "Capsules3D:lengths")[0][0]
    g = model.geom("cap").id
    for t in [0, N_TICKS // 2, N_TICKS - 1]:
        body = Rotation.from_quat(quat[t])  # scipy is scalar-last, like rerun
        start = trans[t] + body.apply(g_pos + Rotation.from_quat(g_quat).apply(offset))
        half = model.geom_size[g, 1]
        expected = truth["geom_xpos"][t, g] - half * truth["geom_xmat"][t, g].reshape(3, 3)[:, 2]
        np.testing.assert_allclose(start, expected, atol=1e-5)
        assert length == pytest.approx(2 * half)
    arm = np.array(rec.values("world/bodies/arm", "Transform3D:translation"))[:, 0]
    np.testing.assert_allclose(arm, truth["arm_xpos"], atol=1e-5)


@pytest.mark.physics
def test_utterances_scalars_plan(trial: tuple[RecordingContents, dict]) -> None:
    rec, _ = trial
    assert rec.values("log/speech", "TextLog:text") == [[t] for t in UTTERANCES.values()]
    n_decisions = len(range(0, N_TICKS, 50))
    dist = rec.values("metrics/distance", "Scalars:scalars")
    assert dist == [[1.0 + k] for k in range(n_decisions)]
    assert rec.rows["metrics/p_destination"] == {"sim_time": n_decisions}
    for e in ["planner/plan/robot", "planner/plan/visitor", "planner/target_path",
              "world/visitor_trail"]:
        assert rec.rows[e] == {"sim_time": n_decisions}, e
    colors = np.array(rec.values("planner/plan/robot", "Points3D:colors")[0], dtype=np.uint32)
    r, g, alpha = colors >> 24, (colors >> 16) & 0xFF, colors & 0xFF
    assert r[0] > 2 * g[0]  # step 0 is pointing: red
    assert g[1] > r[1] and g[2] > r[2]  # then leading: green
    assert alpha[0] > alpha[1] > alpha[2]  # fading with depth
    positions = np.array(rec.values("planner/plan/robot", "Points3D:positions")[0])
    np.testing.assert_allclose(positions[:, :2], [[2.0, 5.0], [3.0, 5.5], [4.0, 6.0]])


def test_plan_colors_palette() -> None:
    c = plan_colors(["pointing", "leading", "waiting", "waiting"])
    red = palette.rgb8(palette.behavior_color("pointing"))
    assert red[0] > 200 and red[1] < 60 and red[2] < 60  # the paper's red for pointing
    assert tuple(c[0, :3]) == red and c[0, 3] == 255
    assert tuple(c[2, :3]) != tuple(c[1, :3])  # unknown names get their own fixed color
    np.testing.assert_array_equal(plan_colors(["waiting"]), plan_colors(["waiting"]))
    assert c[3, 3] < c[2, 3]


def test_triangulation_covers_non_convex_polygon() -> None:
    l_shape = np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 3], [0, 3]], dtype=float)
    for poly in (l_shape, l_shape[::-1]):  # either winding
        tris = triangulate_polygon(poly)
        assert tris.shape == (len(poly) - 2, 3)
        a, b, c = (poly[tris[:, k]] for k in range(3))
        u, v = b - a, c - a
        areas = 0.5 * np.abs(u[:, 0] * v[:, 1] - u[:, 1] * v[:, 0])
        assert areas.sum() == pytest.approx(6.0)  # 4x1 + 1x2
        assert Polygon(tuple(map(tuple, poly))).contains((a + b + c) / 3).all()


def test_quaternion_helper() -> None:
    np.testing.assert_array_equal(xyzw_from_wxyz(np.array([1.0, 2, 3, 4])), [2, 3, 4, 1])


@pytest.mark.parametrize("bad", ["missing_dir/out.rrd", "a_file/out.rrd", "."])
def test_bad_path_raises_and_creates_nothing(tmp_path: Path, model: mujoco.MjModel,
                                             scene: Scene, bad: str) -> None:
    (tmp_path / "a_file").write_text("x")
    before = sorted(p.name for p in tmp_path.rglob("*"))
    path = tmp_path / bad
    with pytest.raises(GuideSimError, match=r": --record: "):
        Recorder(path, model, scene)
    assert sorted(p.name for p in tmp_path.rglob("*")) == before


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes through directory permissions")
def test_unwritable_directory(tmp_path: Path, model: mujoco.MjModel, scene: Scene) -> None:
    ro = tmp_path / "ro"
    ro.mkdir(mode=0o500)
    try:
        with pytest.raises(GuideSimError, match="not writable"):
            Recorder(ro / "out.rrd", model, scene)
        assert list(ro.iterdir()) == []
    finally:
        ro.chmod(0o700)


def test_directory_refusing_files(model: mujoco.MjModel, scene: Scene) -> None:
    """As root, permission bits do not stop writes; sysfs refuses new files regardless."""
    sysfs = Path("/sys/kernel")
    if not sysfs.is_dir():
        pytest.skip("no sysfs")
    before = sorted(p.name for p in sysfs.iterdir())
    with pytest.raises(GuideSimError, match=r"/sys/kernel/out\.rrd: --record: "):
        Recorder(sysfs / "out.rrd", model, scene)
    assert sorted(p.name for p in sysfs.iterdir()) == before


def test_exception_inside_with_leaves_nothing(tmp_path: Path, model: mujoco.MjModel,
                                              scene: Scene) -> None:
    path = tmp_path / "crash.rrd"
    data = mujoco.MjData(model)
    with pytest.raises(RuntimeError, match="boom"), Recorder(path, model, scene) as rec:
        rec.log_state(0.0, data)
        assert list(tmp_path.iterdir()) == []  # encoded in memory until close
        raise RuntimeError("boom")
    assert list(tmp_path.iterdir()) == []


def test_close_is_idempotent_and_recorders_are_isolated(tmp_path: Path, model: mujoco.MjModel,
                                                        scene: Scene) -> None:
    data = mujoco.MjData(model)
    a, b = Recorder(tmp_path / "a.rrd", model, scene), Recorder(tmp_path / "b.rrd", model, scene)
    for i in range(3):
        a.log_state(0.1 * i, data)
    b.log_utterance(0.0, "only in b")
    a.close()
    a.close()
    b.close()
    ra, rb = read_recording(tmp_path / "a.rrd"), read_recording(tmp_path / "b.rrd")
    assert ra.rows["world/bodies/agent"] == {"sim_time": 3}
    assert "world/bodies/agent" not in rb.rows
    assert "log/speech" not in ra.entities and rb.rows["log/speech"] == {"sim_time": 1}
    with pytest.raises(RuntimeError, match="closed"):
        a.log_state(1.0, data)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.rrd", "b.rrd"]


@pytest.mark.physics
def test_blueprint_has_3d_top_down_one_plot_per_metric_and_speech(
        trial: tuple[RecordingContents, dict]) -> None:
    rec, _ = trial
    plots = {("TimeSeries", label) for _, label in METRIC_PLOTS}
    assert rec.views == {("3D", "hall"), ("3D", "top-down"), ("TextLog", "speech")} | plots
    assert len(plots) == len(METRIC_PLOTS) == 6, "one plot per metric, none shared"


def test_body_entity_turns_attach_prefixes_into_levels() -> None:
    assert body_entity("robot/left_forearm") == "world/robot/left_forearm"
    assert body_entity("visitor/visitor") == "world/visitor/visitor"
    assert body_entity("agent") == "world/bodies/agent"


@pytest.fixture(scope="module")
def scene_recording(tmp_path_factory: pytest.TempPathFactory, scene: Scene
                    ) -> tuple[RecordingContents, mujoco.MjModel]:
    """A few ticks of the real scene model (robot and visitor attached with prefixes)."""
    model = build_model(scene)
    data = make_data(model)
    path = tmp_path_factory.mktemp("scene_rec") / "s.rrd"
    with Recorder(path, model, scene) as rec:
        for _ in range(5):
            mujoco.mj_step(model, data)
            rec.log_state(data.time, data)
    return read_recording(path), model


@pytest.mark.physics
def test_robot_and_visitor_parts_form_a_tree(
        scene_recording: tuple[RecordingContents, mujoco.MjModel]) -> None:
    rec, model = scene_recording
    assert not any("\\" in e for e in rec.entities), "no escaped slash in any entity path"
    body_names = [model.body(b).name for b in range(1, model.nbody)]
    robot = {n for n in body_names if n.startswith(names.ROBOT_PREFIX)}
    robot_drawn = {n for n in robot if (model.geom_bodyid == model.body(n).id).any()}
    moving = {e for e in rec.rows if e.startswith("world/robot/")}
    assert moving == {f"world/{n}" for n in robot_drawn}  # every robot body, one level down
    assert {"world/robot/base", "world/robot/left_forearm", "world/robot/right_wrist",
            "world/visitor/visitor"} <= moving | set(rec.rows)
    for e in moving:
        assert rec.rows[e] == {"sim_time": 5}
        assert e.count("/") == 2
    # Geoms sit below their body, without repeating the prefix.
    geoms = [e for e in rec.static_entities if e.startswith("world/robot/left_forearm/")]
    assert geoms and not any("robot" in e.split("/", 3)[3] for e in geoms)
    # The hall's own bodies are drawn once, by the scene part (not as MuJoCo bodies too).
    assert not any(e.startswith("world/bodies/") for e in rec.entities)


def test_fan_apex_angle_and_colour(tmp_path: Path, model: mujoco.MjModel, scene: Scene) -> None:
    visitor, robot, theta = np.array([2.0, 3.0]), np.array([4.0, 5.0]), np.pi / 3
    path = tmp_path / "fan.rrd"
    with Recorder(path, model, scene) as rec:
        rec.log_fan(1.0, visitor_xy=visitor, robot_xy=robot, theta_m=theta, behavior="pointing")
        rec.log_fan(2.0, visitor_xy=visitor, robot_xy=robot, theta_m=theta, behavior="leading")
        rec.log_fan(3.0, visitor_xy=visitor, robot_xy=robot, theta_m=theta, behavior=None)
    contents = read_recording(path)
    verts = np.array(contents.values("planner/fan", "Mesh3D:vertex_positions")[0])
    np.testing.assert_allclose(verts[0, :2], visitor)  # apex at the visitor
    arc = verts[1:, :2] - visitor
    np.testing.assert_allclose(np.linalg.norm(arc, axis=1), np.linalg.norm(robot - visitor))
    ang = np.arctan2(arc[:, 1], arc[:, 0]) - np.arctan2(*(robot - visitor)[::-1])
    assert ang.min() == pytest.approx(-theta / 2) and ang.max() == pytest.approx(theta / 2)
    assert np.all(verts[:, 2] > 0) and np.all(verts[:, 2] < 0.05)  # on the floor
    colors = np.array(contents.values("planner/fan", "Mesh3D:vertex_colors"), dtype=np.uint32)
    rgb = [tuple(int(c >> s) & 0xFF for s in (24, 16, 8)) for c in colors[:, 0]]
    assert rgb == [palette.rgb8(palette.behavior_color(b)) for b in ("pointing", "leading")]
    assert contents.values("planner/fan", "LineStrips3D:labels") == [["pointing"], ["leading"]]
    assert contents.rows["planner/fan"]["sim_time"] >= 3  # the third call clears it


def test_fan_polygon_is_symmetric_about_visitor_to_robot() -> None:
    poly = fan_polygon(np.zeros(2), np.array([0.0, 2.0]), np.pi / 2)
    arc = poly[1:]
    np.testing.assert_allclose(arc[:, 0], -arc[::-1, 0], atol=1e-12)  # mirror about +y
    np.testing.assert_allclose(arc[0], [np.sqrt(2), np.sqrt(2)])
    close = fan_polygon(np.zeros(2), np.array([0.1, 0.0]), np.pi / 3)
    assert np.linalg.norm(close[1]) == pytest.approx(0.5)  # at least FAN_MIN_RADIUS

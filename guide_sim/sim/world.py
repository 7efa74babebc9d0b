"""Scene + a robot model + the visitor model (human.xml) -> one MuJoCo model (mujoco.MjSpec).

The hall: a floor, four walls just outside ``scene.hall_size``, the obstacles at their heights,
the boards as named vertical panels facing their view points, and the avoid areas as tinted
floor patches that do not collide (a visitor does not see them; the robot's planner does).
The robot (the shipped robot.xml, or the file of WorldParams.robot_xml, which must carry the
names of docs/robot-model.md) and the visitor are attached with the prefixes of
``guide_sim.names``; both shipped models are package data (guide_sim.common.package_data).

Start poses: the root joints of robot and visitor are world-aligned planar joints (slide x,
slide y, hinge yaw), so their qpos are world coordinates [m, m, rad]. Each root body is placed
at its start pose and the joints' ``ref`` is set to that pose, so ``qpos0`` *is* the start
(``mj_resetData`` and a viewer opening the exported file show the task's initial state); the
``home`` keyframe additionally puts the arms at rest.

Timestep: 4 ms with the implicitfast integrator (velocity-dependent forces, i.e. the servos'
damping and the base's velocity actuators, are integrated implicitly). The stiffest element is
the wrist servo (kp 40 N m/rad on ~0.02 kg m^2: ~45 rad/s, omega*dt = 0.18, far inside the
stability limit of 2); contacts keep MuJoCo's default 20 ms time constant (needs dt <= 10 ms).
At 2 ms the full scene ran at ~80x real time on the 2-core reference machine, short of the
100x target; 4 ms gives ~150x with the same settled behaviour (tests check settling, tracking
and stability at this step).
"""

from __future__ import annotations

import copy
import functools
import math
from pathlib import Path

import mujoco
import numpy as np

from guide_sim.common import palette
from guide_sim.common.files import atomic_write_text
from guide_sim.common.rotations import yaw_quat_wxyz
from guide_sim.scene import Scene
from guide_sim.sim import mujoco_log, names
from guide_sim.sim.params import DEFAULT_PARAMS, WorldParams
from guide_sim.sim.robot_file import HUMAN_XML, load_robot, robot_path
from planner.geometry import triangulate_polygon

mujoco_log.install()  # MuJoCo's warnings to logging: no MUJOCO_LOG.TXT in the user's directory

def _static_geom(world: mujoco.MjsBody, name: str, gtype: mujoco.mjtGeom, size: list[float],
                 pos: list[float], rgba: tuple[float, ...], yaw: float = 0.0) -> mujoco.MjsGeom:
    """A named static geom in its own static body of the same name.

    One body per wall / obstacle keeps MuJoCo's body-level broad phase tight (one world body
    holding every geom would overlap every moving body and cost ~40% of a step).
    """
    body = world.add_body(name=name, pos=pos, quat=yaw_quat_wxyz(yaw))
    return body.add_geom(name=name, type=gtype, size=size, rgba=list(rgba))


def _prism_mesh(polygon: tuple[tuple[float, float], ...], z0: float,
                z1: float) -> tuple[list[float], list[int]]:
    """Closed, outward-oriented triangle mesh of a vertical prism over ``polygon``."""
    poly = np.asarray(polygon, dtype=float)
    area = 0.5 * float(np.sum(poly[:, 0] * np.roll(poly[:, 1], -1)
                              - np.roll(poly[:, 0], -1) * poly[:, 1]))
    if area < 0:
        poly = poly[::-1]
    n = len(poly)
    verts = np.concatenate([np.c_[poly, np.full(n, z0)], np.c_[poly, np.full(n, z1)]])
    faces: list[int] = []
    for a, b, c in triangulate_polygon(poly):
        faces += [n + a, n + b, n + c]  # top, normal +z
        faces += [a, c, b]  # bottom, normal -z
    for i in range(n):
        j = (i + 1) % n
        faces += [i, j, n + j, i, n + j, n + i]  # side quad, outward for a CCW polygon
    return verts.reshape(-1).tolist(), faces


def _place_root(spec: mujoco.MjSpec, body_name: str, joint_names: tuple[str, str, str],
                xy: tuple[float, float], yaw: float) -> None:
    """Put a planar root at its start pose so that qpos = world (x, y, yaw) and qpos0 = start.

    The body sits at the start pose (rotated by ``yaw``); the slide axes are expressed in that
    rotated frame so they stay along world x / y; each joint's ``ref`` is the start value.
    """
    body = spec.body(body_name)
    body.pos = [xy[0], xy[1], 0.0]
    body.quat = yaw_quat_wxyz(yaw)
    c, s = math.cos(yaw), math.sin(yaw)
    jx, jy, jyaw = (spec.joint(n) for n in joint_names)
    jx.axis, jx.ref = [c, -s, 0.0], xy[0]
    jy.axis, jy.ref = [s, c, 0.0], xy[1]
    jyaw.axis, jyaw.ref = [0.0, 0.0, 1.0], yaw


def _add_hall(spec: mujoco.MjSpec, scene: Scene, params: WorldParams) -> None:
    w, h = scene.hall_size
    wb = spec.worldbody
    tex = spec.add_texture(name="floor_tex", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=256, height=256,
                           rgb1=[0.78, 0.78, 0.76], rgb2=[0.7, 0.7, 0.68])
    mat = spec.add_material(name="floor_mat", texrepeat=[w, h], reflectance=0.05)
    mat.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = tex.name
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX,
                     builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT, width=64, height=64,
                     rgb1=[0.9, 0.92, 0.95], rgb2=[0.6, 0.65, 0.7])
    wb.add_geom(name=names.FLOOR, type=mujoco.mjtGeom.mjGEOM_PLANE,
                size=[w / 2 + 1.0, h / 2 + 1.0, 0.1], pos=[w / 2, h / 2, 0.0], material=mat.name)

    hall = params.hall
    t, hh = hall.wall_thickness, hall.wall_height
    walls = {  # name: (center xy, half sizes xy), outside [0, w] x [0, h]
        "wall_south": ((w / 2, -t / 2), (w / 2 + t, t / 2)),
        "wall_north": ((w / 2, h + t / 2), (w / 2 + t, t / 2)),
        "wall_west": ((-t / 2, h / 2), (t / 2, h / 2)),
        "wall_east": ((w + t / 2, h / 2), (t / 2, h / 2)),
    }
    assert tuple(walls) == names.WALLS
    for name, ((cx, cy), (sx, sy)) in walls.items():
        _static_geom(wb, name, mujoco.mjtGeom.mjGEOM_BOX, [sx, sy, hh / 2], [cx, cy, hh / 2],
                     palette.WALL)

    for i, o in enumerate(scene.obstacles):
        pos = [o.center[0], o.center[1], o.height / 2]
        if o.shape == "box":
            assert o.size is not None
            _static_geom(wb, names.obstacle(i), mujoco.mjtGeom.mjGEOM_BOX,
                         [o.size[0] / 2, o.size[1] / 2, o.height / 2], pos, palette.OBSTACLE,
                         o.yaw)
        else:
            assert o.radius is not None
            _static_geom(wb, names.obstacle(i), mujoco.mjtGeom.mjGEOM_CYLINDER,
                         [o.radius, o.height / 2], pos, palette.OBSTACLE)

    for b in scene.boards:
        body = wb.add_body(name=names.board(b.name), pos=[*b.position, 0.0],
                           quat=yaw_quat_wxyz(b.facing_yaw))
        zc = hall.board_center_z
        # panel: local +x is the front, facing the view point
        body.add_geom(name=names.board(b.name), type=mujoco.mjtGeom.mjGEOM_BOX,
                      size=[hall.board_thickness / 2, hall.board_width / 2,
                            hall.board_height / 2],
                      pos=[0.0, 0.0, zc],
                      rgba=list(palette.board_color(b.name, scene.task.destination)))
        bottom = zc - hall.board_height / 2
        for side in (-1, 1):  # two posts, visual only
            body.add_geom(type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[0.02, bottom / 2],
                          pos=[-0.03, side * (hall.board_width / 2 - 0.05), bottom / 2],
                          rgba=[0.3, 0.3, 0.3, 1.0], contype=0, conaffinity=0, group=2)

    for i, a in enumerate(scene.avoid):
        verts, faces = _prism_mesh(a.polygon, 0.0005, 0.0005 + hall.avoid_thickness)
        spec.add_mesh(name=names.avoid_area(i), uservert=verts, userface=faces)
        wb.add_geom(name=names.avoid_area(i), type=mujoco.mjtGeom.mjGEOM_MESH,
                    meshname=names.avoid_area(i), rgba=list(palette.AVOID), contype=0,
                    conaffinity=0, group=1)

    wb.add_light(name="sun", pos=[w / 2, h / 2, 6.0], dir=[0.0, 0.0, -1.0], castshadow=False,
                 diffuse=[0.6, 0.6, 0.6], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    # overview: from beyond the south wall, high up, looking at the hall centre
    pos = np.array([w / 2, -0.45 * h, 0.95 * max(w, h)])
    fwd = np.array([w / 2, h / 2 * 0.9, 0.0]) - pos
    fwd /= np.linalg.norm(fwd)
    x_axis = np.array([1.0, 0.0, 0.0])
    y_axis = np.cross(-fwd, x_axis)
    cam = wb.add_camera(name=names.OVERVIEW_CAMERA, pos=pos.tolist(), fovy=50.0)
    cam.alt.type = mujoco.mjtOrientation.mjORIENTATION_XYAXES
    cam.alt.xyaxes = [*x_axis.tolist(), *y_axis.tolist()]


BYSTANDER_RADIUS = 0.24
"""A bystander's body: a capsule of the visitor's planar radius (human.xml: 0.24 m) ..."""
BYSTANDER_HEIGHT = 1.70
"""... and height [m] (a mocap body, moved by guide_sim.visitors.bystanders)."""


def _add_bystanders(spec: mujoco.MjSpec, count: int) -> None:
    """``count`` mocap bodies (names.bystander(i)) parked below the floor until placed: a
    collision capsule (contacts with the robot and the visitor; MuJoCo never collides two
    mocap or static bodies) and a head, visual only."""
    r, h = BYSTANDER_RADIUS, BYSTANDER_HEIGHT
    for i in range(count):
        body = spec.worldbody.add_body(name=names.bystander(i), mocap=True,
                                       pos=[0.0, 0.0, -5.0 - 2.0 * i])
        body.add_geom(name=names.bystander(i), type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                      size=[r, (h - 0.22 - 2 * r) / 2, 0.0],
                      pos=[0.0, 0.0, r + (h - 0.22 - 2 * r) / 2], rgba=list(palette.BYSTANDER))
        body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.11, 0.0, 0.0],
                      pos=[0.0, 0.0, h - 0.11], rgba=list(palette.BYSTANDER_HEAD),
                      contype=0, conaffinity=0, group=2)


def build_spec(scene: Scene, params: WorldParams = DEFAULT_PARAMS, *,
               bystanders: int = 0) -> mujoco.MjSpec:
    """The scene as an MjSpec: hall, boards, avoid patches, robot and visitor at their starts,
    and ``bystanders`` mocap bodies.

    Walls and boards are built as ``params.hall`` (a trial's scene carries the same
    geometry: ``Scene.with_hall``).

    The ``home`` keyframe is added by :func:`build_model` (it needs qpos addresses).
    """
    spec = mujoco.MjSpec()
    spec.modelname = f"guide_sim_{scene.name}"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.timestep = params.timestep
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.visual.global_.offwidth = 1280
    spec.visual.global_.offheight = 960
    spec.visual.headlight.ambient = [0.35, 0.35, 0.35]
    spec.visual.headlight.diffuse = [0.5, 0.5, 0.5]
    _add_hall(spec, scene, params)

    task = scene.task
    robot = load_robot(robot_path(params))
    for key in list(robot.keys):  # the scene defines its own keyframe
        robot.delete(key)
    _place_root(robot, names.ROBOT_ROOT_BODY,
                tuple(j.removeprefix(names.ROBOT_PREFIX) for j in names.BASE_JOINTS),
                task.robot_start, task.robot_heading)
    spec.worldbody.add_frame().attach_body(robot.body(names.ROBOT_ROOT_BODY),
                                           names.ROBOT_PREFIX, "")

    human = mujoco.MjSpec.from_file(str(HUMAN_XML))
    _place_root(human, names.VISITOR_ROOT_BODY,
                tuple(j.removeprefix(names.VISITOR_PREFIX) for j in names.VISITOR_JOINTS),
                task.human_start, task.human_heading)
    spec.worldbody.add_frame().attach_body(human.body(names.VISITOR_ROOT_BODY),
                                           names.VISITOR_PREFIX, "")
    _add_bystanders(spec, bystanders)
    return spec


def _robot_home(params: WorldParams) -> tuple[dict[str, float], dict[str, float]]:
    """Joint values and actuator controls of the robot file's ``home`` keyframe, by final
    name: every joint but the base's; the arm and head servos hold their joint's home value
    (whatever the key's ctrl says), other actuators take the key's ctrl."""
    m = load_robot(robot_path(params)).compile()
    key = m.key(names.ROBOT_KEYFRAME)
    base = {j.removeprefix(names.ROBOT_PREFIX) for j in names.BASE_JOINTS}
    qpos: dict[str, float] = {}
    for j in range(m.njnt):
        name = m.joint(j).name
        if name and name not in base and int(m.jnt_type[j]) in (
                int(mujoco.mjtJoint.mjJNT_HINGE), int(mujoco.mjtJoint.mjJNT_SLIDE)):
            qpos[names.ROBOT_PREFIX + name] = float(key.qpos[m.jnt_qposadr[j]])
    ctrl = {names.ROBOT_PREFIX + m.actuator(a).name: float(key.ctrl[a]) for a in range(m.nu)
            if m.actuator(a).name}
    for servo in (*names.HEAD_ACTUATORS, *names.ARM_ACTUATORS["left"],
                  *names.ARM_ACTUATORS["right"]):
        ctrl[servo] = qpos[servo]  # position servos carry the name of their joint
    return qpos, ctrl


def _add_home_key(spec: mujoco.MjSpec, model: mujoco.MjModel, params: WorldParams) -> None:
    qpos = model.qpos0.copy()
    ctrl = np.zeros(model.nu)
    home_q, home_u = _robot_home(params)
    for name, value in home_q.items():
        qpos[model.joint(name).qposadr[0]] = value
    for name, value in home_u.items():
        ctrl[model.actuator(name).id] = value
    spec.add_key(name=names.HOME_KEYFRAME, qpos=qpos.tolist(), ctrl=ctrl.tolist())


def build_model(scene: Scene, params: WorldParams = DEFAULT_PARAMS, *,
                bystanders: int = 0) -> mujoco.MjModel:
    """Compile the scene, with the ``home`` keyframe (starts, arms at rest): a copy of the
    model this process compiled for the same scene, parameters, bystanders and robot file
    (its path, size and modification time), compiled on first use (~35 ms a model, the largest
    part of a trial's set-up)."""
    robot = None if params.robot_xml is None else _file_stamp(params.robot_xml)
    return copy.copy(_compiled_model(scene, params, bystanders, robot))


MODEL_CACHE_SIZE = 8
"""Compiled models a process keeps (a study worker runs many trials of few scenes)."""


def _file_stamp(path: str) -> tuple[str, int, int] | None:
    try:
        st = Path(path).stat()
    except OSError:
        return None  # load_robot says what is wrong with it
    return path, st.st_size, st.st_mtime_ns


@functools.lru_cache(maxsize=MODEL_CACHE_SIZE)
def _compiled_model(scene: Scene, params: WorldParams, bystanders: int,
                    robot_file: tuple[str, int, int] | None) -> mujoco.MjModel:
    """The compiled model (``robot_file`` keys the cache on the robot file's state)."""
    return build_spec_with_home(scene, params, bystanders=bystanders).compile()


def build_spec_with_home(scene: Scene, params: WorldParams = DEFAULT_PARAMS, *,
                         bystanders: int = 0) -> mujoco.MjSpec:
    """:func:`build_spec` plus the ``home`` keyframe."""
    spec = build_spec(scene, params, bystanders=bystanders)
    _add_home_key(spec, spec.compile(), params)
    return spec


def make_data(model: mujoco.MjModel) -> mujoco.MjData:
    """MjData reset to the ``home`` keyframe and forwarded."""
    data = mujoco.MjData(model)
    reset_home(model, data)
    return data


def reset_home(model: mujoco.MjModel, data: mujoco.MjData) -> None:
    """Reset ``data`` to the ``home`` keyframe and run mj_forward."""
    mujoco.mj_resetDataKeyframe(model, data, model.key(names.HOME_KEYFRAME).id)
    mujoco.mj_forward(model, data)


def export_mjcf(scene: Scene, path: str | Path, params: WorldParams = DEFAULT_PARAMS) -> Path:
    """Write a self-contained MJCF of the scene (meshes inline, no external files)."""
    spec = build_spec_with_home(scene, params)
    spec.compile()
    xml = spec.to_xml()
    atomic_write_text(path, xml)
    return Path(path)

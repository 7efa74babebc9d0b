"""Every MJCF name used from Python, in one place.

The world (guide_sim.world) attaches the shipped robot.xml with the prefix ``robot/`` and
human.xml with the prefix ``visitor/`` (both in guide_sim/data/models); the constants below
are the final names in the compiled scene model. Names that exist only in the scene (floor,
walls, boards, cameras) have no prefix. ``Side`` is "left" or "right".
"""

from __future__ import annotations

from typing import Literal

import mujoco

Side = Literal["left", "right"]
SIDES: tuple[Side, Side] = ("left", "right")

ROBOT_PREFIX = "robot/"
VISITOR_PREFIX = "visitor/"
BYSTANDER_PREFIX = "bystanders/"

# --- names inside robot.xml (unprefixed) -----------------------------------------------------
ROBOT_ROOT_BODY = "base"
ROBOT_KEYFRAME = "home"
ARM_JOINT_SUFFIXES = ("shoulder_pitch", "shoulder_roll", "shoulder_yaw", "elbow",
                      "wrist_yaw", "wrist_pitch")
"""The 6 arm joints of each side, proximal to distal: joint ``{side}_{suffix}``."""

# --- names inside human.xml (unprefixed) -----------------------------------------------------
VISITOR_ROOT_BODY = "visitor"


def _r(name: str) -> str:
    return ROBOT_PREFIX + name


def _v(name: str) -> str:
    return VISITOR_PREFIX + name


# --- robot, final names in the scene model --------------------------------------------------
BASE_BODY = _r("base")
BASE_COLLISION = _r("base_collision")
"""The base's collision cylinder (its radius is the base's footprint)."""
TORSO_BODY = _r("torso")
HEAD_BODY = _r("head")
BASE_X = _r("base_x")
BASE_Y = _r("base_y")
BASE_YAW = _r("base_yaw")
BASE_JOINTS = (BASE_X, BASE_Y, BASE_YAW)
BASE_VX = _r("base_vx")
BASE_VY = _r("base_vy")
BASE_WZ = _r("base_wz")
BASE_ACTUATORS = (BASE_VX, BASE_VY, BASE_WZ)
"""Velocity actuators of the base: world vx [m/s], world vy [m/s], yaw rate [rad/s]."""

HEAD_PAN = _r("head_pan")
HEAD_TILT = _r("head_tilt")
HEAD_JOINTS = (HEAD_PAN, HEAD_TILT)
HEAD_ACTUATORS = (HEAD_PAN, HEAD_TILT)
"""Position actuators carry the name of their joint."""
HEAD_CAMERA = _r("head_camera")
GAZE_SITE = _r("gaze")
"""On the head's gaze line; its +x axis is the gaze direction (= the head camera's -z)."""
SPEAKER_SITE = _r("speaker")

ARM_JOINTS: dict[Side, tuple[str, ...]] = {
    s: tuple(_r(f"{s}_{j}") for j in ARM_JOINT_SUFFIXES) for s in SIDES
}
ARM_ACTUATORS: dict[Side, tuple[str, ...]] = ARM_JOINTS
"""Position actuators carry the name of their joint."""
HAND_SITE: dict[Side, str] = {s: _r(f"{s}_hand") for s in SIDES}
"""Fingertip sites; their local +x axis is the pointing axis."""
ARM_BODIES: dict[Side, tuple[str, ...]] = {
    s: tuple(_r(f"{s}_{b}") for b in ("shoulder", "upper_arm", "forearm", "wrist")) for s in SIDES
}



def _unprefixed(names: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(n.removeprefix(ROBOT_PREFIX) for n in names)


REQUIRED_ROBOT_NAMES: dict[str, tuple[str, ...]] = {
    "body": (ROBOT_ROOT_BODY, HEAD_BODY.removeprefix(ROBOT_PREFIX)),
    "joint": _unprefixed((*BASE_JOINTS, *HEAD_JOINTS, *ARM_JOINTS["left"],
                          *ARM_JOINTS["right"])),
    "actuator": _unprefixed((*BASE_ACTUATORS, *HEAD_ACTUATORS, *ARM_ACTUATORS["left"],
                             *ARM_ACTUATORS["right"])),
    "site": _unprefixed((*HAND_SITE.values(), GAZE_SITE, SPEAKER_SITE)),
    "camera": _unprefixed((HEAD_CAMERA,)),
    "key": (ROBOT_KEYFRAME,),
}
"""What a robot model file must name (unprefixed; docs/robot-model.md): kind -> names."""

def missing_robot_names(spec: mujoco.MjSpec) -> list[str]:
    """The names of REQUIRED_ROBOT_NAMES a robot model (alone, unprefixed) lacks, as
    "joint left_elbow", "site gaze", ... (checked on the spec: a model missing an actuator
    may not even compile, its keyframe's ctrl being too long)."""
    return [f"{kind} {n}" for kind, group in REQUIRED_ROBOT_NAMES.items() for n in group
            if getattr(spec, kind)(n) is None]


def robot_model_problems(model: mujoco.MjModel) -> list[str]:
    """What a compiled robot model (alone, unprefixed, with every required name) gets wrong
    about the named elements, as short phrases ("joint base_x is not a slide of body base",
    "actuator left_elbow does not drive joint left_elbow", ...). Empty when it can be used."""
    out = []
    slide, hinge = int(mujoco.mjtJoint.mjJNT_SLIDE), int(mujoco.mjtJoint.mjJNT_HINGE)
    root = model.body(ROBOT_ROOT_BODY).id
    if int(model.body_parentid[root]) != 0:
        out.append(f"body {ROBOT_ROOT_BODY} is not a child of the worldbody")
    base = _unprefixed(BASE_JOINTS)
    for name, kind in zip(base, (slide, slide, hinge), strict=True):
        j = model.joint(name)
        if int(j.type[0]) != kind or int(j.bodyid[0]) != root:
            what = "slide" if kind == slide else "hinge"
            out.append(f"joint {name} is not a {what} of body {ROBOT_ROOT_BODY}")
    driven = dict(zip(_unprefixed(BASE_ACTUATORS), base, strict=True))
    for name in REQUIRED_ROBOT_NAMES["joint"]:
        if name not in base and int(model.joint(name).type[0]) != hinge:
            out.append(f"joint {name} is not a hinge")
        if name not in base:
            driven[name] = name  # position actuators carry the name of their joint
    for act, joint in driven.items():
        a = model.actuator(act)
        if (int(a.trntype[0]) != int(mujoco.mjtTrn.mjTRN_JOINT)
                or int(a.trnid[0]) != model.joint(joint).id):
            out.append(f"actuator {act} does not drive joint {joint}")
    return out


# --- visitor, final names in the scene model ------------------------------------------------
VISITOR_BODY = _v("visitor")
VISITOR_X = _v("visitor_x")
VISITOR_Y = _v("visitor_y")
VISITOR_YAW = _v("visitor_yaw")
VISITOR_JOINTS = (VISITOR_X, VISITOR_Y, VISITOR_YAW)
VISITOR_VX = _v("visitor_vx")
VISITOR_VY = _v("visitor_vy")
VISITOR_WZ = _v("visitor_wz")
VISITOR_ACTUATORS = (VISITOR_VX, VISITOR_VY, VISITOR_WZ)

# --- scene --------------------------------------------------------------------------------
FLOOR = "floor"
WALLS = ("wall_south", "wall_north", "wall_west", "wall_east")
OVERVIEW_CAMERA = "overview"
HOME_KEYFRAME = "home"
"""Scene keyframe: robot and visitor at the task's start poses, arms at rest."""


def board(name: str) -> str:
    """Body and panel geom of the board called ``name`` in the scene file."""
    return f"board_{name}"


def obstacle(index: int) -> str:
    """Geom of the scene's ``index``-th obstacle."""
    return f"obstacle_{index}"


def avoid_area(index: int) -> str:
    """Geom (and mesh) of the scene's ``index``-th avoid area."""
    return f"avoid_{index}"


def bystander(index: int) -> str:
    """Mocap body of the ``index``-th bystander (its collision geom has the same name)."""
    return f"{BYSTANDER_PREFIX}{index}"

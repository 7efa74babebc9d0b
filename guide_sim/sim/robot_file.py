"""The robot model file: where it is, read and checked (load_robot: a regular file, a usable
MJCF, the names and ranges of docs/robot-model.md; check_robot_file: room for the pointing IK
too), and the base's speed limit read from it; the visitor's model file beside it."""

from __future__ import annotations

import contextlib
import functools
import logging
import math
from collections.abc import Iterator
from pathlib import Path

import mujoco

from guide_sim.common.errors import GuideSimError
from guide_sim.common.package_data import MODELS_DIR
from guide_sim.sim import mujoco_log, names, robot_checks
from guide_sim.sim.params import DEFAULT_GESTURE, DEFAULT_PARAMS, GestureParams, WorldParams

ROBOT_XML = MODELS_DIR / "robot.xml"
HUMAN_XML = MODELS_DIR / "human.xml"


def robot_path(params: WorldParams = DEFAULT_PARAMS) -> Path:
    """The robot model file of ``params``."""
    return ROBOT_XML if params.robot_xml is None else Path(params.robot_xml)


def _file_problem(p: Path) -> str | None:
    """Why ``p`` cannot be read as a model file (None: a regular file). Never opens it: a FIFO
    would block."""
    if not p.exists():
        return "no such robot model file"
    if p.is_dir():
        return "is a directory, not a robot model file"
    if not p.is_file():
        return "not a regular file (a device, FIFO or socket), not a robot model file"
    return None


def load_robot(path: str | Path, flag: str = "robot_xml") -> mujoco.MjSpec:
    """The robot model file as an MjSpec, refused (GuideSimError, one line naming the file,
    ``flag`` and the problems) when it is not a regular file, cannot be read or compiled, lacks
    a name of the contract (guide_sim.sim.names.robot_model_problems), or has a range that is
    not finite or not increasing or a rest pose outside its ranges
    (guide_sim.sim.robot_checks)."""
    p = Path(path)
    if (why := _file_problem(p)) is not None:
        raise GuideSimError(f"{p}: {flag}: {why}")
    with _parser_warnings(p) as held:
        spec = _checked_spec(p, flag)
    for record in held:  # accepted: MuJoCo's warnings about the file, once per process
        seen = (str(p.resolve()), record.getMessage())
        if seen not in _WARNED:
            _WARNED.add(seen)
            mujoco_log.LOGGER.handle(record)
    return spec


_WARNED: set[tuple[str, str]] = set()
"""(file, MuJoCo warning) pairs already shown: a model is loaded several times per command."""


@contextlib.contextmanager
def _parser_warnings(path: Path) -> Iterator[list[logging.LogRecord]]:
    """Hold back MuJoCo's warnings while ``path`` is read and checked: a refused file gets
    one line (the refusal), an accepted one its warnings after the checks."""
    held: list[logging.LogRecord] = []

    def hold(record: logging.LogRecord) -> bool:
        held.append(record)
        return False

    mujoco_log.LOGGER.addFilter(hold)
    try:
        yield held
    finally:
        mujoco_log.LOGGER.removeFilter(hold)


def _checked_spec(p: Path, flag: str) -> mujoco.MjSpec:
    """:func:`load_robot`'s checks after the file's kind."""

    def unusable(e: Exception) -> GuideSimError:
        first = str(e).strip().splitlines()[0] if str(e).strip() else type(e).__name__
        return GuideSimError(f"{p}: {flag}: not a usable MJCF model ({first})")

    try:  # mujoco raises ValueError with its parser's or compiler's message
        spec = mujoco.MjSpec.from_file(str(p))
    except Exception as e:
        raise unusable(e) from None
    missing = names.missing_robot_names(spec)
    if missing:
        raise GuideSimError(f"{p}: {flag}: robot model lacks {', '.join(missing)} "
                            "(see docs/robot-model.md)")
    try:
        model = spec.compile()
    except Exception as e:
        raise unusable(e) from None
    problems = names.robot_model_problems(model)
    if problems:
        raise GuideSimError(f"{p}: {flag}: robot model does not keep the contract: "
                            f"{'; '.join(problems)} (see docs/robot-model.md)")
    problems = robot_checks.range_problems(model) or robot_checks.home_problems(model)
    if problems:
        raise GuideSimError(f"{p}: {flag}: robot model has unusable ranges: "
                            f"{robot_checks.listed(problems)}{_degrees_hint(spec)} "
                            "(see docs/robot-model.md)")
    return spec


@functools.cache
def base_speed_limit(robot_xml: str | None = None) -> float:
    """The robot's fastest base speed [m/s]: the ctrlrange of its base velocity actuators
    (1.5 m/s for models/robot.xml). Every commanded speed stays within it; the kinematic plant
    has no actuators and obeys the same limit."""
    model = load_robot(robot_path(WorldParams(robot_xml=robot_xml))).compile()
    limits = []
    for name in names.BASE_ACTUATORS[:2]:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_ACTUATOR,
                              name.removeprefix(names.ROBOT_PREFIX))
        limited = model.actuator_ctrllimited[i] and model.actuator_ctrlrange[i, 1] > 0
        limits.append(float(model.actuator_ctrlrange[i, 1]) if limited else math.inf)
    return min(limits)


def _degrees_hint(spec: mujoco.MjSpec) -> str:
    """A note for a file whose angles MuJoCo reads in degrees (its default)."""
    if not spec.compiler.degree:
        return ""
    return ("; the file's angles are read in degrees (<compiler angle=\"degree\">, MuJoCo's "
            "default), keyframes in radians")


def check_robot_file(path: str | Path, flag: str = "--robot",
                     gesture: GestureParams = DEFAULT_GESTURE) -> Path:
    """Refuse (GuideSimError) a robot model file that :func:`load_robot` would refuse, or
    whose joint ranges leave the pointing IK of ``gesture`` no room
    (guide_sim.sim.robot_checks.ik_room_problems)."""
    spec = load_robot(path, flag)
    problems = robot_checks.ik_room_problems(spec.compile(), gesture.limit_margin)
    if problems:
        raise GuideSimError(f"{path}: {flag}: the pointing IK has no room in the robot's "
                            f"joint ranges: {robot_checks.listed(problems)}"
                            f"{_degrees_hint(spec)} (see docs/robot-model.md)")
    return Path(path)

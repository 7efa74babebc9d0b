"""The robot base's own limits, read from its MJCF without MuJoCo: the kinematic plant keeps
them as physics does.

The base's planar velocity servos (actuators ``base_vx``, ``base_vy``, docs/robot-model.md)
take a world velocity command clipped to their ``ctrlrange`` (the top speed per axis) and
push with ``kv`` (v_cmd - v) newtons, clipped to their ``forcerange``, on the robot's whole
mass (the ``base`` body's subtree: the planar joints carry it all). So the base reaches at
most ``ctrlrange`` per axis, accelerates and brakes at most ``forcerange`` / mass per axis,
and follows a command with the lag mass / kv. The physics plant has these from the compiled
model; kinematic trials load no MuJoCo, so this module reads the same numbers from the file:
explicit ``mass`` attributes (or ``density`` times the volume of a primitive geom) and
``<inertial>`` elements, default classes included (``tests/test_world.py`` checks it against
MuJoCo's compiled model for the shipped robot and tests/data/robot_long_arms.xml).
"""

from __future__ import annotations

import functools
import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

from guide_sim.common.errors import GuideSimError
from guide_sim.common.package_data import MODELS_DIR

_DENSITY = 1000.0
"""MuJoCo's default geom density [kg/m^3]."""


@dataclass(frozen=True)
class BaseLimits:
    """What the MJCF allows the base.

    Attributes:
        max_speed: The velocity servos' ctrlrange bound per axis [m/s].
        max_force: Their force limit per axis [N] (inf: none).
        kv: Their velocity gain [N s/m].
        mass: The robot's whole mass [kg].
    """

    max_speed: float
    max_force: float
    kv: float
    mass: float

    @property
    def max_accel(self) -> float:
        """The largest acceleration or deceleration per axis [m/s^2]."""
        return self.max_force / self.mass

    @property
    def lag(self) -> float:
        """The servos' time constant [s]."""
        return self.mass / self.kv


def _floats(text: str | None) -> list[float]:
    return [] if text is None else [float(v) for v in text.split()]


class _Defaults:
    """MJCF default classes: attribute lookup of an element kind in a class and its
    ancestors."""

    def __init__(self, root: ET.Element) -> None:
        self.parent: dict[str, str | None] = {}
        self.elements: dict[tuple[str, str], ET.Element] = {}
        for top in root.findall("default"):
            self._walk(top, None)

    def _walk(self, node: ET.Element, parent: str | None) -> None:
        name = node.get("class", "main")
        self.parent[name] = parent
        for child in node:
            if child.tag == "default":
                self._walk(child, name)
            else:
                self.elements[(name, child.tag)] = child

    def get(self, cls: str, tag: str, attr: str) -> str | None:
        c: str | None = cls
        while c is not None:
            e = self.elements.get((c, tag))
            if e is not None and e.get(attr) is not None:
                return e.get(attr)
            c = self.parent.get(c)
        return None


def _attr(el: ET.Element, cls: str, defaults: _Defaults, attr: str) -> str | None:
    if el.get(attr) is not None:
        return el.get(attr)
    return defaults.get(el.get("class", cls), el.tag, attr)


def _geom_volume(el: ET.Element, cls: str, defaults: _Defaults) -> float:
    kind = _attr(el, cls, defaults, "type") or "sphere"
    size = _floats(_attr(el, cls, defaults, "size")) + [0.0, 0.0, 0.0]
    fromto = _floats(el.get("fromto"))
    half = math.dist(fromto[:3], fromto[3:]) / 2.0 if len(fromto) == 6 else size[1]
    r = size[0]
    if kind == "sphere":
        return 4.0 / 3.0 * math.pi * r ** 3
    if kind == "capsule":
        return math.pi * r * r * 2.0 * half + 4.0 / 3.0 * math.pi * r ** 3
    if kind == "cylinder":
        return math.pi * r * r * 2.0 * half
    if kind == "box":
        return 8.0 * size[0] * size[1] * size[2]
    if kind == "ellipsoid":
        return 4.0 / 3.0 * math.pi * size[0] * size[1] * size[2]
    raise GuideSimError(f"geom {el.get('name', '(unnamed)')}: a {kind} geom without a mass "
                        "(the kinematic plant reads the robot's mass from explicit masses "
                        "and primitive geoms)")


def _body_mass(body: ET.Element, cls: str, defaults: _Defaults) -> float:
    cls = body.get("childclass", cls)
    inertial = body.find("inertial")
    if inertial is not None:
        mass = float(inertial.get("mass", "0"))
    else:
        mass = 0.0
        for g in body.findall("geom"):
            m = _attr(g, cls, defaults, "mass")
            if m is not None:
                mass += float(m)
                continue
            density = float(_attr(g, cls, defaults, "density") or _DENSITY)
            if density:
                mass += density * _geom_volume(g, cls, defaults)
    return mass + sum(_body_mass(child, cls, defaults) for child in body.findall("body"))


@functools.lru_cache(maxsize=8)
def base_limits(robot_xml: str | None = None) -> BaseLimits:
    """The base's limits in the robot file (None: the shipped robot)."""
    path = str(MODELS_DIR / "robot.xml") if robot_xml is None else robot_xml
    root = ET.parse(path).getroot()
    defaults = _Defaults(root)
    base = next((b for b in root.iter("body") if b.get("name") == "base"), None)
    act = next((a for a in root.iter("velocity") if a.get("name") == "base_vx"), None)
    if base is None or act is None:
        raise GuideSimError(f"{path}: no body 'base' or velocity actuator 'base_vx'")
    cls = "main"
    ctrl = _floats(_attr(act, cls, defaults, "ctrlrange")) or [-math.inf, math.inf]
    force = _floats(_attr(act, cls, defaults, "forcerange")) or [-math.inf, math.inf]
    kv = float(_attr(act, cls, defaults, "kv") or 1.0)
    return BaseLimits(max_speed=min(-ctrl[0], ctrl[1]), max_force=min(-force[0], force[1]),
                      kv=kv, mass=_body_mass(base, cls, defaults))

"""Walking for the independent visitors: navground's HL behavior in the hall.

navground (PyPI ``navground``; an optional extra) provides the locomotion: its HL behavior, a
human-like heuristic after Moussaid, Helbing & Theraulaz 2011 ("How simple rules determine
pedestrian behavior and crowd disasters", PNAS 108(17)), implemented by Guzzi et al. 2013
("Human-friendly robot navigation in dynamic environments", ICRA). We use HL rather than
navground's SocialForce (Helbing & Molnar 1995) because navground 0.7's SocialForce measures
distances between centres and ignores body radii and margins, so its pedestrians overlap the
robot and the obstacles; HL keeps its radius, a safety margin to obstacles and a social
margin to neighbours. The hall's walls and box obstacles are line obstacles, cylinders disc
obstacles; neighbours (the robot's base, other walkers) are given every control period.

:class:`HLWalker` is one walker's body in navground: where the owner wants to go (a point, or
a direction) and how fast, in; a velocity for one control period, out. Any visitor that walks
the hall (the guided visitor, other visitors) can use it.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from guide_sim.common.errors import GuideSimError
from guide_sim.scene import Scene
from planner.geometry import Box


def require_navground(what: str = "--visitor sfm") -> None:
    """Refuse, in one line naming ``what`` needs it, to build a walker of the hall (the
    independent visitor, bystanders) where navground is missing."""
    _navground(what)


def _navground(what: str = "--visitor sfm"):
    try:
        import navground.core as core
        from navground.core.kinematics import OmnidirectionalKinematics
    except ImportError:
        raise GuideSimError(
            f"{what}: needs navground (pip install 'guide-sim[sfm]'; wheels for Linux "
            "x86_64 with glibc >= 2.34, macOS and Windows)") from None
    return core, OmnidirectionalKinematics


def _segments(core, corners: np.ndarray) -> list:
    n = len(corners)
    return [core.LineSegment(tuple(map(float, corners[i])), tuple(map(float, corners[(i + 1) % n])))
            for i in range(n)]


@dataclass(frozen=True)
class HLSettings:
    """navground HL's own parameters for one walker (navground defaults unless said).

    Attributes:
        max_speed: The body's speed limit [m/s].
        horizon: How far ahead it looks for collisions [m].
        eta: Its time to stop before an obstacle [s].
        tau: Its velocity relaxation time [s].
        safety_margin: Clearance kept from walls and obstacles [m].
        social_margin: Extra clearance kept from neighbours [m].
    """

    max_speed: float
    horizon: float
    eta: float
    tau: float
    safety_margin: float
    social_margin: float


@dataclass(frozen=True)
class Neighbour:
    """A body the walker avoids: centre (2,) [m], radius [m], velocity (2,) [m/s]."""

    xy: np.ndarray
    radius: float
    velocity: np.ndarray


class HLWalker:
    """One walker's HL behavior in the hall of ``scene``.

    Args:
        scene: The hall (walls, obstacles).
        settings: HL's parameters.
        radius: The walker's body radius [m].
        start_xy: Where it starts [m].
        heading: Its start heading [rad].
    """

    def __init__(self, scene: Scene, settings: HLSettings, radius: float,
                 start_xy: np.ndarray, heading: float) -> None:
        core, Omni = _navground()
        self._core = core
        b = core.Behavior.make_type("HL")
        b.kinematics = Omni(max_speed=settings.max_speed, max_angular_speed=3.0)
        b.radius = radius
        b.horizon = settings.horizon
        b.safety_margin = settings.safety_margin
        b.social_margin.set(max(0.0, settings.social_margin))
        b.heading_behavior = core.Behavior.Heading.velocity
        b.set("eta", settings.eta)
        b.set("tau", settings.tau)
        b.position = tuple(map(float, start_xy))
        b.orientation = float(heading)
        b.velocity = (0.0, 0.0)
        w, h = scene.hall_size
        lines = _segments(core, np.array([[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]]))
        discs = []
        for o in scene.obstacles:
            fp = o.footprint
            if isinstance(fp, Box):
                lines += _segments(core, fp.corners())
            else:
                discs.append(core.Disc(tuple(map(float, fp.center)), float(fp.radius)))
        state = b.environment_state
        state.line_obstacles = lines
        state.static_obstacles = discs
        b.prepare()
        self._behavior = b

    def velocity(self, xy: np.ndarray, neighbours: Sequence[Neighbour], dt: float, *,
                 speed: float, point: np.ndarray | None = None,
                 direction: np.ndarray | None = None, tolerance: float = 0.2) -> np.ndarray:
        """HL's velocity (2,) [m/s] for the next ``dt`` [s] from the measured position ``xy``
        towards ``point`` (reached within ``tolerance`` [m]) or along ``direction``, at
        ``speed`` [m/s] at most, avoiding the obstacles and ``neighbours``."""
        core, b = self._core, self._behavior
        b.position = tuple(map(float, xy))  # the measured body; its velocity stays HL's own
        b.environment_state.neighbors = [
            core.Neighbor(tuple(map(float, n.xy)), float(n.radius),
                          tuple(map(float, n.velocity)), 1) for n in neighbours]
        if point is not None:
            target = core.Target.Point(tuple(map(float, point)), float(tolerance))
        elif direction is not None:
            target = core.Target.Direction(tuple(map(float, direction)))
        else:
            target = core.Target.Stop()
        target.speed = float(max(speed, 0.0))
        b.target = target
        cmd = b.compute_cmd(dt, core.Frame.absolute)
        b.actuate(cmd, dt)
        return np.array(cmd.velocity, float)[:2]

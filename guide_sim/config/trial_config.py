"""One frozen configuration for a trial: every parameter, gathered; written whole into the
summary and hashed, so that a result records the settings that produced it.

Each field is the parameter record of the part it configures (the paper's values as
defaults, the symbols and sources in their docstrings). Every record checks its own values
when it is built (planner.params: finite, inside a documented range); :class:`TrialConfig`
checks what spans records (the physics step inside the control period, which divides the
decision period; Hall's distances in order). Dotted keys such as ``prediction.beta_a`` or
``behaviors.pointing.legibility_gain`` name a field for ``--set`` (:meth:`TrialConfig.
with_overrides`; docs/configuration.md lists them all with their ranges).

Dependency-free on purpose: importing this module loads neither MuJoCo nor mink (the records
of the simulated world live in guide_sim.sim.params).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from typing import Any

from guide_sim.common.errors import GuideSimError
from guide_sim.config import keys
from guide_sim.perception.params import PerceptionParams
from guide_sim.scene.hall import HUMAN_RADIUS, ROBOT_RADIUS
from guide_sim.scene.hall_params import HallParams
from guide_sim.sim.params import (
    CONTROL_DT,
    BaseParams,
    BeckonParams,
    GestureParams,
    SeparationParams,
    VisitorBodyParams,
    WorldParams,
)
from guide_sim.visitors.group_params import GroupParams
from guide_sim.visitors.params import FOLLOWER_RAMP, BystanderParams, VisitorParams
from planner.apf import APFParams
from planner.behaviors import BehaviorSet
from planner.cost import CostParams
from planner.mcts_guide import MCTSParams
from planner.params import Checked, ParameterError, format_value, param
from planner.prediction import PredictionParams


@dataclass(frozen=True)
class ExecutionParams(Checked):
    """How the closed loop executes the guide's behaviors (ours; the paper leaves it open).

    Attributes:
        control_dt: Control period [s] (physics runs at the world's timestep inside it, a
            whole number of physics steps; it divides the decision period into whole
            control periods).
        gesture_drive_speed: A pointing step drives to its spot at this speed [m/s] (the
            leading behavior's), then stops for the gesture; it covers no more ground than the
            pointing behavior's own speed allows in a step.
        point_height: Height [m] of the point a gesture aims at when it points at a floor
            waypoint (the target path's next turn): on the floor, where an observer reads a
            ray aimed at the floor to land (guide_sim.perception.pointing.ray_hit).
        head_height: Height [m] of the visitor's eyes, where the robot looks.
        resolve_move: Re-solve the pointing IK once the base moved this far [m] ...
        resolve_turn: ... or turned this much since the last solve [rad] (the arm then
            points off by about as much) ...
        resolve_period: ... but at most once per this [s] (0: every control period that needs
            it). A speed / accuracy trade-off: each solve costs about half a millisecond.
            Measured when the base still turned all through a pointing step (facing halfway
            between visitor and target; six physics MCTS trials, scene1 and scene3, seeds
            0-2): 1 deg every period, 48.7x real time and 37 % of pointing time within 5 deg;
            2 deg every period (the default), 52.4x and 33 %; 2 deg at most every 0.1 s, 56.2x
            and 33 %. The base now keeps its heading (``arm_reach``) and re-solves rarely.
        side_hysteresis: The pointing arm changes sides only once the target is this far [m]
            across the base's midline.
        arm_reach: A pointing step keeps the base's heading when its target lies within this
            [rad] of it (on either side), else turns the least that brings it there: the
            shipped arm reaches every target within 120 deg of the heading at 2 and 5 m
            (elevations -40 to 30 deg; ``guide-sim gestures scene1 --azimuth=-180:180:15
            --elevation=-40:30:10 --distance 2,5``, pointing error under 3 deg), less 10 deg.
        arm_gestures: False keeps both arms at rest during pointing steps (the robot still
            stops, faces, looks at the visitor and speaks): the ablation that shows what the
            arm's gesture is worth.
    """

    control_dt: float = param(CONTROL_DT, 0.001, 0.1, unit="s")
    gesture_drive_speed: float = param(1.5, 0.0, 5.0, low_open=True, unit="m/s")
    point_height: float = param(0.0, 0.0, 5.0, unit="m")
    head_height: float = param(1.6, 0.5, 2.5, unit="m")
    resolve_move: float = param(0.03, 0.0, 1.0, unit="m")
    resolve_turn: float = param(math.radians(2.0), 0.0, math.pi, unit="rad")
    resolve_period: float = param(0.0, 0.0, 10.0, unit="s")
    side_hysteresis: float = param(0.4, 0.0, 5.0, unit="m")
    arm_reach: float = param(math.radians(110.0), 0.0, math.pi, unit="rad")
    arm_gestures: bool = param(True)


@dataclass(frozen=True)
class MetricParams(Checked):
    """Thresholds of the metrics (docs/metrics.md gives each metric's definition and source);
    the three distances are in order, d_intimate < d_personal < d_social."""

    d_intimate: float = param(0.45, 0.0, 10.0, low_open=True, unit="m")
    """Intimate distance d_i [m] (paper, section IV; Hall 1966)."""
    d_personal: float = param(1.2, 0.0, 20.0, low_open=True, unit="m")
    """Personal distance d_p [m] (paper, section IV; Hall 1966)."""
    d_social: float = param(3.6, 0.0, 50.0, low_open=True, unit="m")
    """Social distance [m]: the far limit of Hall's social zone (Hall 1966: 12 ft), the
    ``social_space_ratio`` threshold (HuNavSim's evaluator uses the same zones)."""
    still_speed: float = param(0.1, 0.0, 1.0, low_open=True, unit="m/s")
    """Below this speed [m/s] a body counts as not moving: the visitor for
    ``time_not_moving``, the robot for ``stalled_time`` (HuNavSim's time_not_moving)."""
    lost_distance: float = param(5.0, 0.0, 100.0, low_open=True, unit="m")
    """Farther than this [m] from the robot (or without line of sight to it) the visitor
    counts as lost (``visitor_lost_ratio``): the range beyond which a walker's neighbours no
    longer influence it (Rio, Dachner & Warren 2018, "Local interactions underlying collective
    motion in human crowds", Proc. R. Soc. B 285:20180611)."""

    def _check(self) -> None:
        if not self.d_intimate < self.d_personal:
            raise ParameterError("d_intimate", self.d_intimate,
                                 f"below d_personal ({self.d_personal:g} m)")
        if not self.d_personal < self.d_social:
            raise ParameterError("d_personal", self.d_personal,
                                 f"below d_social ({self.d_social:g} m)")


BODY_RADII = ROBOT_RADIUS + HUMAN_RADIUS
"""The robot's and a visitor's body radii [m] (guide_sim.scene.hall): centres closer than this
overlap."""


@dataclass(frozen=True)
class PairCheck:
    """Two keys, each valid alone, that must fit together: declared once here, checked for
    every configuration however it was built, refused in one line naming both keys, and
    listed in docs/configuration.md.

    Attributes:
        key: The key whose value is refused.
        other: The key it is checked against.
        holds: (key's value, other's value) -> whether they fit.
        accepted: (the other's value, the configuration) -> what ``key`` accepts, in words.
        rule: The rule for the docs (markdown).
    """

    key: str
    other: str
    holds: Callable[[Any, Any], bool]
    accepted: Callable[[Any, Any], str]
    rule: str

    def check(self, config: TrialConfig) -> None:
        a, b = _at(config, self.key), _at(config, self.other)
        if not self.holds(a, b):
            raise ParameterError(self.key, a, f"{self.accepted(b, config)} (with {self.other} = "
                                 f"{format_value(b)})", qualified=True)


def _whole_periods(seconds: float, config: Any) -> float:
    """``seconds`` rounded down to whole control periods (at least one)."""
    dt = config.execution.control_dt
    return round(max(1, math.floor(seconds / dt + 1e-9)) * dt, 10)


def _at(config: Any, key: str) -> Any:
    for part in key.split("."):
        config = config[part] if isinstance(config, BehaviorSet) else getattr(config, part)
    return config


PAIR_CHECKS: tuple[PairCheck, ...] = (
    PairCheck(
        "visitor.follower.personal_distance", "visitor.follower.gap",
        lambda d, gap: d + BODY_RADII + FOLLOWER_RAMP <= gap + 1e-9,
        lambda gap, _: (f"at most {gap - BODY_RADII - FOLLOWER_RAMP:.10g} m: the follower stops "
                     f"at the personal distance plus both bodies' radii ({BODY_RADII:g} m), at "
                     f"least {FOLLOWER_RAMP:g} m short of its gap"),
        f"`visitor.follower.personal_distance` + {BODY_RADII:g} m (both bodies' radii) + "
        f"{FOLLOWER_RAMP:g} m <= `visitor.follower.gap`: the follower stops short of the "
        "spacing at which it walks freely"),
    PairCheck(
        "visitor.follower.gap", "visitor.follower.influence_range",
        lambda gap, reach: gap < reach,
        lambda reach, _: (f"below {reach:g} m: a leader farther than the influence range no "
                          "longer steers the follower, so it never keeps its gap"),
        "`visitor.follower.gap` < `visitor.follower.influence_range`: the follower still "
        "sees its leader at the spacing it keeps"),
    PairCheck(
        "bystanders.update_period", "bystanders.speed",
        lambda period, speed: speed * period <= 2 * HUMAN_RADIUS + 1e-9,
        lambda speed, config: (
            f"at most {_whole_periods(2 * HUMAN_RADIUS / speed, config):g} s (whole control "
            f"periods): a bystander keeps its velocity between updates and must not walk "
            f"farther than two body radii ({2 * HUMAN_RADIUS:g} m) blind, or bodies pass into "
            "each other"),
        f"`bystanders.speed` x `bystanders.update_period` <= {2 * HUMAN_RADIUS:g} m (two "
        "body radii): a bystander walks no farther than that between two re-plannings"),
)
"""The checks of keys that interact across or within records (the records' own ``_check``
and TrialConfig's timing checks are the others)."""


def _whole_multiple(total: float, step: float) -> bool:
    """Whether ``total`` is a whole number (>= 1) of ``step`` (to float rounding)."""
    n = total / step
    return round(n) >= 1 and abs(n - round(n)) <= 1e-6 * max(1.0, n)


@dataclass(frozen=True)
class TrialConfig:
    """Every parameter of a trial (the identity of a trial, scene / planner / visitor / seed,
    is not configuration)."""

    prediction: PredictionParams = field(default_factory=PredictionParams)
    """The human motion model: the planner predicts with it, the model visitor samples it."""
    planner: MCTSParams = field(default_factory=MCTSParams)
    cost: CostParams = field(default_factory=CostParams)
    behaviors: BehaviorSet = field(default_factory=BehaviorSet)
    """The behaviors by name: the built-in ones (planner.behaviors.BEHAVIORS); a
    configuration holding others is given them (``BehaviorSet.registered()``)."""
    apf: APFParams = field(default_factory=APFParams)
    visitor: VisitorParams = field(default_factory=VisitorParams)
    bystanders: BystanderParams = field(default_factory=BystanderParams)
    """The other visitors of the hall (guide_sim.visitors.bystanders)."""
    group: GroupParams = field(default_factory=GroupParams)
    """A group of visitors guided together (guide_sim.visitors.group)."""
    perception: PerceptionParams = field(default_factory=PerceptionParams)
    """What the simulated visitors perceive of the robot (guide_sim.perception)."""
    execution: ExecutionParams = field(default_factory=ExecutionParams)
    gesture: GestureParams = field(default_factory=GestureParams)
    beckon: BeckonParams = field(default_factory=BeckonParams)
    """The beckoning wave (guide_sim.sim.arm.beckon)."""
    world: WorldParams = field(default_factory=WorldParams)
    metrics: MetricParams = field(default_factory=MetricParams)
    base: BaseParams = field(default_factory=BaseParams)
    visitor_body: VisitorBodyParams = field(default_factory=VisitorBodyParams)
    halls: HallParams = field(default_factory=HallParams)
    """How generated halls (``generated:SEED``) are drawn (guide_sim.scene.halls)."""
    separation: SeparationParams = field(default_factory=SeparationParams)
    """Speed and separation monitoring (guide_sim.sim.plants.separation)."""

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            want = f.default_factory  # type: ignore[misc]
            value = getattr(self, f.name)
            if isinstance(want, type) and not isinstance(value, want):
                raise ParameterError(f.name, value, f"a {want.__name__} record",
                                     qualified=True)
        dt, step = self.execution.control_dt, self.world.timestep
        period = self.prediction.motion.t_per_step

        def refuse(key: str, value: Any, accepted: str) -> None:
            raise ParameterError(key, value, accepted, qualified=True)

        if not step < dt:
            refuse("world.timestep", step, f"below execution.control_dt ({dt:g} s)")
        if not _whole_multiple(dt, step):
            refuse("execution.control_dt", dt,
                   f"a whole number of physics steps (world.timestep = {step:g} s)")
        if not _whole_multiple(period, dt):
            refuse("prediction.motion.t_per_step", period,
                   f"a whole number of control periods (execution.control_dt = {dt:g} s)")
        if not _whole_multiple(self.bystanders.update_period, dt):
            refuse("bystanders.update_period", self.bystanders.update_period,
                   f"a whole number of control periods (execution.control_dt = {dt:g} s)")
        if "leading" not in self.behaviors:
            refuse("behaviors", sorted(self.behaviors), "a set holding 'leading' (the "
                   "behavior of mcts-leading and apf)")
        for check in PAIR_CHECKS:
            check.check(self)

    @property
    def decision_period(self) -> float:
        """t_per_step [s]: guides decide and visitors step once per period."""
        return self.prediction.motion.t_per_step

    def to_dict(self) -> dict[str, Any]:
        """Nested plain values (tuples as lists; behaviors by name), the form written into
        summaries."""
        return json.loads(json.dumps(_plain(self)))

    def digest(self) -> str:
        """A short hash of the whole configuration (canonical JSON, sha256)."""
        text = json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"))
        return hashlib.sha256(text.encode()).hexdigest()[:16]

    def with_overrides(self, overrides: Iterable[str] | Mapping[str, Any],
                       flag: str = "--set") -> TrialConfig:
        """This configuration with ``KEY=VALUE`` texts (``--set``), or a mapping from key to
        value (text parsed the same way, or a Python value of the field's type), in place.
        Each value is checked against its key's range, and the result as a whole: any problem
        is a GuideSimError of one line naming ``flag``, the key, the value and what is
        accepted (the closest keys for an unknown one). A key given twice is refused."""
        leaves = keys.config_leaves(self)
        values: dict[str, Any] = {}
        if isinstance(overrides, Mapping):
            for key, value in overrides.items():
                key = keys.ALIASES.get(key, key) if isinstance(key, str) else key
                if not isinstance(key, str) or key not in leaves:
                    raise keys.unknown_key(str(key), leaves, f"{flag} {key}")
                values[key] = keys.python_value(leaves[key], value, flag)
        else:
            if isinstance(overrides, str | bytes) or not isinstance(overrides, Iterable):
                raise GuideSimError(f"{flag}: expected a list of KEY=VALUE texts or a "
                                    f"mapping from key to value, got one "
                                    f"{type(overrides).__name__}")
            for text in overrides:
                key, value_text = keys.parse_assignment(text, leaves, flag)
                if key in values:
                    raise GuideSimError(f"{flag} {key}: given more than once")
                values[key] = keys.parse_value(leaves[key], value_text, flag)
        return keys.apply_values(self, values, flag)


def _plain(obj: Any) -> Any:
    if isinstance(obj, BehaviorSet):
        return {b.name: _plain(b) for b in obj.all()}
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {f.name: _plain(getattr(obj, f.name)) for f in dataclasses.fields(obj)}
    if isinstance(obj, tuple | list):
        return [_plain(x) for x in obj]
    return obj


def config_leaves(config: TrialConfig | None = None) -> dict[str, keys.Leaf]:
    """Every key of ``config`` (default: a fresh TrialConfig, every registered behavior)."""
    return keys.config_leaves(config if config is not None else TrialConfig())


DEFAULT_CONFIG = TrialConfig()

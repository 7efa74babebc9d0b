"""What a trial produces: its summary (the JSON contract, docs/summary.md) and trajectory."""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from guide_sim.summary.fields import (
    PERSON,
    AnyObject,
    Boolean,
    Column,
    Integer,
    Mapping,
    Name,
    Number,
    Part,
    Section,
    Table,
    Text,
    fields_of,
    summary_field,
)

RATIO = Number(0.0, 1.0)
GROUP_NULL = "the visitor was guided alone (`group_size` 1)"
NONNEG = Number(0.0)
POINTING_NULL = ("no gesture held (no arm pointed at its target within 5 deg), or the trial is "
                 "kinematic (no arm is simulated: perception takes every gesture as executed "
                 "exactly)")
NO_SAMPLE = ("the trial has no sample: it stopped in its first control period (an invalid "
             "trial whose physics diverged at once)")


@dataclass(frozen=True)
class TrialMetrics:
    """What :func:`guide_sim.summary.metrics.compute_metrics` measures on a trajectory: the
    paper's metrics and the social-navigation ones (docs/metrics.md); a summary has them all."""

    success: bool = summary_field(
        Boolean(), "the visitor arrived (base centre within the scene's `arrival_radius` of the "
        "destination's view point) by the time limit (a group: every member did, "
        "docs/groups.md); false for an invalid trial",
        Section.OUTCOME, required=True, column=Column(Table.PAPER, "success rate", sweep=True))
    arrival_time: float | None = summary_field(
        NONNEG, "time of the first sample at which the visitor had arrived", Section.OUTCOME,
        unit="s", null_when="the visitor did not arrive, or the trial is invalid", required=True)
    duration: float = summary_field(
        NONNEG, "the trial's length: samples x control period (`execution.control_dt` = "
        "{c.execution.control_dt:g} s)", Section.OUTCOME, unit="s", required=True)
    ambiguity_ratio: float = summary_field(
        RATIO, "share of the trial the visitor's base centre spent inside an avoid area (the "
        "paper's context-ambiguity disturbed time ratio, Table II)", Section.PAPER,
        required=True, column=Column(Table.PAPER, "context-ambiguity ratio", sweep=True))
    discomfort_intimate_ratio: float = summary_field(
        RATIO, "share of the trial with visitor-robot distance below d_i = "
        "{c.metrics.d_intimate:g} m (`metrics.d_intimate`; the paper's t_di, Table III)",
        Section.PAPER, required=True,
        column=Column(Table.PAPER, "t_di (intimate discomfort ratio)", sweep=True))
    discomfort_personal_ratio: float = summary_field(
        RATIO, "share of the trial with visitor-robot distance below d_p = "
        "{c.metrics.d_personal:g} m (`metrics.d_personal`; the paper's t_dp, Table III)",
        Section.PAPER, required=True,
        column=Column(Table.PAPER, "t_dp (personal discomfort ratio)", sweep=True))
    behavior_time: dict[str, float] = summary_field(
        Mapping(NONNEG, key_doc="behavior"), "time the robot executed each behavior "
        "(`leading`, `pointing`, ...); only behaviors that occurred; the values add up to "
        "`duration`", Section.GUIDE, unit="s", required=True)
    min_distance: float | None = summary_field(
        NONNEG, "smallest visitor-robot distance over the trial", Section.SOCIAL, unit="m",
        null_when=NO_SAMPLE, required=True)
    path_length: dict[str, float] = summary_field(
        Mapping(NONNEG, (Part("visitor"), Part("robot"))),
        "distance each walked: the sum of the steps between consecutive samples",
        Section.SOCIAL, unit="m", required=True)
    time_not_moving: float = summary_field(
        NONNEG, "time the visitor moved slower than `metrics.still_speed` = "
        "{c.metrics.still_speed:g} m/s (speed between consecutive samples)", Section.SOCIAL,
        unit="s", required=True)
    path_efficiency: float | None = summary_field(
        RATIO, "L* / L: the shortest collision-free path for the visitor's body from its start "
        "into the arrival disc over the length it walked to arrival", Section.SOCIAL,
        null_when="the visitor did not arrive (or no path for its body exists)",
        column=Column(Table.SOCIAL, "path efficiency", sweep=True))
    mean_distance: float | None = summary_field(
        NONNEG, "mean visitor-robot distance over the trial", Section.SOCIAL, unit="m",
        null_when=NO_SAMPLE,
        column=Column(Table.SOCIAL, "mean robot-visitor distance", sweep=True))
    social_space_ratio: float = summary_field(
        RATIO, "share of the trial with visitor-robot distance below `metrics.d_social` = "
        "{c.metrics.d_social:g} m (the far limit of Hall's social zone)", Section.SOCIAL,
        column=Column(Table.SOCIAL, "social-space ratio (d < {c.metrics.d_social:g} m)",
                      sweep=True))
    min_time_to_collision: float | None = summary_field(
        NONNEG, "smallest time until the robot's and the visitor's discs would touch if both "
        "kept their velocities; 0 while they overlap", Section.SOCIAL, unit="s",
        null_when="robot and visitor were never on a collision course",
        column=Column(Table.SOCIAL, "min time to collision", sweep=True))
    robot_jerk: dict[str, float] = summary_field(
        Mapping(NONNEG, (
            Part("mean", column=Column(Table.SOCIAL, "robot jerk, mean", sweep=True)),
            Part("max", column=Column(Table.SOCIAL, "robot jerk, max")))),
        "the robot base centre's jerk magnitude (third differences of its positions; 0 with "
        "fewer than four)", Section.SOCIAL, unit="m/s^3")
    stalled_time: float = summary_field(
        NONNEG, "time the robot's base moved slower than `metrics.still_speed` while the "
        "visitor had not arrived", Section.SOCIAL, unit="s",
        column=Column(Table.SOCIAL, "stalled time", sweep=True))
    visitor_lost_ratio: float = summary_field(
        RATIO, "share of the trial in which the visitor had lost the robot: no line of sight "
        "between their base centres (obstacles at least 1.3 m high block it) or farther apart "
        "than `metrics.lost_distance` = {c.metrics.lost_distance:g} m (the range beyond which a "
        "walker's neighbours no longer influence it, Rio, Dachner & Warren 2018)",
        Section.SOCIAL,
        column=Column(Table.SOCIAL, "visitor lost ratio", sweep=True))
    longest_standstill_s: float = summary_field(
        NONNEG, "the longest stretch of the trial in which the robot and the visitor both "
        "moved slower than `metrics.still_speed` = {c.metrics.still_speed:g} m/s: a guide and a "
        "visitor waiting for each other (over 20 s is a failure of the guide)", Section.SOCIAL,
        unit="s")


@dataclass(frozen=True)
class TrialSummary(TrialMetrics):
    """One trial's results; one line of trials.jsonl. Field names are a public contract.

    Every field is declared here once (guide_sim.summary.fields): docs/summary.md, the
    schema and the report's columns are generated from these declarations. The JSON is
    written from this record in one place (:meth:`to_json`), keys sorted, never NaN.
    """

    scene: str = summary_field(Name(), "the scene's `name`", Section.TRIAL, required=True)
    planner: str = summary_field(
        Name(plugin=True), "the guide: a registry name (`mcts`, `mcts-beckoning`, "
        "`mcts-leading`, `apf`) or a plug-in's `package.module:Class` (docs/guides.md)",
        Section.TRIAL, required=True)
    seed: int = summary_field(
        Integer(0), "the trial's seed: the visitor's randomness and every decision's seed "
        "derive from it", Section.TRIAL, required=True)
    visitor: str = summary_field(
        Name(), "the simulated visitor (`model`, `mismatched`, `sfm` or its alias `follower`; "
        "docs/visitors.md)",
        Section.TRIAL, required=True)
    kinematic: bool = summary_field(
        Boolean(), "`true` for a planner-level trial without physics (`--kinematic`)",
        Section.TRIAL, required=True)
    time_limit: float = summary_field(
        NONNEG, "the scene's `task.time_limit`", Section.TRIAL, unit="s", required=True)
    decisions: int = summary_field(
        Integer(0), "guide decisions made (one per decision period, "
        "`prediction.motion.t_per_step` = {c.decision_period:g} s)", Section.GUIDE,
        required=True)
    plan_latency_ms: dict[str, float] = summary_field(
        Mapping(NONNEG, (Part("mean"), Part("p95", "the 95th percentile"))),
        "time the guide took per decision", Section.GUIDE, unit="ms", required=True,
        wall_clock=True)
    mcts_iterations: float | None = summary_field(
        NONNEG, "mean search iterations per decision", Section.GUIDE,
        null_when="the guide does not search (`apf`, a plug-in that reports no plan)",
        required=True)
    collisions: dict[str, int] = summary_field(
        Mapping(Integer(0), (
            Part("robot_obstacle", "the robot against walls, obstacles or board panels",
                 required=False, column=Column(Table.CONTACTS, "robot-obstacle contacts")),
            Part("robot_human", "the robot against the visitor", required=False,
                 column=Column(Table.CONTACTS, "robot-visitor contacts", sweep=True)),
            Part("robot_into_visitor", "robot-visitor onsets where the robot moved into the "
                 "visitor (ties included)", required=False,
                 column=Column(Table.CONTACTS, "robot into visitor")),
            Part("visitor_into_robot", "those where the visitor moved into the robot",
                 required=False, column=Column(Table.CONTACTS, "visitor into robot")),
            Part("robot_bystander", "the robot against a bystander (each bystander's onsets; "
                 "only in a hall with bystanders)", required=False,
                 column=Column(Table.CONTACTS, "robot-bystander contacts")),
            Part("robot_into_bystander", "robot-bystander onsets where the robot moved into "
                 "the bystander (ties included)", required=False,
                 column=Column(Table.CONTACTS, "robot into bystander", sweep=True)),
            Part("bystander_into_robot", "those where the bystander moved into the robot",
                 required=False, column=Column(Table.CONTACTS, "bystander into robot")),
            Part("robot_member", "the robot against a member of the visitor's group beside "
                 "it (only in a group trial)", required=False,
                 column=Column(Table.CONTACTS, "robot-member contacts")),
            Part("robot_into_member", "robot-member onsets where the robot moved into the "
                 "member (ties included)", required=False,
                 column=Column(Table.CONTACTS, "robot into member", sweep=True)),
            Part("member_into_robot", "those where the member moved into the robot",
                 required=False, column=Column(Table.CONTACTS, "member into robot")))),
        "contact onsets (a touch that starts after none): in physics MuJoCo's contacts; in "
        "kinematic trials overlaps of the planner's body discs (docs/metrics.md)",
        Section.SOCIAL, required=True,
        null_when="never written now; versions before contacts were counted from overlaps "
        "wrote null for kinematic trials")
    sim_time: float = summary_field(
        NONNEG, "the simulated clock at the end (for an invalid trial: where the physics "
        "diverged); physics steps of `world.timestep` = {c.world.timestep:g} s",
        Section.OUTCOME, unit="s", required=True)
    wall_time: float = summary_field(
        NONNEG, "time of the trial's loop (planning and simulation)", Section.GUIDE, unit="s",
        required=True, wall_clock=True)
    guide_cost: dict[str, float] = summary_field(
        Mapping(Number(), (
            Part("final", "C_final", column=Column(Table.COST, "C_final of the walk",
                                                   sweep=True)),
            Part("distance", "C_dist", column=Column(Table.COST, "C_dist")),
            Part("time", "C_time", column=Column(Table.COST, "C_time")),
            Part("affordance", "C_aff", column=Column(Table.COST, "C_aff")))),
        "the paper's cost (eq. 1-10) of the visitor's real walk, one position per decision "
        "period", Section.SOCIAL)
    code_version: str = summary_field(Text(), "the installed guide-sim version",
                                      Section.PROVENANCE)
    source_hash: str = summary_field(
        Text(), "sha256 (16 hex digits) of the source that ran: every `*.py` of `guide_sim` "
        "and `planner` and the files of `models/`", Section.PROVENANCE)
    config_digest: str = summary_field(
        Text(), "sha256 (16 hex digits) of `config` (`TrialConfig.digest()`)",
        Section.PROVENANCE)
    scene_hash: str | None = summary_field(
        Text(), "sha256 (16 hex digits) of the scene file's bytes", Section.PROVENANCE,
        null_when="the scene file could not be read (a scene built in Python)")
    config: dict[str, Any] = summary_field(
        AnyObject(), "the whole configuration: every key of docs/configuration.md",
        Section.TRIAL)
    time_capped_decisions: int = summary_field(
        Integer(0), "decisions whose search stopped at its time cap (`planner.time_budget` = "
        "{c.planner.time_budget:g} s) before its iteration budget (`planner.iterations` = "
        "{c.planner.iterations}); 0 for guides that do not search", Section.GUIDE)
    utterances: int = summary_field(
        Integer(0), "sentences the robot spoke (a pointing step repeats its sentence only "
        "after a change)", Section.GUIDE)
    visitor_tracking_m: dict[str, float] | None = summary_field(
        Mapping(NONNEG, (Part("mean"), Part("p90", "the 90th percentile"), Part("max"))),
        "how far the visitor's body ended each commanded step from its commanded cell "
        "(docs/visitors.md)", Section.SOCIAL, unit="m",
        null_when="kinematic (the body moves exactly as commanded), or no step came due")
    visitor_sample: dict[str, float] | None = summary_field(
        PERSON,
        "the person this trial drew for the independent visitor from its population "
        "(`visitor.follower.*`, `visitor.exhibits.*`, `perception.observer_bias_sd`; "
        "docs/visitors.md), every value inside its parameter's range", Section.TRIAL,
        null_when="the visitor draws no person (`model`, `mismatched`)", default=None)
    pointing_error_deg: dict[str, float] | None = summary_field(
        Mapping(NONNEG, (Part("mean"), Part("p90", "the 90th percentile"))),
        "angle between the executed pointing ray (the fingertip along the hand's pointing "
        "axis) and the line to its target, every control period of the gestures' holds (from "
        "a gesture step's onset to its end; docs/metrics.md)", Section.GUIDE, unit="deg",
        null_when=POINTING_NULL, default=None)
    pointing_within_5deg: float | None = summary_field(
        RATIO, "share of the gestures' hold time with `pointing_error_deg` at most 5 deg",
        Section.GUIDE, null_when=POINTING_NULL, default=None)
    gesture_onset_s: dict[str, float] | None = summary_field(
        Mapping(NONNEG, (Part("mean"), Part("max"))),
        "per step in which an arm gestures, the time from the step's start until the "
        "executed ray is first within 5 deg of its target (a step that never gets there: the "
        "whole step)", Section.GUIDE, unit="s", null_when="no step gestured with an arm "
        "(a guide without pointing, `execution.arm_gestures` false, no room for the arm), or "
        "the trial is kinematic (no arm is simulated: perception takes every gesture as "
        "executed exactly)", default=None)
    bystanders: int = summary_field(
        Integer(0), "the other visitors in the hall: `bystanders.count`, or the scene's "
        "`[bystanders] count` when that is -1 (docs/visitors.md#bystanders)", Section.TRIAL,
        default=0)
    min_bystander_distance: float | None = summary_field(
        NONNEG, "smallest robot-bystander distance (base centre to body centre) over the trial "
        "and the bystanders", Section.SOCIAL, unit="m",
        null_when="the hall held no bystander (or the trial has no sample)", default=None,
        column=Column(Table.SOCIAL, "min robot-bystander distance", sweep=True))
    bystander_personal_ratio: float | None = summary_field(
        RATIO, "share of the trial with a bystander closer to the robot than d_p = "
        "{c.metrics.d_personal:g} m (`metrics.d_personal`)", Section.SOCIAL,
        null_when="the hall held no bystander", default=None,
        column=Column(Table.SOCIAL, "bystander personal-space ratio", sweep=True))
    bystander_intrusions: int | None = summary_field(
        Integer(0), "onsets of a bystander inside the robot's d_p where the robot moved in "
        "(approached faster than the bystander, as for contacts): the bystanders' "
        "personal-space intrusions by the robot", Section.SOCIAL,
        null_when="the hall held no bystander", default=None,
        column=Column(Table.SOCIAL, "bystander intrusions by the robot", sweep=True))
    protective_stops: int = summary_field(
        Integer(0), "onsets of a protective stop of the separation monitor (guide_sim/sim/"
        "separation.py, `separation.*`): control periods in which the command drove the robot "
        "towards a person (the visitor or a bystander) inside the protective separation S_p "
        "(ISO/TS 15066), after one in which it did not; the robot then only moves away",
        Section.SOCIAL, default=0, column=Column(Table.CONTACTS, "protective stops",
                                                 sweep=True))
    min_separation_m: float | None = summary_field(
        Number(), "smallest separation between the robot's body disc and a person's (the "
        "visitor or a bystander) over the trial: centre distance less the planner's radii "
        "(0.35 m and 0.25 m); negative where the discs overlap", Section.SOCIAL, unit="m",
        null_when="the trial has no sample", default=None,
        column=Column(Table.CONTACTS, "min separation"))
    valid: bool = summary_field(
        Boolean(), "false when the physics became unstable (a MuJoCo warning, a reset, a "
        "non-finite state): the trial stopped there and is not a result; also when a robot "
        "servo is unstable at the physics step (no step runs); a summary without it is valid",
        Section.OUTCOME, default=True)
    invalid_reason: str | None = summary_field(
        Text(), "why the trial is invalid", Section.OUTCOME, null_when="the trial is valid",
        default=None)
    visitor_type_belief: dict[str, float] | None = summary_field(
        Mapping(RATIO, (Part("final", "at the last decision"),
                        Part("mean", "over the decisions"))),
        "the guide's belief p(follower) that it guides a follower rather than the paper's "
        "goal-directed walker (`mcts-adaptive`, planner/adaptive.py)", Section.GUIDE,
        null_when="the guide keeps no belief (every guide but `mcts-adaptive`)", default=None)
    group_size: int = summary_field(
        Integer(1), "how many visitors were guided together: `group.size`, or the scene's "
        "`[group] size` when that is -1 (docs/groups.md)", Section.TRIAL, default=1)
    members_arrived: int | None = summary_field(
        Integer(0), "the group's members that arrived by the time limit", Section.OUTCOME,
        null_when=GROUP_NULL, default=None)
    last_arrival_time: float | None = summary_field(
        NONNEG, "when the last member of the group first arrived", Section.OUTCOME, unit="s",
        null_when="a member did not arrive, or the visitor was guided alone", default=None,
        column=Column(Table.SOCIAL, "last member's arrival", sweep=True))
    member_ambiguity_ratio: dict[str, float] | None = summary_field(
        Mapping(RATIO, key_doc="member (0: the guided visitor)"), "each member's "
        "`ambiguity_ratio`", Section.PAPER, null_when=GROUP_NULL, default=None)
    worst_ambiguity_ratio: float | None = summary_field(
        RATIO, "the largest of `member_ambiguity_ratio`", Section.PAPER, null_when=GROUP_NULL,
        default=None, column=Column(Table.SOCIAL, "worst-member ambiguity", sweep=True))
    member_discomfort_personal_ratio: dict[str, float] | None = summary_field(
        Mapping(RATIO, key_doc="member (0: the guided visitor)"), "each member's t_dp (its "
        "distance to the robot below d_p)", Section.PAPER, null_when=GROUP_NULL, default=None)
    worst_discomfort_personal_ratio: float | None = summary_field(
        RATIO, "the largest of `member_discomfort_personal_ratio`", Section.PAPER,
        null_when=GROUP_NULL, default=None,
        column=Column(Table.SOCIAL, "worst-member t_dp", sweep=True))
    group_spread_m: dict[str, float] | None = summary_field(
        Mapping(NONNEG, (Part("mean", "over the trial", column=Column(
            Table.SOCIAL, "group spread", sweep=True)), Part("max"))),
        "the members' mean distance to the group's centre", Section.SOCIAL, unit="m",
        null_when=GROUP_NULL, default=None)
    members_left_behind: int | None = summary_field(
        Integer(0), "members that were farther than `group.left_behind_distance` = "
        "{c.group.left_behind_distance:g} m from every other member for longer than "
        "`group.left_behind_time` = {c.group.left_behind_time:g} s", Section.SOCIAL,
        null_when=GROUP_NULL, default=None,
        column=Column(Table.SOCIAL, "members left behind", sweep=True))
    min_member_distance: float | None = summary_field(
        NONNEG, "smallest robot-member distance over the trial and the members beside the "
        "guided visitor", Section.SOCIAL, unit="m",
        null_when="the visitor was guided alone (or the trial has no sample)", default=None)
    member_samples: dict[str, dict[str, float]] | None = summary_field(
        Mapping(PERSON, key_doc="member (1-4)"), "the person each member beside the guided "
        "visitor drew from its population, from its own stream (as `visitor_sample`, whose "
        "parts it has)", Section.TRIAL, null_when="the visitor was guided alone, or the "
        "members draw no person (`model`, `mismatched`)", default=None)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def to_json(self) -> str:
        """One line, keys sorted; a non-finite number is a bug here (ValueError), never NaN
        or Infinity in the file (not JSON)."""
        return json.dumps(self.to_dict(), sort_keys=True, allow_nan=False)

    def one_line(self) -> str:
        """Human-readable one-line summary for the CLI."""
        arr = f"{self.arrival_time:.1f} s" if self.arrival_time is not None else "-"
        gap = f"{self.min_distance:.2f} m" if self.min_distance is not None else "-"
        bt = " ".join(f"{k}={v:.1f}s" for k, v in sorted(self.behavior_time.items()))
        if not self.valid:
            outcome = f"INVALID ({self.invalid_reason})"
        else:
            outcome = "SUCCESS" if self.success else "FAILURE"
        return (
            f"{self.scene} {self.planner} seed={self.seed}: "
            f"{outcome} arrival={arr} "
            f"ambiguity={self.ambiguity_ratio:.3f} t_di={self.discomfort_intimate_ratio:.3f} "
            f"t_dp={self.discomfort_personal_ratio:.3f} min_dist={gap} "
            f"[{bt}] decisions={self.decisions} "
            f"latency p95={self.plan_latency_ms['p95']:.1f} ms wall={self.wall_time:.1f} s"
        )


SUMMARY_FIELDS = fields_of(TrialSummary)
"""Every summary field's declaration, by section of docs/summary.md."""

WALL_CLOCK_FIELDS = tuple(f.name for f in SUMMARY_FIELDS if f.wall_clock)
"""Summary fields that measure wall-clock time; everything else is bit-for-bit reproducible."""


@dataclass(frozen=True)
class Trajectory:
    """Positions sampled at the control rate over a trial.

    Attributes:
        t: (n,) simulated time [s].
        visitor_xy: (n, 2) visitor base centre [m].
        robot_xy: (n, 2) robot base centre [m].
        behavior: (n,) name of the behavior the robot executes at each sample.
        bystanders_xy: (n, k, 2) the bystanders' centres [m] (None: the hall held none; not
            saved: a study's trajectory files keep the four arrays above).
    """

    t: np.ndarray
    visitor_xy: np.ndarray
    robot_xy: np.ndarray
    behavior: tuple[str, ...]
    bystanders_xy: np.ndarray | None = None

    def save(self, path: str) -> None:
        np.savez_compressed(path, t=self.t, visitor_xy=self.visitor_xy, robot_xy=self.robot_xy,
                            behavior=np.array(self.behavior))

    @classmethod
    def load(cls, path: str) -> Trajectory:
        with np.load(path) as z:
            return cls(z["t"], z["visitor_xy"], z["robot_xy"], tuple(str(b) for b in z["behavior"]))


class TrajectoryBuffer:
    """Samples appended at the control rate, turned into a Trajectory at the end."""

    def __init__(self) -> None:
        self._t: list[float] = []
        self._visitor: list[np.ndarray] = []
        self._robot: list[np.ndarray] = []
        self._behavior: list[str] = []
        self._bystanders: list[np.ndarray] = []

    def append(self, t: float, visitor_xy: np.ndarray, robot_xy: np.ndarray,
               behavior: str, bystanders_xy: np.ndarray | None = None) -> None:
        self._t.append(t)
        self._visitor.append(visitor_xy)
        self._robot.append(robot_xy)
        self._behavior.append(behavior)
        if bystanders_xy is not None:
            self._bystanders.append(bystanders_xy)

    def trajectory(self) -> Trajectory:
        crowd = np.array(self._bystanders).reshape(len(self._t), -1, 2) \
            if self._bystanders else None
        return Trajectory(np.array(self._t), np.array(self._visitor).reshape(-1, 2),
                          np.array(self._robot).reshape(-1, 2), tuple(self._behavior), crowd)


@dataclass(frozen=True)
class TrialResult:
    """A trial's summary, its trajectory, and what the robot said: ((time [s], text), ...)."""

    summary: TrialSummary
    trajectory: Trajectory
    utterances: tuple[tuple[float, str], ...] = ()

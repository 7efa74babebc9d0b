"""The group in a trial: the guided visitor (member 0, the plant's visitor body) and up to
four more visitors of the same kind, each with its own draw, perception and body (a mocap
body of the plant, placed every control period like a bystander's: the separation monitor
protects it, it blocks sight), walking together with the group forces
(guide_sim.visitors.group) and measured (guide_sim.summary.group_metrics).

Every decision each member decides on what it perceives from where it stands (the others'
bodies block its sight); every control period each member's velocity relaxes towards its own
walk, the group forces added, and member 0's body is commanded there for the period.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import TrialConfig
from guide_sim.scene import Scene
from guide_sim.sim.plants.plant import Plant
from guide_sim.summary.group_metrics import group_metrics
from guide_sim.trial.visitors import make_visitor
from guide_sim.visitors.base import RobotCue, Visitor, watches
from guide_sim.visitors.group import (
    SIGHT_T,
    force_constants,
    start_positions,
    walk_members,
)
from guide_sim.visitors.group_params import effective_size, speed_factor
from planner.layout import Layout

GROUP_STREAM = 0x6A0
"""Seed-sequence word of the members' own streams."""


def group_size(scene: Scene, config: TrialConfig) -> int:
    """How many visitors trial of ``scene`` under ``config`` guides (``group.size``, or the
    scene's ``[group] size``)."""
    return effective_size(getattr(scene, "group_size", 1), config.group)


def member_seed(seed: int, member: int, config: TrialConfig) -> int:
    """The seed of member ``member`` >= 1 of trial ``seed`` (its own stream)."""
    ss = np.random.SeedSequence([seed, config.group.seed, GROUP_STREAM, member])
    return int(ss.generate_state(1)[0])


def group_starts(scene: Scene, config: TrialConfig) -> np.ndarray:
    """(n, 2) [m] where the members start (member 0 at the scene's human start); a group that
    does not fit there is a GuideSimError naming the scene."""
    n = group_size(scene, config)
    lay = scene.layout
    size = np.array(scene.hall_size, float)

    def free(p: np.ndarray) -> bool:
        return bool(np.all(p > 0) and np.all(p < size) and lay.lookup(lay.free_human, p))

    starts = start_positions(np.array(scene.task.human_start, float), scene.task.human_heading,
                             n, free, config.group, np.array(scene.task.robot_start, float),
                             body_gap(lay))
    if starts is None:
        raise GuideSimError(f"scene {scene.name}: a group of {n} (group.size) does not fit "
                            "at task.human_start (each member needs a free place beside or "
                            "behind the first, clear of the robot's start)")
    return starts


def body_gap(layout: Layout) -> float:
    """Centre to centre [m] two members keep (their bodies' radii with a margin of 0.1 m):
    where they start, and as they walk (guide_sim.visitors.group.walk_members)."""
    return 2 * layout.human_radius + 0.1


def _at(scene: Scene, xy: np.ndarray) -> Scene:
    """``scene`` with its human start at ``xy`` (the planner's layout kept: it does not
    depend on it)."""
    task = dataclasses.replace(scene.task, human_start=(float(xy[0]), float(xy[1])))
    new = dataclasses.replace(scene, task=task)
    if "layout" in scene.__dict__:
        new.__dict__["layout"] = scene.__dict__["layout"]
    return new


class TrialGroup:
    """The members of a trial's group beside the guided visitor ``person`` (member 0)."""

    def __init__(self, scene: Scene, config: TrialConfig, seed: int, visitor: str,
                 person: Visitor, plant: Plant) -> None:
        self.scene, self.params, self.plant = scene, config.group, plant
        self.starts = group_starts(scene, config)
        self.n = len(self.starts)
        self.members: list[Visitor] = [person] + [
            make_visitor(visitor, _at(scene, self.starts[j]), config,
                         member_seed(seed, j, config)) for j in range(1, self.n)]
        self.xy = self.starts.copy()
        """(n, 2) [m] the members now (row 0 the plant's visitor, measured)."""
        self.v = np.zeros((self.n, 2))
        self.targets = np.repeat(self.xy[:1], self.n, axis=0)
        self.ends = np.zeros(self.n)
        """When each member's commanded target is due [s]."""
        self.factor = speed_factor(self.n, self.params)
        lay = scene.layout
        ny, nx = lay.shape
        self._walls = (np.ascontiguousarray(lay.free_human.reshape(-1)), nx, ny,
                       float(lay.cell), float(scene.hall_size[0]), float(scene.hall_size[1]))
        """The free cells the members walk on, as guide_sim.visitors.group.walk_members
        takes them."""
        self._sight = (lay.sight_free, SIGHT_T, np.ones((self.n, self.n), np.bool_))
        """The cells that do not block sight, the segment samples and the (n, n) scratch of
        who sees whom (the group forces act among members who see each other)."""
        self._forces = (body_gap(lay), *force_constants(self.params))
        self._force = np.zeros((self.n, 2))
        self.log: list[np.ndarray] = []
        self.arrival: list[float | None] = [None] * self.n
        self.contact_samples: list[tuple[int, int]] = []
        self._onsets = np.zeros(self.n - 1, int)
        self._dest = np.array(scene.destination.view_point, float)
        self._radius = scene.task.arrival_radius
        self._has_contacts = plant.bystander_contacts() is not None
        self._seen_onsets = 0
        self._keep = config.visitor.personal_distance + lay.robot_radius + lay.human_radius
        """No member steps closer to the robot's centre than this [m] (every visitor keeps
        ``visitor.personal_distance`` from the robot, docs/visitors.md)."""
        self._history = [self.xy[1:].copy()] * (config.prediction.history + 1)
        self._decision_ticks = round(config.decision_period / plant.control_dt)

    @property
    def extra(self) -> int:
        """The members beside member 0 (their bodies: the plant's first mocap bodies)."""
        return self.n - 1

    def others_xy(self) -> np.ndarray:
        """(n - 1, 2) members 1.. now."""
        return self.xy[1:].copy()

    def velocity(self) -> np.ndarray:
        return self.v[1:].copy()

    def history(self) -> np.ndarray:
        """(n - 1, l + 1, 2) members 1.. at the last l + 1 decisions, oldest first (the
        guide's ``Observation.members_history_xy``)."""
        return np.stack(self._history, axis=1)

    # --- the decisions ------------------------------------------------------------------------
    def lead(self, target: np.ndarray, duration: float, now: float) -> None:
        """Member 0 was commanded to ``target`` for ``duration`` [s] from ``now``."""
        self.targets[0], self.ends[0] = np.asarray(target, float), now + duration

    def _cue(self, j: int, cue: RobotCue) -> RobotCue:
        """What member ``j`` is shown: the bodies seen from where it stands (the other
        members and the bystanders block its sight)."""
        b = cue.bodies
        others = np.concatenate([self.xy[[i for i in range(self.n) if i != j]],
                                 np.asarray(b.bystanders_xy, float).reshape(-1, 2)[self.extra:]])
        return dataclasses.replace(cue, bodies=dataclasses.replace(
            b, visitor_xy=self.xy[j].copy(), bystanders_xy=others))

    def decide(self, cue: RobotCue, now: float, period: float) -> None:
        """Members 1.. decide their next targets from what they perceive."""
        for j in range(1, self.n):
            self.targets[j] = self.members[j].decide(self.xy[j].copy(), self._cue(j, cue))
            self.ends[j] = now + period

    @property
    def watching(self) -> bool:
        """Whether a member 1.. still watches the gesture of this step
        (guide_sim.visitors.base.watches)."""
        return any(watches(m) for m in self.members[1:])

    def reconsider(self, cue: RobotCue, now: float, remaining: float) -> None:
        """Members 1.. that still watch it see the gesture of this step as it is now
        (guide_sim.visitors.base)."""
        for j in range(1, self.n):
            m = self.members[j]
            if not (hasattr(m, "reconsider") and watches(m)):
                continue
            target = m.reconsider(self.xy[j].copy(), self._cue(j, cue), remaining)
            if target is not None:
                self.targets[j], self.ends[j] = target, now + remaining

    # --- one control period -------------------------------------------------------------------
    def advance(self, now: float, robot_xy: np.ndarray) -> None:
        """Walk every member through the next control period: members 1.. where their bodies
        will be, member 0's body commanded there (guide_sim.visitors.group.walk_members)."""
        plant = self.plant
        dt = plant.control_dt
        self.xy[0] = plant.visitor_xy()
        for j in range(1, self.n):
            steer = self.members[j].steer(now, self.xy[j].copy(), robot_xy)
            if steer is not None:
                self.targets[j], self.ends[j] = np.asarray(steer[0], float), now + steer[1]
        p = self.params
        walk_members(self.xy, self.v, self.targets, self.ends, now, dt, self.factor,
                     float(robot_xy[0]), float(robot_xy[1]), self._keep, *self._forces, p.tau,
                     p.max_speed, *self._walls, *self._sight, self._force)
        plant.command_visitor(self.xy[0] + self.v[0] * dt, dt)

    def after(self, now: float, tick: int) -> None:
        """After the plant's period: member 0 measured, the members logged, arrivals and
        robot contacts noted."""
        self.xy[0] = self.plant.visitor_xy()
        self.log.append(self.xy.copy())
        if len(self.log) % self._decision_ticks == 0:
            self._history = self._history[1:] + [self.xy[1:].copy()]
        dx, dy = self._dest.tolist()
        for j, (x, y) in enumerate(self.xy.tolist()):
            if self.arrival[j] is None and math.hypot(x - dx, y - dy) <= self._radius:
                self.arrival[j] = now
        if self._has_contacts:
            total = self.plant.collisions().get("robot_bystander", 0)
            if total == self._seen_onsets:
                return  # no new robot contact with any mocap body
            self._seen_onsets = total
            counts = self.plant.bystander_contacts()[:self.extra]
            for j in np.flatnonzero(counts > self._onsets):
                self.contact_samples += [(tick, int(j))] * int(counts[j] - self._onsets[j])
            self._onsets = np.maximum(self._onsets, counts)

    @property
    def all_arrived(self) -> bool:
        return all(a is not None for a in self.arrival)

    def trajectory(self) -> np.ndarray:
        """(k, n, 2) [m] every member at every sample."""
        return np.array(self.log).reshape(-1, self.n, 2)

    def summary(self, t: np.ndarray, robot_xy: np.ndarray, dt: float, config: TrialConfig,
                time_limit: float, robot_start: np.ndarray) -> dict[str, Any]:
        """The summary's group fields, with the people the members beside the guided visitor
        drew (``member_samples``)."""
        out = group_metrics(self.scene, t, self.trajectory(), robot_xy, dt, config,
                            self.arrival, time_limit, self.starts, robot_start,
                            self.contact_samples if self._has_contacts else None)
        drawn = {str(j): m.sampled for j, m in enumerate(self.members)
                 if j and m.sampled is not None}
        return {**out, "member_samples": drawn or None}

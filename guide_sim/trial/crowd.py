"""The bystanders in a trial: built from the configuration, walked every control period beside
the guided visitor, shown to the plant (whose robot yields to them and whose bodies block
sight) and to an independent visitor (they are its navground neighbours), and measured
(guide_sim.summary.crowd_metrics).

The model visitor is sampled from the paper's model, which knows no other people, so it walks
as the model says; the bystanders give way to it (it is their neighbour), and in physics the
bodies touch rather than overlap.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import MetricParams, TrialConfig
from guide_sim.scene import Scene
from guide_sim.sim.plants.plant import Plant
from guide_sim.summary.crowd_metrics import crowd_metrics
from guide_sim.summary.results import Trajectory
from guide_sim.visitors.base import Visitor
from guide_sim.visitors.bystanders import Crowd, check_bystanders
from guide_sim.visitors.locomotion import Neighbour


def make_crowd(scene: Scene, config: TrialConfig, seed: int) -> Crowd | None:
    """The bystanders of trial ``seed`` (None: the hall holds none). A count that does not
    fit the hall is a GuideSimError naming the scene and the count."""
    if check_bystanders(scene, config.bystanders) == 0:
        return None
    return Crowd(scene, config.bystanders, config.visitor.follower, config.visitor.exhibits,
                 config.visitor.personal_distance, config.execution.control_dt, seed,
                 yield_braking=config.visitor_body.yield_braking,
                 yield_margin=config.visitor_body.yield_margin)


class TrialCrowd:
    """A trial's crowd, its plant and its visitor, stepped by the closed loop."""

    def __init__(self, crowd: Crowd, plant: Plant, visitor: Visitor, *, members: int = 0
                 ) -> None:
        held = getattr(plant, "n_bystanders", None)
        if held is not None and held != crowd.count + members:
            raise GuideSimError(f"plant: built for {held} bystanders, the trial has "
                                f"{crowd.count} (make it with guide_sim.trial.loop.make_plant)")
        self.crowd, self.plant, self.visitor = crowd, plant, visitor
        self.members: tuple[np.ndarray, np.ndarray] = (np.zeros((members, 2)),
                                                       np.zeros((members, 2)))
        """(m, 2) positions and velocities of the visitor's group members beside it, whose
        bodies the plant holds before the bystanders' (guide_sim.trial.group)."""
        self._members = members
        layout = crowd.scene.layout
        self._r_robot, self._r_human = layout.robot_radius, layout.human_radius
        self.start = crowd.xy.copy()
        self.contact_samples: list[tuple[int, int]] = []
        self._onsets = np.zeros(crowd.count, int)
        self._robot_prev = self._robot_start = plant.robot_xy()
        self._visitor_prev = plant.visitor_xy()
        self._has_contacts = plant.bystander_contacts() is not None
        self.place()

    def place(self) -> None:
        """Place the bodies: the group's members, then the bystanders."""
        crowd = self.crowd
        if not self._members:
            self.plant.place_bystanders(crowd.xy, crowd.velocity)
            return
        xy, v = self.members
        self.plant.place_bystanders(np.concatenate([xy, crowd.xy]),
                                    np.concatenate([v, crowd.velocity]))

    def before_steer(self) -> None:
        """An independent visitor walks round the bystanders (its navground neighbours)."""
        if hasattr(self.visitor, "others"):
            self.visitor.others = self.crowd.neighbours()

    def advance(self) -> None:
        """Walk the bystanders through the next control period (the robot and the visitor as
        they move now their neighbours) and place their bodies."""
        plant, crowd = self.plant, self.crowd
        dt = plant.control_dt
        robot, visitor = plant.robot_xy(), plant.visitor_xy()
        v_robot, v_visitor = (robot - self._robot_prev) / dt, (visitor - self._visitor_prev) / dt
        self._robot_prev, self._visitor_prev = robot, visitor
        crowd.advance(plant.sim_time + dt, Neighbour(robot, self._r_robot, v_robot),
                      Neighbour(visitor, self._r_human, v_visitor))
        self.place()

    def note_contacts(self, sample: int) -> None:
        """Remember (sample, bystander) of each new robot-bystander contact onset of a plant
        with contacts."""
        if not self._has_contacts:
            return
        if self.plant.collisions().get("robot_bystander", 0) == len(self.contact_samples):
            return  # no new onset (the kinematic plant has none: None, never called)
        counts = self.plant.bystander_contacts()[self._members:]
        for j in np.flatnonzero(counts > self._onsets):
            self.contact_samples += [(sample, int(j))] * int(counts[j] - self._onsets[j])
        self._onsets = np.maximum(self._onsets, counts)

    def summary(self, traj: Trajectory, dt: float, params: MetricParams) -> dict[str, Any]:
        """The summary's bystander fields, ``collisions`` the bystander parts of its own."""
        has_contacts = self._has_contacts
        crowd = traj.bystanders_xy if traj.bystanders_xy is not None else \
            np.zeros((len(traj.t), self.crowd.count, 2))
        m = crowd_metrics(self.crowd.scene, traj.robot_xy, crowd, dt, params,
                          robot_start=self._robot_start, bystanders_start=self.start,
                          contact_samples=self.contact_samples if has_contacts else None)
        return {"bystanders": self.crowd.count,
                "min_bystander_distance": m.min_bystander_distance,
                "bystander_personal_ratio": m.bystander_personal_ratio,
                "bystander_intrusions": m.bystander_intrusions,
                "collisions": m.collisions}

"""Contact onsets of the robot in a simulated trial, counted per kind of pair.

After every physics step that has contacts (or had them the step before) the plant hands its
MjData to :class:`ContactCounter`, which counts an *onset* when a kind of pair touches after a
step in which it did not: the robot against an obstacle (walls, display cases, boards; not the
floor), the robot against the visitor, the robot against each bystander; and remembers the
pairs of the robot's own bodies that touched (for the gesture bench: not collisions).
"""

from __future__ import annotations

import mujoco
import numpy as np

from guide_sim.sim import names


class ContactCounter:
    """Contact onsets per kind in one model's data (reset: a new counter)."""

    def __init__(self, model: mujoco.MjModel, bystanders: int) -> None:
        m = model
        self._geom_body = m.geom_bodyid
        self._body_names = body_names = [m.body(i).name for i in range(m.nbody)]
        geom_body = m.geom_bodyid
        self._robot_geom = np.array([body_names[b].startswith(names.ROBOT_PREFIX)
                                     for b in geom_body])
        self._visitor_geom = np.array([body_names[b].startswith(names.VISITOR_PREFIX)
                                       for b in geom_body])
        self._geom_bystander = np.array([int(body_names[b].removeprefix(
            names.BYSTANDER_PREFIX)) if body_names[b].startswith(names.BYSTANDER_PREFIX)
            else -1 for b in geom_body])
        """Per geom: the bystander it belongs to (-1: none)."""
        floor = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, names.FLOOR)
        self._obstacle_geom = ~self._robot_geom & ~self._visitor_geom & (
            self._geom_bystander < 0)
        if floor >= 0:
            self._obstacle_geom[floor] = False
        self.n_bystanders = bystanders
        self._touching = {"robot_obstacle": False, "robot_human": False}
        self.touching_any = False
        """Some kind of pair touched at the last count: the next step must be counted too."""
        self._contacts = {"robot_obstacle": 0, "robot_human": 0}
        self._bystander_touching = np.zeros(bystanders, bool)
        self._bystander_onsets = np.zeros(bystanders, int)
        self._self_contacts: set[tuple[str, str]] = set()

    def count(self, d: mujoco.MjData) -> None:
        """Count contact onsets (a new touch after none) per pair type."""
        n = d.ncon
        if n == 0:
            self._untouched()
            return
        g1, g2 = d.contact.geom1[:n], d.contact.geom2[:n]
        rob = self._robot_geom[g1] | self._robot_geom[g2]
        if not rob.any():  # people touching each other or the walls: no robot pair
            self._untouched()
            return
        both = self._robot_geom[g1] & self._robot_geom[g2]
        if both.any():
            self._count_self_contacts(g1[both], g2[both])
        obs = (self._robot_geom[g1] & self._obstacle_geom[g2]) | (
            self._robot_geom[g2] & self._obstacle_geom[g1])
        hum = (self._robot_geom[g1] & self._visitor_geom[g2]) | (
            self._robot_geom[g2] & self._visitor_geom[g1])
        now = {"robot_obstacle": bool((rob & obs).any()), "robot_human": bool((rob & hum).any())}
        for k, touching in now.items():
            if touching and not self._touching[k]:
                self._contacts[k] += 1
            self._touching[k] = touching
        self.touching_any = any(now.values())
        if self.n_bystanders:
            self._count_bystander_contacts(g1, g2)

    def _untouched(self) -> None:
        """No pair with the robot touches now."""
        self._touching["robot_obstacle"] = self._touching["robot_human"] = False
        self.touching_any = False
        self._bystander_touching[:] = False

    def _count_bystander_contacts(self, g1: np.ndarray, g2: np.ndarray) -> None:
        """Robot contact onsets per bystander."""
        which = self._geom_bystander
        hit = np.concatenate([which[g2][self._robot_geom[g1]], which[g1][self._robot_geom[g2]]])
        touching = np.zeros(self.n_bystanders, bool)
        touching[hit[hit >= 0]] = True
        self._bystander_onsets += touching & ~self._bystander_touching
        self._bystander_touching = touching
        self.touching_any = self.touching_any or bool(touching.any())

    def _count_self_contacts(self, g1: np.ndarray, g2: np.ndarray) -> None:
        body = self._geom_body
        for a, b in zip(body[g1], body[g2], strict=True):
            n1, n2 = self._body_names[a], self._body_names[b]
            self._self_contacts.add((min(n1, n2), max(n1, n2)))

    def collisions(self) -> dict[str, int]:
        """Contact onsets by kind; ``robot_bystander`` only in a hall with bystanders."""
        if self.n_bystanders:
            return self._contacts | {"robot_bystander": int(self._bystander_onsets.sum())}
        return dict(self._contacts)

    def bystander_onsets(self) -> np.ndarray:
        """(n,) robot contact onsets with each bystander so far."""
        return self._bystander_onsets.copy()

    def self_contacts(self) -> list[tuple[str, str]]:
        """Pairs of robot bodies (sorted names) that touched each other."""
        return sorted(self._self_contacts)

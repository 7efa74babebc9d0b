"""Which configuration keys the built-in guides, visitors and bystanders read.

A key that no part of a trial reads changes nothing but the configuration's digest: a sweep
over it (``experiment --set KEY=V1,V2``) runs identical trials under different names, and
``run --set`` of it is a setting that does nothing. :data:`READERS` declares, per family of
keys, the only parts that read it; every key not listed is read by every trial (the loop,
the plants, the metrics, the paper's cost of the walk). A plug-in guide is handed the whole
configuration (``from_scene(scene, config)``) and may read any key, and so may a guide or
visitor this table does not name (DECLARED_GUIDES, DECLARED_VISITORS): with one of them in a
study, no key is flagged.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

MCTS_GUIDES = frozenset({"mcts", "mcts-beckoning", "mcts-leading", "mcts-adaptive"})
ADAPTIVE = frozenset({"mcts-adaptive"})
"""The guide with perception and a belief in its model (planner/adaptive.py)."""
SFM = frozenset({"sfm", "follower"})
DECLARED_GUIDES = MCTS_GUIDES | {"apf"}
DECLARED_VISITORS = SFM | {"model", "mismatched"}
"""The guides and visitors whose reading READERS declares; any other (a plug-in, a guide or
visitor added since) counts as reading every key."""


@dataclass(frozen=True)
class Readers:
    """The only parts of a trial that read a family of keys.

    Attributes:
        prefix: The keys (a dotted prefix ending in ``.``, or one whole key).
        guides: The built-in guides that read them.
        visitors: The visitors that read them.
        bystanders: Whether bystanders read them (when the hall holds any).
        groups: Whether a trial guiding a group reads them (``group.size`` > 1, or the
            scene's ``[group] size``: its members, their forces and the group's metrics).
    """

    prefix: str
    guides: frozenset[str] = frozenset()
    visitors: frozenset[str] = frozenset()
    bystanders: bool = False
    groups: bool = False

    def covers(self, key: str) -> bool:
        return key.startswith(self.prefix) if self.prefix.endswith(".") else key == self.prefix

    def describe(self) -> str:
        parts = []
        if self.guides:
            parts.append(f"the guide{'s' if len(self.guides) > 1 else ''} "
                         f"{', '.join(sorted(self.guides))}")
        if self.visitors:
            parts.append(f"the visitor{'s' if len(self.visitors) > 1 else ''} "
                         f"{' / '.join(sorted(self.visitors))}")
        if self.bystanders:
            parts.append("bystanders")
        if self.groups:
            parts.append("trials guiding a group (group.size > 1)")
        return " and ".join(parts)


READERS: tuple[Readers, ...] = (
    Readers("apf.", guides=frozenset({"apf"})),
    Readers("planner.visitor_model.", guides=ADAPTIVE),
    Readers("planner.follower.", guides=ADAPTIVE),
    Readers("planner.belief.", guides=ADAPTIVE),
    Readers("planner.group.", guides=ADAPTIVE),  # its group simulations only
    Readers("planner.", guides=MCTS_GUIDES),
    Readers("cost.w_disc", guides=ADAPTIVE),  # its group simulations only
    Readers("cost.personal_zone", guides=ADAPTIVE),
    Readers("behaviors.pointing.", guides=frozenset({"mcts", "mcts-beckoning"}) | ADAPTIVE),
    Readers("behaviors.beckoning.", guides=frozenset({"mcts-beckoning"}) | ADAPTIVE),
    Readers("visitor.follower.", visitors=SFM, bystanders=True),
    Readers("visitor.exhibits.", visitors=SFM, bystanders=True),
    Readers("visitor.mismatched_legibility_scale", visitors=frozenset({"mismatched"})),
    Readers("bystanders.", bystanders=True),
    Readers("group.", groups=True),
)
"""Families of keys and the only parts that read them (the first that covers a key)."""


EVERY_TRIAL = frozenset({"group.size"})
"""Keys inside a family of READERS that every trial reads (how many visitors it guides)."""


def readers_of(key: str) -> Readers | None:
    """The parts that read ``key``, None if every trial does."""
    if key in EVERY_TRIAL:
        return None
    return next((r for r in READERS if r.covers(key)), None)


def unread(keys: Iterable[str], guides: Iterable[str], visitor: str, bystanders: bool,
           groups: bool = False) -> dict[str, str]:
    """Of ``keys``, those that no trial of these ``guides`` with this ``visitor`` reads
    (``bystanders``: whether the halls hold any; ``groups``: whether a trial guides a
    group), each with who would read it. Empty when a
    guide or the visitor is one READERS does not declare (a plug-in may read any key)."""
    guides = list(guides)
    if not set(guides) <= DECLARED_GUIDES or visitor not in DECLARED_VISITORS:
        return {}
    out = {}
    for key in keys:
        r = readers_of(key)
        if r is None:
            continue
        read = (any(g in r.guides for g in guides) or visitor in r.visitors
                or (r.bystanders and bystanders) or (r.groups and groups))
        if not read:
            out[key] = f"read only by {r.describe()}"
    return out

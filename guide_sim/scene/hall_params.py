"""The difficulty knobs of generated halls (configuration keys ``halls.*``).

A generated hall (``generated:SEED``, guide_sim.scene.halls) is drawn from its seed and these
knobs: the same seed and knobs give the same scene file, byte for byte. Benchmarks that sample
their environments expose the same kind of knobs: ProcTHOR's room count and clutter (Deitke et
al., "ProcTHOR: Large-Scale Embodied AI Using Procedural Generation", NeurIPS 2022),
Arena-Rosnav's obstacle counts of its random maps (Kaestner et al., IROS 2021).
"""

from __future__ import annotations

from dataclasses import dataclass

from planner.params import Checked, param, require


@dataclass(frozen=True)
class HallParams(Checked):
    """How generated halls are drawn (``generated:SEED``, docs/scene-format.md#generated-halls).

    The defaults give halls about as large and as full as the shipped scenes (16 m x 12 m,
    four obstacles and one or two avoid areas)."""

    size_min: float = param(12.0, 8.0, 40.0, unit="m")
    """Smallest side of a generated hall [m]: each side is drawn uniformly from
    [size_min, size_max] in steps of the 0.2 m grid cell."""
    size_max: float = param(18.0, 8.0, 40.0, unit="m")
    """Largest side of a generated hall [m] (at least size_min; 40 m x 40 m is 40,000 grid
    cells, within the loader's 100,000)."""
    clutter: float = param(2.5, 0.0, 8.0, unit="1/100 m^2")
    """Display cases and partitions per 100 m^2 of floor (the shipped halls hold 3-4 on
    192 m^2: about 2); about a third of them are thin partitions (0.1-0.4 m)."""
    avoid_count: int = param(2, 1, 6)
    """Avoid areas per hall, at most: the first on the route a visitor walking straight to
    the destination would take, the others on it or beside it (fewer when ten places for one
    are all too near the start, the destination or another area)."""
    avoid_size: float = param(2.4, 0.6, 6.0, unit="m")
    """Typical side of an avoid area [m]: each side is drawn from 0.6 to 1.4 times this (the
    shipped halls' areas are 2.6 m x 4.4 m and 4.5 m x 4-6 m)."""

    def _check(self) -> None:
        require(self.size_min <= self.size_max, "size_min", self.size_min,
                f"at most size_max ({self.size_max:g} m)")

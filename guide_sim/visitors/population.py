"""A population of independent visitors: each trial draws one person from the distributions of
``visitor.follower.*`` and ``visitor.exhibits.*`` with the trial's seed (a stream of its own),
every value inside the range its parameter declares (the literature's range for individuals).
The summary records the draw (``visitor_sample``), together with the pointing bias the
visitor's perception drew (``perception.observer_bias_sd``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from guide_sim.visitors.params import ExhibitParams, FollowerParams
from planner.params import field_range

POPULATION_STREAM = 0xF011
"""The seed-sequence word of the population's draws (other streams of the trial untouched)."""


@dataclass(frozen=True)
class Individual:
    """One sampled visitor.

    Attributes:
        free_speed: Its free walking speed [m/s].
        gap: The spacing [m] at which it follows at its free speed.
        side_offset: How far to the side of its leader's track it walks [m] (> 0 left,
            < 0 right).
        delay: Its reaction delay to a leader [s].
        attention: Its probability of stopping at a board it passes.
        personal_distance: The gap [m] it keeps between its body and the robot's (and
            other bodies') while walking.
    """

    free_speed: float
    gap: float
    side_offset: float
    delay: float
    attention: float
    personal_distance: float

    def as_dict(self) -> dict[str, float]:
        return asdict(self)


def truncated_normal(rng: np.random.Generator, mean: float, sd: float, low: float,
                     high: float) -> float:
    """A normal draw kept inside [low, high] (redrawn until inside; ``mean`` itself, clipped,
    after 100 misses or without spread)."""
    if sd > 0.0:
        for _ in range(100):
            x = float(rng.normal(mean, sd))
            if low <= x <= high:
                return x
    return float(min(max(mean, low), high))


def _draw(rng: np.random.Generator, record: object, name: str) -> float:
    """``record.name`` drawn with spread ``record.name_sd`` inside the range ``name`` declares."""
    rng_range = field_range(record, name)
    assert rng_range is not None, name
    return truncated_normal(rng, getattr(record, name), getattr(record, f"{name}_sd"),
                            rng_range.low, rng_range.high)


def sample_individual(follower: FollowerParams, exhibits: ExhibitParams, seed: int
                      ) -> Individual:
    """The visitor of trial ``seed``: the same seed, the same person (the draws in a fixed
    order; a quantity added later is drawn after the others, so earlier draws keep their
    values)."""
    rng = np.random.default_rng(np.random.SeedSequence([seed, POPULATION_STREAM]))
    free_speed, gap = _draw(rng, follower, "free_speed"), _draw(rng, follower, "gap")
    side = _draw(rng, follower, "side_offset") * (1.0 if rng.random() < 0.5 else -1.0)
    delay = _draw(rng, follower, "delay")
    attention = _draw(rng, exhibits, "attention")
    return Individual(free_speed=free_speed, gap=gap, side_offset=side, delay=delay,
                      attention=attention,
                      personal_distance=_draw(rng, follower, "personal_distance"))


def dwell_time(rng: np.random.Generator, params: ExhibitParams) -> float:
    """A dwell time [s] at a board: log-normal with median ``dwell_median`` and spread
    ``dwell_sigma``, at most ``dwell_max``."""
    t = params.dwell_median * math.exp(params.dwell_sigma * float(rng.normal()))
    return min(t, params.dwell_max)

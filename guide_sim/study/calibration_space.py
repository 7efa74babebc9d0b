"""What ``guide-sim calibrate --fit`` fits and how it scores a point: the follower population's
free parameters (each over the range its configuration key declares, the literature's), and
the objective against the paper's real-world APF row with the noise of its estimate.

**Free parameters** (:data:`FREE`): the means of the population the literature leaves widest,
and the spread that lets some visitors walk close and others far: the gap (Jelic et al. 2012),
the side offset (Moussaid et al. 2010; the range ours), the personal distance and its spread
(Hall 1966; Walters et al. 2005; Siebert et al. 2020) and the attention to exhibits (Serrell
1997). Every other parameter keeps its cited value. A point is a vector in the unit cube,
mapped linearly onto the keys' declared ranges; a gap closer than the personal distance allows
(``visitor.follower.personal_distance`` + both radii + FOLLOWER_RAMP) is raised to it.

**Objective.** Per scene and metric m (success, ambiguity, t_dp) the trials' mean x, its
standard error s and the paper's value p give the expected squared error of the point's true
mean, (x - p)^2 + s^2, over the metric's scale squared (:data:`SCALE`); the objective is the
root of their mean. A point measured on few or scattered trials scores worse than its mean
alone: the noise of the estimate is in the objective.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.scene.hall import HUMAN_RADIUS, ROBOT_RADIUS
from guide_sim.study.calibration_inputs import PLANNER
from guide_sim.study.paper_results import PAPER_REAL_WORLD, PAPER_SCENES
from guide_sim.study.records import TrialRecord
from guide_sim.visitors.params import FOLLOWER_RAMP
from planner.params import field_range

GAP, PERSONAL = "visitor.follower.gap", "visitor.follower.personal_distance"

SCALE = {"success": 0.08, "ambiguity_ratio": 0.03, "discomfort_personal_ratio": 0.06}
"""Each metric's error is counted in these units: the fit's targets (issue 34: success
+-0.08, ambiguity +-0.03, t_dp +-0.06 of the paper's row)."""
METRICS = tuple(SCALE)


@dataclass(frozen=True)
class FreeParameter:
    """One fitted key, its declared range (the literature's) and where that range is from."""

    key: str
    source: str

    @property
    def bounds(self) -> tuple[float, float]:
        *path, name = self.key.split(".")
        record = DEFAULT_CONFIG
        for part in path:
            record = getattr(record, part)
        r = field_range(record, name)
        assert r is not None and r.low is not None and r.high is not None, self.key
        return float(r.low), float(r.high)


FREE: tuple[FreeParameter, ...] = (
    FreeParameter(GAP, "Jelic et al. 2012: the weakly constrained regime of walking in line"),
    FreeParameter("visitor.follower.side_offset",
                  "Moussaid et al. 2010: single file to abreast (range ours)"),
    FreeParameter(PERSONAL, "Hall 1966; Walters et al. 2005; Siebert et al. 2020"),
    FreeParameter("visitor.follower.personal_distance_sd",
                  "spread between people (Siebert et al. 2020; range ours)"),
    FreeParameter("visitor.exhibits.attention", "Serrell 1997: fewer than half the elements"),
)
"""The fitted keys, in the order of a point's coordinates."""


def keys() -> tuple[str, ...]:
    return tuple(p.key for p in FREE)


def values_of(unit: Sequence[float]) -> dict[str, float]:
    """The configuration values of a point of the unit cube (rounded to 4 decimals, so a point
    is one configuration, written and read back the same), the gap raised where the personal
    distance needs it."""
    out = {}
    for p, u in zip(FREE, unit, strict=True):
        low, high = p.bounds
        out[p.key] = round(low + float(min(max(u, 0.0), 1.0)) * (high - low), 4)
    if GAP in out and PERSONAL in out:
        need = out[PERSONAL] + ROBOT_RADIUS + HUMAN_RADIUS + FOLLOWER_RAMP
        out[GAP] = round(max(out[GAP], math.ceil(need * 1e4 - 1e-6) / 1e4), 4)
    return out


def unit_of(values: Mapping[str, float]) -> np.ndarray:
    """The point of the unit cube of configuration values (inverse of :func:`values_of`)."""
    out = []
    for p in FREE:
        low, high = p.bounds
        out.append((float(values[p.key]) - low) / (high - low))
    return np.array(out)


def config_of(values: Mapping[str, float], base: TrialConfig = DEFAULT_CONFIG) -> TrialConfig:
    return base.with_overrides(dict(values), "--fit")


@dataclass(frozen=True)
class Estimate:
    """A point's trials in one scene: per metric the mean, its standard error, the count."""

    scene: str
    n: int
    mean: dict[str, float]
    se: dict[str, float]

    def terms(self) -> list[float]:
        """Per metric, ((mean - paper)^2 + se^2) / tolerance^2."""
        return [((self.mean[m] - paper(m, self.scene)) ** 2 + self.se[m] ** 2)
                / SCALE[m] ** 2 for m in METRICS]


def paper(metric: str, scene: str) -> float:
    return PAPER_REAL_WORLD[metric][PLANNER][scene]


def _value(r: TrialRecord, metric: str) -> float:
    if metric == "success":
        return 1.0 if r.success else 0.0
    v = r.value(metric)
    return float(v) if v is not None else math.nan


def estimate(scene: str, rows: Iterable[TrialRecord]) -> Estimate:
    """The mean and standard error (sample sd / sqrt n) of each metric over ``rows``."""
    rows = list(rows)
    mean, se = {}, {}
    for m in METRICS:
        x = np.array([_value(r, m) for r in rows])
        x = x[np.isfinite(x)]
        mean[m] = float(x.mean()) if x.size else math.nan
        se[m] = float(x.std(ddof=1) / math.sqrt(x.size)) if x.size > 1 else math.inf
    return Estimate(scene, len(rows), mean, se)


def objective(estimates: Iterable[Estimate]) -> float:
    """The root mean expected squared error over tolerance (lower is better; below 1 within
    tolerance on average)."""
    terms = [t for e in estimates for t in e.terms()]
    return math.sqrt(sum(terms) / len(terms)) if terms and all(
        math.isfinite(t) for t in terms) else math.inf


def within(e: Estimate, metric: str, tolerance: float) -> bool:
    return abs(e.mean[metric] - paper(metric, e.scene)) <= tolerance + 1e-12


SCENES = PAPER_SCENES


def clean(x: Any) -> Any:
    """``x`` as plain JSON values: numpy numbers as Python's, a non-finite number as None."""
    if isinstance(x, dict):
        return {str(k): clean(v) for k, v in x.items()}
    if isinstance(x, list | tuple):
        return [clean(v) for v in x]
    if isinstance(x, np.generic):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x

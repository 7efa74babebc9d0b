"""A surrogate of the fit's noisy objective, in the style of Bayesian optimisation, written with
numpy and scipy: per scene and metric, a weighted quadratic response surface of the trials'
means over the unit cube of the free parameters (weights: one over the squared standard error
of each point's mean, with a floor; a ridge penalty keeps it tame with few points), and a
Gaussian process on what the quadratic leaves (squared-exponential kernel, each point's noise
its squared standard error, length scale and amplitude by marginal likelihood over a grid):
universal kriging. The objective predicted from those surfaces is minimised with scipy's
differential evolution.

New points come from **bootstrap Thompson sampling**: each point of a batch minimises the
objective of surfaces refit on a resample of the measured points (with replacement), so a
batch spreads where the surrogate is unsure and gathers where it is sure; the first point of
a batch minimises the surfaces of all the points. The surfaces' mean is what the fit then
recommends: the point where the *predicted* objective is lowest, not the luckiest measured one
(a noisy minimum of measurements is biased low).
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from scipy.optimize import differential_evolution

from guide_sim.study.calibration_space import METRICS, SCALE, Estimate, paper

RIDGE = 0.01
"""Ridge penalty of the non-constant terms (in units of the weighted data, scale units)."""
CROSS = 1.5
"""Cross terms u_i u_j (i < j) enter once there are this many points per coefficient of the
full quadratic; with fewer, the surface is the quadratic without them (its own axes only)."""
FLOOR = 0.25
"""The weights' floor: a point's standard error counts as at least this many scales (a point
whose trials all agree is not infinitely sure)."""


def features(u: np.ndarray, cross: bool = True) -> np.ndarray:
    """(n, k) quadratic features of (n, d) points: 1, u_i, u_i u_j (i <= j; i == j only
    without ``cross``)."""
    u = np.atleast_2d(u)
    d = u.shape[1]
    cols = [np.ones(len(u))] + [u[:, i] for i in range(d)]
    pairs = itertools.combinations_with_replacement(range(d), 2) if cross else (
        (i, i) for i in range(d))
    cols += [u[:, i] * u[:, j] for i, j in pairs]
    return np.stack(cols, axis=1)


def full_size(d: int) -> int:
    """Coefficients of the full quadratic in d dimensions."""
    return 1 + d + d * (d + 1) // 2


LENGTHS = (0.15, 0.25, 0.4, 0.7, 1.2)
"""Length scales (unit cube) the Gaussian process chooses from."""
AMPLITUDES = (0.1, 0.3, 1.0, 3.0)
"""Its amplitudes, in units of the residuals' variance (at least FLOOR^2)."""


def _kernel(a: np.ndarray, b: np.ndarray, length: float) -> np.ndarray:
    d2 = ((a[:, None, :] - b[None, :, :]) ** 2).sum(axis=-1)
    return np.exp(-0.5 * d2 / length ** 2)


@dataclass(frozen=True)
class Residual:
    """The Gaussian process on the quadratic's residuals: its points, weights, length scale
    and amplitude."""

    points: np.ndarray
    alpha: np.ndarray
    length: float
    amplitude: float

    def __call__(self, u: np.ndarray) -> np.ndarray:
        return self.amplitude * _kernel(u, self.points, self.length) @ self.alpha


def fit_residual(u: np.ndarray, r: np.ndarray, noise: np.ndarray) -> Residual:
    """The process of largest marginal likelihood over LENGTHS x AMPLITUDES."""
    var = max(float(np.mean(r * r)), FLOOR ** 2)
    best: tuple[float, Residual] | None = None
    for length in LENGTHS:
        k = _kernel(u, u, length)
        for a in AMPLITUDES:
            amp = a * var
            try:
                c = np.linalg.cholesky(amp * k + np.diag(noise))
            except np.linalg.LinAlgError:
                continue
            alpha = np.linalg.solve(c.T, np.linalg.solve(c, r))
            nll = 0.5 * float(r @ alpha) + float(np.log(np.diag(c)).sum())
            if best is None or nll < best[0]:
                best = (nll, Residual(u, alpha, length, amp))
    if best is None:
        return Residual(u, np.zeros(len(u)), LENGTHS[0], 0.0)
    return best[1]


@dataclass(frozen=True)
class Surface:
    """One (scene, metric) response surface, fitted in units of the metric's scale about the
    paper's value (so the ridge penalty means the same for every metric)."""

    coef: np.ndarray
    offset: float
    scale: float
    cross: bool
    residual: Residual | None = None

    def __call__(self, u: np.ndarray) -> np.ndarray:
        u = np.atleast_2d(u)
        z = features(u, self.cross) @ self.coef
        if self.residual is not None:
            z = z + self.residual(u)
        return np.clip(self.offset + self.scale * z, 0.0, 1.0)


def fit_surface(u: np.ndarray, y: np.ndarray, se: np.ndarray, offset: float,
                scale: float) -> Surface:
    """Weighted ridge least squares of ``(y - offset) / scale`` (n,) on the features of
    ``u`` (n, d), weights one over the squared standard error in scales (at least FLOOR)."""
    cross = len(u) >= CROSS * full_size(u.shape[1])
    x = features(u, cross)
    z = (y - offset) / scale
    s = np.nan_to_num(np.asarray(se, float) / scale, nan=np.inf)
    w = 1.0 / np.maximum(np.minimum(s, 1e6), FLOOR) ** 2
    w = w / w.mean()
    penalty = RIDGE * np.eye(x.shape[1])
    penalty[0, 0] = 0.0
    a = x.T @ (w[:, None] * x) + penalty
    coef = np.linalg.solve(a, x.T @ (w * z))
    noise = np.maximum(np.minimum(s, 1e3), FLOOR) ** 2
    return Surface(coef, offset, scale, cross, fit_residual(u, z - x @ coef, noise))


class Surrogate:
    """Surfaces of every (scene, metric) from measured points.

    Args:
        points: (n, d) unit-cube points.
        estimates: per point, scene -> Estimate.
        scenes: The scenes the objective counts.
    """

    def __init__(self, points: np.ndarray, estimates: Sequence[Mapping[str, Estimate]],
                 scenes: Sequence[str]) -> None:
        self.scenes = tuple(scenes)
        self.surfaces: dict[tuple[str, str], Surface] = {}
        for s in self.scenes:
            for m in METRICS:
                y = np.array([e[s].mean[m] for e in estimates])
                se = np.array([e[s].se[m] for e in estimates])
                self.surfaces[(s, m)] = fit_surface(points, y, se, paper(m, s), SCALE[m])

    def predict(self, u: np.ndarray, scene: str, metric: str) -> float:
        return float(self.surfaces[(scene, metric)](np.asarray(u))[0])

    def objectives(self, u: np.ndarray, scenes: Sequence[str] | None = None) -> np.ndarray:
        """The predicted objective at (n, d) points (their means' squared errors over scale)
        over ``scenes`` (default: all)."""
        scenes = self.scenes if scenes is None else tuple(scenes)
        u = np.atleast_2d(u)
        total = np.zeros(len(u))
        for s in scenes:
            for m in METRICS:
                total += ((self.surfaces[(s, m)](u) - paper(m, s)) / SCALE[m]) ** 2
        return np.sqrt(total / (len(scenes) * len(METRICS)))

    def objective(self, u: np.ndarray, scenes: Sequence[str] | None = None) -> float:
        return float(self.objectives(u, scenes)[0])

    def minimum(self, dims: int, seed: int, scenes: Sequence[str] | None = None
                ) -> np.ndarray:
        """The unit-cube point of the lowest predicted objective (differential evolution,
        vectorised, polished; deterministic for a seed)."""
        result = differential_evolution(
            lambda u: self.objectives(np.asarray(u).T, scenes), [(0.0, 1.0)] * dims,
            seed=seed, tol=1e-8, maxiter=300, popsize=20, polish=True, vectorized=True,
            updating="deferred")
        return np.clip(result.x, 0.0, 1.0)


def propose(points: np.ndarray, estimates: Sequence[Mapping[str, Estimate]],
            scenes: Sequence[str], batch: int, seed: int) -> list[np.ndarray]:
    """``batch`` new points: the surrogate's minimum, then minima of bootstrap surrogates."""
    rng = np.random.default_rng(seed)
    dims = points.shape[1]
    out = [Surrogate(points, estimates, scenes).minimum(dims, seed)]
    while len(out) < batch:
        pick = rng.integers(0, len(points), len(points))
        boot = Surrogate(points[pick], [estimates[i] for i in pick], scenes)
        out.append(boot.minimum(dims, seed + len(out)))
    return out

"""``guide-sim calibrate --fit DIR``: the follower population fitted to the paper's real-world
APF row, end to end (docs/visitors.md, "Calibration on the paper's real-world APF row").

1. **Design**: ``design`` points of a scrambled Sobol sequence over the unit cube of the free
   parameters (guide_sim.study.calibration_space), each run on ``seeds`` paired seeds in every
   scene (seed i the same person at every point: common random numbers).
2. **Rounds**: ``rounds`` times, a surrogate of the measurements (guide_sim.study.
   calibration_surrogate) proposes ``batch`` points (its minimum and bootstrap minima), which
   are run the same way.
3. **Recommendation**: the minimum of the last surrogate, run on ``check_seeds`` fresh seeds
   (never used by the fit) in every scene: the fit's row.
4. **Leave one scene out**: for each scene, the minimum of the surrogate of the other two
   scenes only, run on the fresh seeds in the scene left out: the error of a prediction
   where the fit did not look (the points were chosen with all three scenes' surfaces, whose
   held-out scene's measurements never enter that fold's minimum).

Written into DIR: the trials (a study directory), ``history.jsonl`` (each measured point: its
values, per-scene means and standard errors, its measured and predicted objective),
``fit.json`` (the recommendation, its row, the folds) and ``fit.png`` (fit against target per
scene). ``--save FILE`` writes the fitted values with their provenance and fingerprint
(guide_sim.study.calibration_record).
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.stats import qmc

from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import atomic_write_bytes
from guide_sim.study.calibration_inputs import MIN_TRIALS
from guide_sim.study.calibration_space import (
    FREE,
    METRICS,
    SCENES,
    Estimate,
    clean,
    estimate,
    objective,
    paper,
    unit_of,
    values_of,
)
from guide_sim.study.calibration_surrogate import Surrogate, propose
from guide_sim.study.calibration_trials import TrialBank

HISTORY_FILE, FIT_FILE, FIGURE_FILE = "history.jsonl", "fit.json", "fit.png"
MAX_SEEDS = 200
MAX_POINTS = 200


@dataclass(frozen=True)
class FitPlan:
    """How much the fit runs (the ``calibrate --fit`` options).

    Attributes:
        seeds: Paired seeds per point and scene (0 .. seeds - 1).
        design: Sobol points of the design.
        rounds: Rounds of surrogate proposals ...
        batch: ... of this many points each.
        check_seeds: Fresh seeds (seeds .. seeds + check_seeds - 1) on which the
            recommendation and the folds' predictions are measured.
        workers: Worker processes.
        seed: Seeds the Sobol scrambling and the surrogate's searches.
        scenes: The paper's scenes fitted.
    """

    seeds: int = 12
    design: int = 16
    rounds: int = 3
    batch: int = 4
    check_seeds: int = 20
    workers: int = 2
    seed: int = 0
    scenes: tuple[str, ...] = SCENES

    def check(self) -> None:
        """Refuse a plan that cannot fit (one line)."""
        if not MIN_TRIALS <= self.seeds <= MAX_SEEDS:
            raise GuideSimError(f"--seeds: {self.seeds} seeds per point and scene are too few "
                                f"to fit (at least {MIN_TRIALS}: below, the standard error of "
                                "a success rate near 0.92 exceeds 0.08)" if self.seeds
                                < MIN_TRIALS else f"--seeds: at most {MAX_SEEDS}")
        if not MIN_TRIALS <= self.check_seeds <= MAX_SEEDS:
            raise GuideSimError(f"--check-seeds: expected a count in [{MIN_TRIALS}, "
                                f"{MAX_SEEDS}], got {self.check_seeds}")
        need = len(FREE) + 1
        if not need <= self.design <= MAX_POINTS:
            raise GuideSimError(f"--design: expected a count in [{need}, {MAX_POINTS}] (at "
                                f"least one more point than the {len(FREE)} free parameters), "
                                f"got {self.design}")
        for flag, v in (("--rounds", self.rounds), ("--batch", self.batch)):
            if not (0 if flag == "--rounds" else 1) <= v <= 50:
                raise GuideSimError(f"{flag}: expected a count in [0, 50], got {v}")
        if not 1 <= self.workers <= 64:
            raise GuideSimError(f"--workers: expected a count in [1, 64], got {self.workers}")


@dataclass(frozen=True)
class Measured:
    """A point and its estimates per scene."""

    values: dict[str, float]
    estimates: dict[str, Estimate]
    stage: str

    @property
    def unit(self) -> np.ndarray:
        return unit_of(self.values)


def _row(estimates: dict[str, Estimate]) -> dict[str, Any]:
    return {s: {"n": e.n, "mean": e.mean, "se": e.se,
                "paper": {m: paper(m, s) for m in METRICS}} for s, e in estimates.items()}


class Fit:
    """One fit in ``out`` (see the module's docstring)."""

    def __init__(self, out: str | Path, plan: FitPlan, *, progress: bool = False,
                 log: Callable[[str], None] = lambda _: None) -> None:
        plan.check()
        self.out, self.plan, self.log = Path(out), plan, log
        if self.out.exists() and not self.out.is_dir():
            raise GuideSimError(f"{self.out}: exists and is not a directory")
        self.bank = TrialBank(self.out, plan.scenes, plan.workers, progress)
        self.fit_seeds = range(plan.seeds)
        self.check_seeds = range(plan.seeds, plan.seeds + plan.check_seeds)
        self.measured: list[Measured] = []

    def _measure(self, units: Sequence[np.ndarray], stage: str) -> list[Measured]:
        points = [values_of(u) for u in units]
        self.bank.run(points, self.plan.scenes, self.fit_seeds)
        out = []
        for v in points:
            est = {s: estimate(s, self.bank.rows(v, s, self.fit_seeds)) for s in self.plan.scenes}
            out.append(Measured(v, est, stage))
        self.measured += out
        return out

    def surrogate(self, scenes: Sequence[str] | None = None) -> Surrogate:
        return Surrogate(np.array([m.unit for m in self.measured]),
                         [m.estimates for m in self.measured],
                         self.plan.scenes if scenes is None else scenes)

    def run(self) -> dict[str, Any]:
        """Run the fit; write history, fit.json and the figure; return fit.json's content."""
        p, started = self.plan, time.monotonic()
        sobol = qmc.Sobol(len(FREE), scramble=True, seed=p.seed)
        design = sobol.random(2 ** math.ceil(math.log2(p.design)))[:p.design]
        self.log(f"design: {p.design} points x {len(p.scenes)} scenes x {p.seeds} seeds")
        self._measure(list(design), "design")
        for k in range(p.rounds):
            units = np.array([m.unit for m in self.measured])
            batch = propose(units, [m.estimates for m in self.measured], p.scenes, p.batch,
                            p.seed + 1000 * (k + 1))
            self._measure(batch, f"round {k + 1}")
            best = min(self.measured, key=lambda m: objective(m.estimates.values()))
            self.log(f"round {k + 1}: best measured objective "
                     f"{objective(best.estimates.values()):.3f}")
        final = self.surrogate()
        u_best = final.minimum(len(FREE), p.seed)
        best = values_of(u_best)
        self.bank.run([best], p.scenes, self.check_seeds)
        row = {s: estimate(s, self.bank.rows(best, s, self.check_seeds)) for s in p.scenes}
        folds = self._folds(final)
        result = {
            "values": best, "free": {f.key: {"bounds": f.bounds, "source": f.source}
                                     for f in FREE},
            "plan": asdict(p), "objective": objective(row.values()),
            "predicted_objective": final.objective(unit_of(best)),
            "row": _row(row), "folds": folds, "points": len(self.measured),
            "trials_run": self.bank.trials_run, "wall_time_s": time.monotonic() - started,
        }
        self._write(result, final)
        return result

    def _folds(self, final: Surrogate) -> list[dict[str, Any]]:
        """Leave one scene out: fit on the others, predict the one left out."""
        p = self.plan
        if len(p.scenes) < 2:
            return []
        folds, chosen = [], []
        for held in p.scenes:
            train = [s for s in p.scenes if s != held]
            u = self.surrogate(train).minimum(len(FREE), p.seed, train)
            chosen.append((held, values_of(u)))
        for held, v in chosen:
            self.bank.run([v], [held], self.check_seeds)
        for held, v in chosen:
            e = estimate(held, self.bank.rows(v, held, self.check_seeds))
            folds.append({"held_out": held, "values": v, "row": _row({held: e})[held],
                          "error": {m: e.mean[m] - paper(m, held) for m in METRICS},
                          "objective": objective([e])})
        return folds

    def _write(self, result: dict[str, Any], final: Surrogate) -> None:
        lines = []
        for i, m in enumerate(self.measured):
            lines.append(json.dumps(clean({
                "point": i, "stage": m.stage, "values": m.values,
                "objective": objective(m.estimates.values()),
                "predicted_objective": final.objective(m.unit), "row": _row(m.estimates)}),
                sort_keys=True, allow_nan=False))
        atomic_write_bytes(self.out / HISTORY_FILE, ("\n".join(lines) + "\n").encode())
        atomic_write_bytes(self.out / FIT_FILE, (json.dumps(
            clean(result), indent=2, sort_keys=True, allow_nan=False) + "\n").encode())
        from guide_sim.study.calibration_figure import fit_figure

        fit_figure(self.out / FIGURE_FILE, result, self.history())

    def history(self) -> list[dict[str, Any]]:
        return [{"stage": m.stage, "objective": objective(m.estimates.values())}
                for m in self.measured]

    def close(self) -> None:
        self.bank.close()

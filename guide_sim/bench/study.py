"""Benchmark group ``study``: wall time of the paper's full study on this machine, and its
throughput: trials per minute per worker (the whole ``run_experiment``: workers started,
trials run longest first, report written)."""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from guide_sim.study.runner import ExperimentConfig, run_experiment
from guide_sim.study.store import TRIALS_FILE, read_trials

WORKERS = 2


def study_wall_time() -> dict[str, float | int | list[float]]:
    """Wall time of the full study (3 scenes x 50 trials x (mcts, apf), :data:`WORKERS`
    workers, physics): ``study_wall_s``, ``trials``, ``workers``,
    ``trials_per_min_per_worker`` and ``load_average`` (the machine's 1-minute load before
    and after: the figure is only comparable on an idle machine)."""
    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="guide-sim-study-") as d:
        config = ExperimentConfig(workers=WORKERS, out=str(Path(d) / "study"), progress=False)
        t0 = time.perf_counter()
        out = run_experiment(config)
        wall = time.perf_counter() - t0
        n = len(read_trials(out / TRIALS_FILE))
    return {"study_wall_s": wall, "trials": n, "workers": WORKERS,
            "trials_per_min_per_worker": n / (wall / 60.0) / WORKERS,
            "load_average": [load_before, os.getloadavg()[0]]}

"""The fitted values' one file (``guide_sim/data/follower_fit.json``; guide_sim.visitors.fitted
reads the defaults from it): the values, their provenance (the data, the command, the code
version) and the fit's row, and a **fingerprint** of the behaviour they were fit on: the
summaries of a few same-seed APF trials of the follower at the fitted values.

A change of the code that moves those trials makes the fit stale: :func:`stale` re-runs them
and names every field that differs (the test suite does, marker ``physics``, and fails naming
the command that fits again). Wall-clock fields, hashes, digests, the version and the recorded
configuration are not compared, so a refactor that moves nothing keeps the fingerprint; a
summary field added later is not compared either (only the fields the fingerprint holds).
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

from guide_sim.common.files import atomic_write_bytes
from guide_sim.common.package_data import SCENES_DIR
from guide_sim.common.provenance import bytes_sha256, package_version, source_hash
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.study.calibration_inputs import PLANNER
from guide_sim.study.calibration_space import clean, config_of
from guide_sim.study.calibration_trials import VISITOR
from guide_sim.study.worker import TrialTask, run_task
from guide_sim.summary.results import WALL_CLOCK_FIELDS

FINGERPRINT_SCENES = ("scene1", "scene2", "scene3")
FINGERPRINT_SEEDS = (0, 1)
"""The fingerprint's trials: these seeds in these halls (six trials, a few seconds each)."""
NOT_COMPARED = frozenset(WALL_CLOCK_FIELDS) | {
    "code_version", "source_hash", "scene_hash", "config_digest", "config"}
"""Summary fields a fingerprint leaves out: clocks, hashes, digests, the version and the
configuration (whose keys other changes add to)."""
PACKAGE_FILE = "guide_sim/data/follower_fit.json"
REFIT = ("guide-sim calibrate --fit runs/fit --workers 2 --save "
         "guide_sim/data/follower_fit.json (docs/visitors.md)")
"""The command that fits again (named by a stale fingerprint)."""


def fingerprint_trials(config: TrialConfig = DEFAULT_CONFIG) -> list[dict[str, Any]]:
    """The fingerprint's trials at ``config``, run in this process: their summaries without
    the fields not compared."""
    out = []
    for scene in FINGERPRINT_SCENES:
        data = (SCENES_DIR / f"{scene}.toml").read_bytes()
        for seed in FINGERPRINT_SEEDS:
            task = TrialTask(scene, data, str(SCENES_DIR / f"{scene}.toml"), bytes_sha256(data),
                             PLANNER, seed, VISITOR, False, config, config.digest(), "")
            summary = json.loads(run_task(task)[0])
            out.append({k: v for k, v in summary.items() if k not in NOT_COMPARED})
    return out


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def differences(recorded: Sequence[Mapping[str, Any]], now: Sequence[Mapping[str, Any]]
                ) -> list[str]:
    """``scene seed 0: field (recorded -> now)`` for every compared field that moved."""
    out = []
    for old, new in zip(recorded, now, strict=True):
        where = f"{old.get('scene')} seed {old.get('seed')}"
        for k in sorted(old):
            if k in NOT_COMPARED:
                continue
            if k not in new:
                out.append(f"{where}: {k} (no longer in the summary)")
            elif not _same(old[k], new[k]):
                out.append(f"{where}: {k} ({_short(old[k])} -> {_short(new[k])})")
    return out


def _short(v: Any) -> str:
    text = json.dumps(v, sort_keys=True)
    return text if len(text) <= 40 else text[:37] + "..."


def stale(record: Mapping[str, Any], config: TrialConfig = DEFAULT_CONFIG) -> list[str]:
    """What moved since the fit: the fingerprint's differences at ``config`` (the defaults,
    which read the fitted values), and any fitted value the configuration no longer has."""
    out = []
    flat = config.to_dict()
    for key, v in record["values"].items():
        node: Any = flat
        for part in key.split("."):
            node = node[part]
        if node != v:
            out.append(f"{key} is {node!r}, fitted {v!r}")
    return out + differences(record["fingerprint"]["trials"], fingerprint_trials(config))


def write_record(path: str | Path, values: Mapping[str, float], *, data: str, command: str,
                 result: Mapping[str, Any]) -> dict[str, Any]:
    """Write the fitted values' file at ``path`` (whole or not at all): the values, their
    provenance, the fit's row and folds, and the fingerprint at those values."""
    record = {
        "about": "The follower population's fitted values (guide_sim/visitors/fitted.py "
                 "reads the defaults from here; docs/visitors.md). Written by guide-sim "
                 "calibrate --fit --save; do not edit by hand.",
        "values": dict(sorted(values.items())),
        "provenance": {"data": data, "command": command, "code_version": package_version(),
                       "source_hash": source_hash(), "trials_run": result.get("trials_run"),
                       "points": result.get("points")},
        "fit": {"objective": result.get("objective"), "row": result.get("row"),
                "folds": result.get("folds"), "plan": result.get("plan")},
        "fingerprint": {
            "trials": fingerprint_trials(config_of(values)),
            "about": f"{PLANNER} trials of the {VISITOR} visitor, physics, seeds "
                     f"{list(FINGERPRINT_SEEDS)} in {', '.join(FINGERPRINT_SCENES)}, at "
                     f"the fitted values; fields not compared: {', '.join(sorted(NOT_COMPARED))}",
            "refit": REFIT},
    }
    text = json.dumps(clean(record), indent=1, sort_keys=False, allow_nan=False) + "\n"
    atomic_write_bytes(Path(path), text.encode())
    return record

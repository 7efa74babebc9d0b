"""The follower population's fitted values: ``guide_sim/data/follower_fit.json``, the one file
``guide-sim calibrate --fit --save`` writes (guide_sim.study.calibration_record), with the
provenance and the fingerprint of the behaviour they were fit on (docs/visitors.md).

The defaults of the fitted keys (``visitor.follower.*``, ``visitor.exhibits.attention``) are
read from it here, so they are kept once: the file, not a copy in the code.
"""

from __future__ import annotations

import json
from functools import cache
from importlib.resources import files
from typing import Any

FIT_FILE = "follower_fit.json"
"""Its name inside guide_sim/data."""


@cache
def fitted_record() -> dict[str, Any]:
    """The whole file (values, provenance, objective, fingerprint)."""
    text = files("guide_sim").joinpath("data", FIT_FILE).read_text(encoding="utf-8")
    return json.loads(text)


def fitted(key: str) -> float:
    """The fitted value of configuration key ``key`` (KeyError for a key the fit did not
    set: a bug)."""
    return float(fitted_record()["values"][key])

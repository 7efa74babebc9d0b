"""The visitor's body goes where the visitor model sends it (tracking with feed-forward)."""

from __future__ import annotations

import numpy as np
import pytest

from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.scene import SCENES_DIR, load_scene
from guide_sim.sim.plants.visitor_tracking import VisitorTracker
from guide_sim.trial.loop import make_plant, run_trial


def test_reference_walks_each_segment_from_the_body_in_its_duration():
    tr = VisitorTracker(np.array([0.0, 0.0]))
    tr.command(0.0, np.array([0.0, 0.0]), np.array([1.2, 0.0]), 1.0)
    ref, v = tr.reference(0.5)
    assert ref == pytest.approx([0.6, 0.0]) and v == pytest.approx([1.2, 0.0])
    assert tr.reference(1.0)[0] == pytest.approx([1.2, 0.0])
    # The body lags by 10 cm: recorded, and made up over the next segment.
    tr.command(1.0, np.array([1.1, 0.0]), np.array([1.1, 0.6]), 1.0)
    assert tr.errors == [pytest.approx(0.1)]
    assert tr.reference(1.5)[0] == pytest.approx([1.1, 0.3])
    # Feed-forward plus feedback: on the reference, the command is the segment's velocity.
    assert tr.velocity_xy(1.0 - tr.lookahead, 1.1, 0.0) == pytest.approx((0, 0.6))


@pytest.fixture(scope="module")
def short_scene3(tmp_path_factory):
    text = (SCENES_DIR / "scene3.toml").read_text()
    text = text.replace("time_limit = 90.0", "time_limit = 12.0")
    path = tmp_path_factory.mktemp("scenes") / "scene3.toml"
    path.write_text(text)
    return load_scene(path)


@pytest.mark.physics
def test_the_physical_visitor_reaches_its_commanded_cells(short_scene3):
    """At the end of each step the body is within 5 cm of the cell the model chose, but for
    the steps after sharp reversals (measured: 417 steps of 18 physics trials, mean 2.1 cm,
    p99 5.4 cm, 5 steps over 5 cm, at most 20 cm)."""
    errors = []
    for planner in ("mcts", "apf"):
        plant = make_plant(short_scene3, DEFAULT_CONFIG, kinematic=False)
        run_trial(short_scene3, planner, 2, plant=plant)
        errors.append(plant.visitor_tracking_errors())
    e = np.concatenate(errors)
    assert len(e) >= 16
    assert e.mean() < 0.035 and np.percentile(e, 90) < 0.05, np.round(e, 3)

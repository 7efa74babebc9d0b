"""The dyad check against the ETH dyads (guide_sim.analysis.dyad): a simulated pair walks near
the data's spacing in an open hall, and bad input is refused in one line."""

from __future__ import annotations

from pathlib import Path

import pytest

from guide_sim.analysis.dyad import dyad_walks, main, medians
from guide_sim.scene import load_scene

OPEN_HALL = Path(__file__).parent / "data" / "open_hall.toml"


def test_a_kinematic_dyad_in_an_open_hall_walks_near_the_data_spacing():
    walks = dyad_walks(load_scene(str(OPEN_HALL)), range(2), kinematic=True)
    assert [w.seed for w in walks] == [0, 1]
    spacing, angle, speed = medians(walks)
    assert 0.6 <= spacing <= 1.0  # issue 35's band about the ETH dyads' 0.81 m
    assert 30.0 <= angle <= 100.0  # beside each other, not in file (0 deg)
    assert 0.5 < speed <= 1.2  # moving (the data's 0.5 m/s cut) at most the visitor's top speed


def test_the_dyad_check_refuses_a_missing_scene_and_no_seeds(capsys, tmp_path):
    assert main([str(tmp_path / "none.toml"), "--seeds", "1"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "none.toml" in err[0]
    with pytest.raises(SystemExit) as stop:
        main([str(OPEN_HALL), "--seeds", "0"])
    assert stop.value.code == 2
    assert "--seeds" in capsys.readouterr().err

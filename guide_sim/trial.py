"""The `run` command's work: one trial, optionally recorded, with its summary written."""

from __future__ import annotations

import os
from pathlib import Path

from guide_sim.errors import GuideSimError
from guide_sim.human import visitor_profile
from guide_sim.loop import make_guide, run_trial
from guide_sim.results import TrialResult
from guide_sim.scene import Scene


def _check_output(path: str, flag: str) -> None:
    parent = Path(path).resolve().parent
    if not parent.is_dir():
        raise GuideSimError(f"{path}: {flag}: directory {parent} does not exist")
    if not os.access(parent, os.W_OK) or Path(path).is_dir():
        raise GuideSimError(f"{path}: {flag}: cannot write here")


def run_trial_command(
    scene: Scene, planner: str, seed: int, *, visitor: str = "model", kinematic: bool = False,
    record: str | None = None, summary_path: str | None = None,
) -> TrialResult:
    """Validate everything first, then run; outputs appear whole or not at all."""
    make_guide(planner, scene)  # validates the planner name
    visitor_profile(visitor)
    if summary_path:
        _check_output(summary_path, "--summary")
    if record and kinematic:
        raise GuideSimError(f"{record}: --record: recordings need physics (drop --kinematic)")
    if kinematic:
        result = run_trial(scene, planner, seed, visitor=visitor, kinematic=True)
    else:
        from guide_sim.physics import MujocoPlant

        plant = MujocoPlant(scene)
        if record:
            from guide_sim.recording import Recorder
            from guide_sim.trial_log import recording_hooks

            with Recorder(record, plant.model, scene) as recorder:
                result = run_trial(scene, planner, seed, visitor=visitor, plant=plant,
                                   hooks=recording_hooks(recorder, plant))
        else:
            result = run_trial(scene, planner, seed, visitor=visitor, plant=plant)
    if summary_path:
        tmp = Path(summary_path).with_name(f".{Path(summary_path).name}.tmp")
        tmp.write_text(result.summary.to_json() + "\n")
        os.replace(tmp, summary_path)
    return result

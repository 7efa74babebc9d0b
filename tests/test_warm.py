"""No trial compiles a kernel inside its loop: what its control periods call is compiled when
the closed loop is built (guide_sim.trial.warm), so no trial's ``wall_time`` carries it."""

from __future__ import annotations

import json
import subprocess
import sys

import pytest

# A fresh interpreter: its dispatchers know no signature but what this process compiles.
PROBE = r"""
import importlib, json, pkgutil, sys
from numba.core.registry import CPUDispatcher
import guide_sim, planner
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.scene import load_scene
from guide_sim.trial.guides import make_guide
from guide_sim.trial.loop import ClosedLoop

modules = [importlib.import_module(m.name) for pkg in (guide_sim, planner)
           for m in pkgutil.walk_packages(pkg.__path__, pkg.__name__ + ".")
           if not m.name.endswith("__main__") and ".plugins." not in m.name
           and ".gym" not in m.name and ".env" not in m.name]
kernels = {f"{m.__name__}.{k}": v for m in modules for k, v in vars(m).items()
           if isinstance(v, CPUDispatcher) and v.__module__ == m.__name__}
new = {}
for planner_name, scene, visitor, size in json.loads(sys.argv[1]):
    config = DEFAULT_CONFIG.with_overrides({"group.size": size})
    scene = load_scene(scene)
    guide = make_guide(planner_name, scene, config)
    loop = ClosedLoop(scene, 0, config=config, visitor=visitor)
    before = {k: len(v.signatures) for k, v in kernels.items()}
    while not loop.done:
        loop.step(guide.command(loop.observe()))
    for k, v in kernels.items():
        if len(v.signatures) > before[k]:
            new.setdefault(k, []).append([str(s) for s in v.signatures[before[k]:]])
print(json.dumps(new))
"""


@pytest.mark.physics
@pytest.mark.processes
def test_no_trial_compiles_a_kernel_inside_its_loop():
    trials = [("mcts-adaptive", "scene1", "model", 3), ("apf", "scene2", "sfm", 5),
              ("mcts-beckoning", "scene3", "sfm", 1)]
    out = subprocess.run([sys.executable, "-c", PROBE, json.dumps(trials)], check=True,
                         capture_output=True, text=True, timeout=600)
    assert json.loads(out.stdout.strip().splitlines()[-1]) == {}


"""A simulated dyad's walk against the ETH dyads' (docs/groups.md, "Checked against real people").

Pellegrini, Ess, Schindler & Van Gool ("You'll never walk alone", ICCV 2009; seq_eth) sample
pedestrians every 0.4 s; their dyads walk a median 0.81 m apart at about 80 deg to their
heading. :func:`dyad_walks` guides a group of two (``group.size`` 2, apf, the chosen visitor)
through a hall, samples the pair as the data does until the first of them arrives and
measures each trial with :func:`guide_sim.summary.group_metrics.pair_geometry`.

    python -m guide_sim.analysis.dyad tests/data/open_hall.toml --seeds 10 [--kinematic]
"""

from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass

import numpy as np

from guide_sim.common.errors import GuideSimError
from guide_sim.config.trial_config import DEFAULT_CONFIG, TrialConfig
from guide_sim.scene import Scene, load_scene
from guide_sim.summary.group_metrics import pair_geometry
from guide_sim.trial.guides import make_guide
from guide_sim.trial.loop import ClosedLoop

SAMPLE_PERIOD = 0.4
"""The ETH data's sampling period [s] (Pellegrini et al. 2009)."""
GUIDE = "apf"
"""The guide that leads the pair (it does not plan for the group: the pair's own walk shows)."""


@dataclass(frozen=True)
class DyadWalk:
    """One trial's medians: spacing [m], angle between the line joining the pair and their
    heading [deg] (90: abreast) and the pair's speed [m/s]."""

    seed: int
    spacing: float
    angle: float
    speed: float


def dyad_walks(scene: Scene, seeds: range, *, kinematic: bool = False,
               config: TrialConfig = DEFAULT_CONFIG) -> list[DyadWalk]:
    """Each seed's dyad in ``scene`` (a trial whose pair never moved faster than the data's
    0.5 m/s is left out)."""
    config = config.with_overrides({"group.size": 2})
    dt = config.execution.control_dt
    every = max(1, round(SAMPLE_PERIOD / dt))
    walks = []
    for seed in seeds:
        guide = make_guide(GUIDE, scene, config)
        loop = ClosedLoop(scene, seed, config=config, kinematic=kinematic)
        group = loop.group
        assert group is not None  # group.size 2
        while not loop.done and all(a is None for a in group.arrival):
            loop.step(guide.command(loop.observe()))
        geometry = pair_geometry(group.trajectory()[::every], every * dt)
        if geometry is not None:
            walks.append(DyadWalk(seed, *geometry))
    return walks


def medians(walks: list[DyadWalk]) -> tuple[float, float, float]:
    """The median over the trials of each trial's spacing, angle and speed."""
    rows = np.array([(w.spacing, w.angle, w.speed) for w in walks])
    spacing, angle, speed = np.median(rows, axis=0).tolist()
    return spacing, angle, speed


def main(argv: list[str] | None = None) -> int:
    """Print every trial's and the median dyad of ``--seeds`` trials in SCENE; 2 on bad
    input (one line naming it)."""
    parser = argparse.ArgumentParser(prog="python -m guide_sim.analysis.dyad",
                                     description=__doc__.splitlines()[0])
    parser.add_argument("scene", help="scene name or TOML file (an open hall: "
                                      "tests/data/open_hall.toml)")
    parser.add_argument("--seeds", type=int, default=10, help="trials, seeds 0..N-1")
    parser.add_argument("--kinematic", action="store_true", help="the kinematic world")
    args = parser.parse_args(argv)
    if args.seeds < 1:
        parser.error(f"--seeds: {args.seeds} is not a positive number of trials")
    try:
        scene = load_scene(args.scene)
    except GuideSimError as e:
        print(f"{parser.prog}: error: {' '.join(str(e).split())}", file=sys.stderr)
        return 2
    walks = dyad_walks(scene, range(args.seeds), kinematic=args.kinematic)
    for w in walks:
        print(f"seed {w.seed}: spacing {w.spacing:.2f} m, angle {w.angle:.1f} deg, "
              f"speed {w.speed:.2f} m/s")
    spacing, angle, speed = medians(walks)
    print(f"median of {len(walks)} trials: spacing {spacing:.2f} m, angle {angle:.1f} deg, "
          f"speed {speed:.2f} m/s (ETH dyads: 0.81 m, 80 deg, 1.45 m/s)")
    return 0


if __name__ == "__main__":
    sys.exit(main())

"""`guide-sim show SCENE -o F.png`: a top-down map of a scene, for its author (no trial run)."""

from __future__ import annotations

import argparse
import re
import sys
import warnings
from pathlib import Path

from guide_sim.common.errors import GuideSimError
from guide_sim.common.files import check_outputs
from guide_sim.config.trial_config import DEFAULT_CONFIG
from guide_sim.scene import load_scene, resolve_scene_path
from guide_sim.visitors.bystanders import check_bystanders


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("show", help="a top-down map of a scene: hall, boards, avoid areas, "
                                    "starts, the visitor's and the guide's paths")
    p.add_argument("scene", help="a built-in scene name (scene1) or a path to a TOML file")
    p.add_argument("-o", "--output", required=True, metavar="F.png")
    p.add_argument("--clearance", action="store_true",
                   help="shade the planner's clearance grid (distance to obstacles)")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                   help="a configuration key (repeatable), e.g. bystanders.count=8 to draw "
                        "where that many bystanders start")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    check_outputs({"--output": args.output},
                  inputs={"SCENE": str(resolve_scene_path(args.scene))})
    if Path(args.output).suffix.lower() != ".png":
        raise GuideSimError(f"{args.output}: --output: expected a .png file name")
    config = DEFAULT_CONFIG.with_overrides(args.set)
    scene = load_scene(args.scene, config.halls)
    check_bystanders(scene, config.bystanders)
    from guide_sim.plots.scene_map import plot_scene_map

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plot_scene_map(args.output, scene, clearance=args.clearance, config=config)
    missing = sorted({m.group(1) for w in caught
                      if (m := _MISSING_GLYPH.search(str(w.message)))})
    others = [w for w in caught if not _MISSING_GLYPH.search(str(w.message))]
    for w in others:  # not ours to hide
        warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    print(args.output)
    if missing:
        chars = ", ".join(chr(int(c)) for c in missing[:8]) + (" ..." if len(missing) > 8 else "")
        print(f"guide-sim: warning: {args.output}: the figure's font has no glyph for {chars} "
              f"(names in {scene.path}): drawn as boxes", file=sys.stderr)
    return 0


_MISSING_GLYPH = re.compile(r"^Glyph (\d+) .*missing from font")
"""matplotlib's warning for a character its font cannot draw."""


if __name__ == "__main__":  # python -m guide_sim.cli.show ARGS is guide-sim show ARGS
    from guide_sim.cli import run_as_script

    run_as_script("show")

"""`guide-sim export-mjcf SCENE -o FILE.xml`: a self-contained MJCF of the scene."""

from __future__ import annotations

import argparse

from guide_sim.cli.inputs import command_inputs
from guide_sim.common.files import check_outputs
from guide_sim.scene import load_scene
from guide_sim.sim.world import export_mjcf


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("export-mjcf", help="a self-contained MJCF of the scene")
    p.add_argument("scene")
    p.add_argument("-o", "--output", required=True, metavar="FILE.xml")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    check_outputs({"-o": args.output}, inputs=command_inputs(args.scene))
    print(export_mjcf(load_scene(args.scene), args.output))
    return 0


if __name__ == "__main__":  # python -m guide_sim.cli.export_mjcf ARGS is guide-sim export-mjcf ARGS
    from guide_sim.cli import run_as_script

    run_as_script("export-mjcf")

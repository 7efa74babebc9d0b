"""`guide-sim bench`: performance figures measured on this machine."""

from __future__ import annotations

import argparse
import json

GROUP_NAMES = ("prediction", "planner", "world", "loop", "crowd", "growth", "workers", "study")
"""guide_sim.bench.GROUPS's names, for the help without importing the bench (the command line
loads only the subcommand it runs)."""


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("bench", help="performance figures (BENCHMARKS.md)")
    p.add_argument("--only", default=None,
                   help=f"one group: {', '.join(GROUP_NAMES)}")
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    from guide_sim.bench import run

    figures = run(args.only)
    if args.json:
        print(json.dumps(figures))
    else:
        for group, values in figures.items():
            print(f"[{group}]")
            for k, v in values.items():
                print(f"  {k}: {v}")
    return 0


if __name__ == "__main__":  # python -m guide_sim.cli.bench ARGS is guide-sim bench ARGS
    from guide_sim.cli import run_as_script

    run_as_script("bench")

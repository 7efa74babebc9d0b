"""`guide-sim compare BEFORE AFTER`: what a change moved, trial by trial on the same seeds."""

from __future__ import annotations

import argparse
import json

from guide_sim.study.compare import as_json, compare_studies, format_markdown


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("compare", help="pair two studies' trials by seed and show what moved "
                                       "(after - before, with intervals)")
    p.add_argument("before", metavar="BEFORE", help="a study directory (its trials.jsonl)")
    p.add_argument("after", metavar="AFTER", help="a study directory of the same trials")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    groups = compare_studies(args.before, args.after)
    print(json.dumps(as_json(groups), indent=1) if args.json else format_markdown(groups),
          end="" if not args.json else "\n")
    return 0


if __name__ == "__main__":  # python -m guide_sim.cli.compare ARGS is guide-sim compare ARGS
    from guide_sim.cli import run_as_script

    run_as_script("compare")

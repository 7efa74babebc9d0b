"""`guide-sim report DIR`: regenerate tables and figures from DIR/trials.jsonl."""

from __future__ import annotations

import argparse
import sys

from guide_sim.study.report import report_study
from guide_sim.study.signals import InterruptOnStop
from guide_sim.study.store import not_drawn_warning


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("report", help="regenerate tables and figures from DIR/trials.jsonl")
    p.add_argument("dir")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    with InterruptOnStop():
        report = report_study(args.dir)
    for path in report.files:
        print(path)
    if report.skipped:
        first = "; ".join(str(p) for p in report.skipped[:3])
        more = f"; and {len(report.skipped) - 3} more" if len(report.skipped) > 3 else ""
        print(f"guide-sim: warning: {args.dir}: skipped {len(report.skipped)} invalid lines of "
              f"trials.jsonl ({first}{more}; all listed in tables.md)", file=sys.stderr)
    warning = not_drawn_warning(args.dir, report.not_drawn)
    if warning:
        print(warning, file=sys.stderr)
    if report.invalid:
        print(f"guide-sim: note: {report.invalid} trials are marked invalid and left out of "
              "the tables (listed in tables.md)", file=sys.stderr)
    return 0


if __name__ == "__main__":  # python -m guide_sim.cli.report ARGS is guide-sim report ARGS
    from guide_sim.cli import run_as_script

    run_as_script("report")

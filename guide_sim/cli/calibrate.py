"""`guide-sim calibrate DIR`: rank the cells of a calibration study of the independent visitor
against the paper's real-world APF rows (guide_sim.study.calibration; docs/visitors.md)."""

from __future__ import annotations

import argparse
import json
import sys

from guide_sim.common.errors import GuideSimError
from guide_sim.study.calibration import calibrate_study, fits_json, fits_markdown
from guide_sim.study.calibration_inputs import MIN_TRIALS


def add_parser(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("calibrate", help="score a sweep of the independent visitor's "
                       "parameters (APF physics trials) against the paper's real-world APF row")
    p.add_argument("dir", help="a study directory written by guide-sim experiment")
    p.add_argument("--top", type=int, default=None, metavar="N",
                   help="print only the N best configurations")
    p.add_argument("--json", action="store_true", help="print the ranking as JSON")
    p.add_argument("--min-trials", type=int, default=MIN_TRIALS, metavar="N",
                   help="refuse a cell with fewer valid trials in a hall (default %(default)s)")
    p.add_argument("--skip-damaged", action="store_true",
                   help="score what is left of a study with damaged lines (named on stderr)")
    p.add_argument("--allow-other-code", action="store_true",
                   help="score trials another version of guide-sim ran")
    p.set_defaults(func=main)


def main(args: argparse.Namespace) -> int:
    if args.top is not None and args.top < 1:
        raise GuideSimError(f"--top: expected a positive count, got {args.top}")
    if not 1 <= args.min_trials <= 100_000:
        raise GuideSimError(f"--min-trials: expected a count in [1, 100,000], got "
                            f"{args.min_trials}")
    fits, notes = calibrate_study(args.dir, min_trials=args.min_trials,
                                  skip_damaged=args.skip_damaged,
                                  allow_other_code=args.allow_other_code)
    for note in notes:
        print(f"guide-sim: calibrate: {note}", file=sys.stderr)
    if args.json:
        print(json.dumps(fits_json(fits[:args.top] if args.top else fits), indent=2,
                         sort_keys=True, allow_nan=False))
        return 0
    print(fits_markdown(fits, args.top))
    best = fits[0]
    verdict = "within tolerance in every scene" if best.within else "outside tolerance"
    print(f"\nbest: score {best.score:.2f} ({verdict}): {best.set_flags() or '(one cell)'}")
    return 0


if __name__ == "__main__":  # python -m guide_sim.cli.calibrate ARGS is guide-sim calibrate ARGS
    from guide_sim.cli import run_as_script

    run_as_script("calibrate")
